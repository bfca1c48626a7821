"""Stability analysis of the chapter's PID (Section 3.2): Assumptions 1-4, Proposition 1.

Proposition 1 states that PID gains chosen by Assumptions 1-4 make the equilibrium
(z, q, dq) = (K_I^-1 g(q_cmd), q_cmd, 0) of the torque-level closed loop (23)
asymptotically stable, with the Lyapunov candidate (27). This module checks a
robot's gains against those assumptions over a *region*, an array of joint
configurations (rows, rad) chosen by the caller: the configurations a run visits
(:func:`region_from_result`) or a sampled box of joint space (:func:`region_box`).
Everything the conditions need is evaluated at the region's configurations only,
so every "over the region" maximum or minimum below is an estimate from those
samples, not a bound over the continuum.

Two readings of the conditions are reported where they differ:

- *torque*: the loop (23), the robot's R(q) and g(q) under the PID torque law (20);
  this is the loop Proposition 1 is stated for, and the verdicts use it;
- *acceleration*: the null-space controller (31) behind the joint disturbance
  observer, where J_vn = I plays the role of R(q) and the observer cancels g(q).

All functions are pure and return frozen dataclasses. Units: q rad, gains as in
the scenario (N m/rad, N m/(rad s), N m s/rad for (20); 1/s^2, 1/s^3, 1/s for
(31)), alpha 1/s, g N m, R kg m^2, S in (27) J and its rate in W.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .config import Scenario, matrix_rpy
from .controller import Controller, nominal_inertia
from .model import Robot
from .simulation import dob_margin

#: The gravity factor of (24) and of the gravity-difference form.
GRAVITY_FACTOR = 16.0
#: DOB sampling limit of Ts g_dis rho(J_n R^-1) (docs/interpretation.md section 3.5).
DOB_LIMIT = 2.0
#: Default largest number of configurations taken from a run by region_from_result.
MAX_REGION = 10_001


# --------------------------------------------------------------------------
# Regions
# --------------------------------------------------------------------------


def region_from_result(result, max_points: int = MAX_REGION) -> np.ndarray:
    """The configurations a run visited, q(0) first.

    Parameters
    ----------
    result : Result or TorquePIDResult
        A run (``result.q`` (N, n) rad, ``result.scenario.q0``). Non-finite rows
        (the end of a diverged run) are dropped.
    max_points : int
        At most this many configurations, equally spaced in sample index and
        including the first and the last (a 60 000-step run is thinned).

    Returns
    -------
    ndarray, (M, n), rad
        ``q(0)`` followed by the visited configurations.
    """
    q = np.asarray(result.q, float)
    q = q[np.all(np.isfinite(q), axis=1)]
    if len(q) > max_points:
        q = q[np.unique(np.linspace(0, len(q) - 1, max_points).round().astype(int))]
    q0 = np.asarray(result.scenario.q0, float)
    if len(q) == 0 or not np.array_equal(q[0], q0):
        q = np.vstack([q0, q])
    return q


def region_box(robot: Robot, lo=-math.pi, hi=math.pi, samples: int = 2000, seed: int = 0) -> np.ndarray:
    """Uniformly sampled configurations of the box lo <= q <= hi.

    Parameters
    ----------
    robot : Robot
        Gives the number of joints n.
    lo, hi : float or array of n floats, rad
        Bounds of the box (scalars apply to every joint); default the whole joint
        space [-pi, pi]^n of the planar arm.
    samples : int
        Number of configurations (>= 1).
    seed : int
        Seed of the random generator (the same seed gives the same region).

    Returns
    -------
    ndarray, (samples, n), rad
    """
    lo = np.broadcast_to(np.asarray(lo, float), (robot.n,))
    hi = np.broadcast_to(np.asarray(hi, float), (robot.n,))
    if samples < 1 or not np.all(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi)):
        raise ValueError(f"region box: need samples >= 1 and finite lo <= hi, got samples = "
                         f"{samples}, lo = {lo.tolist()}, hi = {hi.tolist()}")
    return np.random.default_rng(seed).uniform(lo, hi, size=(samples, robot.n))


def _region(region) -> np.ndarray:
    q = np.atleast_2d(np.asarray(region, float))
    if q.shape[0] == 0 or not np.all(np.isfinite(q)):
        raise ValueError("region: expected a non-empty array of finite configurations")
    return q


# --------------------------------------------------------------------------
# Assumption 1: positive definite diagonal gains
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class GainDefiniteness:
    """Assumption 1: K_P, K_I, K_D positive definite diagonal matrices (20).

    Attributes
    ----------
    holds : bool
        All three diagonals are > 0 on every joint.
    margin : float
        The smallest diagonal entry of the three gains (> 0 when it holds).
    positive : dict of str to tuple of bool
        Per gain (``"K_P"``, ``"K_I"``, ``"K_D"``) and joint: entry > 0.
    joints : tuple of int
        0-based joints where all three are > 0: the gains are positive definite on
        the subspace spanned by these joints' unit vectors, semidefinite otherwise.
    detail : str
    """

    holds: bool
    margin: float
    positive: dict
    joints: tuple
    detail: str
    worst_q: None = None


def assumption1(K_P, K_I, K_D) -> GainDefiniteness:
    """Check Assumption 1 on the gain diagonals (units of (20) or (31))."""
    gains = {"K_P": np.asarray(K_P, float), "K_I": np.asarray(K_I, float), "K_D": np.asarray(K_D, float)}
    positive = {k: tuple(bool(v) for v in g > 0) for k, g in gains.items()}
    n = len(gains["K_P"])
    joints = tuple(i for i in range(n) if all(p[i] for p in positive.values()))
    holds = len(joints) == n
    if holds:
        detail = "K_P, K_I, K_D > 0 on every joint: positive definite"
    else:
        zero = "; ".join(f"{k} = 0 on joints {_joints(i for i in range(n) if not p[i])}"
                         for k, p in positive.items() if not all(p))
        span = f"span of joints {_joints(joints)}" if joints else "no joint"
        detail = f"only semidefinite ({zero}); positive definite on the {span}"
        if not all(positive["K_I"]):
            detail += "; K_I singular: the equilibrium K_I^-1 g(q_cmd) of (23) is undefined"
    return GainDefiniteness(holds, float(min(g.min() for g in gains.values())), positive, joints, detail)


def _joints(indices) -> str:
    return ", ".join(str(i + 1) for i in indices)


# --------------------------------------------------------------------------
# Assumption 2: the gravity condition (24)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class GravityCondition:
    """Assumption 2: (24) e^T K_P e >= 16 e^T g(q), e = q_cmd - q, over the region.

    (24) compares a quadratic form in e with a term linear in e: unless
    g(q_cmd) = 0 it fails in a neighbourhood of the equilibrium, at q = q_cmd - s u,
    u = g(q_cmd)/|g(q_cmd)|, for 0 < s < ``fail_radius``, whatever K_P. The
    gravity-difference form e^T K_P e >= 16 e^T (g(q) - g(q_cmd)) is what the
    proof can use; it holds for every q when lambda_min(K_P) >= 16 k_g, k_g the
    Lipschitz constant of g.

    Attributes
    ----------
    holds : bool
        (24) holds on the whole region and g(q_cmd) = 0.
    margin : float, J
        min over the region of e^T K_P e - 16 e^T g(q) (< 0 where (24) fails).
    worst_q : ndarray, rad
        The region's configuration of the smallest margin.
    failures : int
        Number of the region's configurations where (24) fails.
    g_cmd : float, N m
        |g(q_cmd)|.
    fail_radius : float, rad
        (24) fails at q = q_cmd - s u for 0 < s < fail_radius (0 if g(q_cmd) = 0;
        inf if it fails along the whole ray up to pi rad).
    k_g : float, N m/rad
        max over the region of ||dg/dq(q)||_2: an estimate of the Lipschitz
        constant of g from the region's samples.
    K_P_needed : float, N m/rad
        16 k_g, the lambda_min(K_P) that makes the gravity-difference form hold.
    lambda_min_KP : float
    difference_holds : bool
        lambda_min(K_P) >= 16 k_g.
    difference_margin : float, J
        min over the region of e^T K_P e - 16 e^T (g(q) - g(q_cmd)).
    detail : str
    """

    holds: bool
    margin: float
    worst_q: np.ndarray
    failures: int
    g_cmd: float
    fail_radius: float
    k_g: float
    K_P_needed: float
    lambda_min_KP: float
    difference_holds: bool
    difference_margin: float
    detail: str


def assumption2(robot: Robot, K_P, q_cmd, region) -> GravityCondition:
    """Check (24) as written and its gravity-difference form over a region.

    Parameters
    ----------
    robot : Robot
        Its g(q) (N m) and dg/dq (N m/rad) are used (g0 = 0: g = 0).
    K_P : array of n floats, N m/rad
    q_cmd : array of n floats, rad
        The constant command (the regulator problem).
    region : array (M, n), rad
    """
    Q = _region(region)
    K = np.asarray(K_P, float)
    q_cmd = np.asarray(q_cmd, float)
    E = q_cmd - Q
    G = np.array([robot.g(q) for q in Q])
    g_cmd = robot.g(q_cmd)
    quad = np.einsum("ki,i,ki->k", E, K, E)
    m24 = quad - GRAVITY_FACTOR * np.einsum("ki,ki->k", E, G)
    mdiff = quad - GRAVITY_FACTOR * np.einsum("ki,ki->k", E, G - g_cmd)
    k_g = float(np.max(np.linalg.norm(np.array([robot.dgdq(q) for q in Q]), ord=2, axis=(1, 2))))
    gnorm = float(np.linalg.norm(g_cmd))
    at_zero = gnorm <= 1e-9 * (1.0 + float(np.abs(G).max()))
    radius = 0.0 if at_zero else _fail_radius(robot, K, q_cmd, g_cmd / gnorm)
    worst = int(np.argmin(m24))
    failures = int(np.sum(m24 < 0))
    holds = bool(failures == 0 and at_zero)
    where = f"fails at {failures} of the region's {len(Q)} configurations" if failures else "holds on the region"
    lam = float(K.min())
    need = GRAVITY_FACTOR * k_g
    if at_zero:
        detail = f"(24) {where}; g(q_cmd) = 0"
    else:
        detail = (f"(24) {where}, and near the equilibrium: "
                  f"16 e^T g(q) is linear in e, e^T K_P e quadratic, |g(q_cmd)| = {gnorm:.3g} N m, "
                  f"so it fails at q = q_cmd - s g(q_cmd)/|g(q_cmd)| for 0 < s < {radius:.3g} rad")
    detail += (f"; the gravity-difference form needs lambda_min(K_P) >= 16 k_g = {need:.4g} "
               f"(k_g = {k_g:.4g} N m/rad, estimated over the region), K_P has {lam:.4g}: "
               f"{'holds' if lam >= need else 'not guaranteed'}")
    return GravityCondition(holds, float(m24[worst]), Q[worst].copy(), failures, gnorm, radius, k_g,
                            need, lam, bool(lam >= need), float(mdiff.min()), detail)


def _fail_radius(robot: Robot, K: np.ndarray, q_cmd: np.ndarray, u: np.ndarray) -> float:
    """First s > 0 where s u^T K u >= 16 u^T g(q_cmd - s u) ((24) at e = s u, divided by s)."""
    Ku = float(u @ (K * u))

    def h(s):
        return s * Ku - GRAVITY_FACTOR * float(u @ robot.g(q_cmd - s * u))

    grid = np.geomspace(1e-9, math.pi, 400)
    ok = np.flatnonzero([h(s) >= 0 for s in grid])
    if ok.size == 0:
        return math.inf
    if ok[0] == 0:
        return float(grid[0])
    a, b = grid[ok[0] - 1], grid[ok[0]]
    for _ in range(60):
        m = 0.5 * (a + b)
        a, b = (a, m) if h(m) >= 0 else (m, b)
    return float(b)


# --------------------------------------------------------------------------
# Assumptions 3 and 4: the interval for alpha
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class AlphaInterval:
    """The alpha allowed by (25) and (26), for both readings.

    (25) alpha K_P - K_I >= alpha K_P / 8 holds iff alpha >= 8 K_I,i / (7 K_P,i) on
    every joint with K_I,i > 0 (impossible if K_P,i = 0 there). (26)
    K_D - alpha R(q) >= K_D / 4 holds if alpha <= (3/4) lambda_min(K_D) /
    lambda_max(R(q)) (sufficient; exact when K_D is a multiple of I), at every
    configuration of the region.

    Attributes
    ----------
    lo : float, 1/s
        Lower bound from (25) (0 without integral action; inf if impossible).
    hi_torque : float, 1/s
        Upper bound from (26) with the robot's R(q), min over the region.
    hi_acceleration : float, 1/s
        Upper bound from (26) with J_vn = I in place of R: (3/4) lambda_min(K_D).
    hi_per_q : ndarray (M,), 1/s
        The torque-reading upper bound at each configuration of the region.
    lambda_max_R : float, kg m^2
        max over the region of lambda_max(R(q)).
    worst_q : ndarray, rad
        The configuration of lambda_max_R.
    """

    lo: float
    hi_torque: float
    hi_acceleration: float
    hi_per_q: np.ndarray
    lambda_max_R: float
    worst_q: np.ndarray

    @property
    def torque(self) -> tuple[float, float] | None:
        """[lo, hi] of the torque-level loop (23), None if empty."""
        return _interval(self.lo, self.hi_torque)

    @property
    def acceleration(self) -> tuple[float, float] | None:
        """[lo, hi] of the acceleration-level controller (31) (J_vn = I), None if empty."""
        return _interval(self.lo, self.hi_acceleration)


def _interval(lo: float, hi: float) -> tuple[float, float] | None:
    return (lo, hi) if math.isfinite(lo) and hi > 0 and lo <= hi else None


def alpha_interval(robot: Robot, K_P, K_I, K_D, region) -> AlphaInterval:
    """The interval of alpha from (25) and (26) over a region (see :class:`AlphaInterval`)."""
    Q = _region(region)
    K_P, K_I, K_D = (np.asarray(k, float) for k in (K_P, K_I, K_D))
    ratio = np.divide(8 * K_I, 7 * K_P, out=np.full_like(K_I, np.inf), where=K_P > 0)
    lo = float(np.max(np.where(K_I > 0, ratio, 0.0)))
    lam = np.linalg.eigvalsh(np.array([robot.R(q) for q in Q]))[:, -1]
    hi_per_q = 0.75 * K_D.min() / lam
    worst = int(np.argmax(lam))
    return AlphaInterval(lo, float(hi_per_q[worst]), float(0.75 * K_D.min()), hi_per_q,
                         float(lam[worst]), Q[worst].copy())


def common_alpha(interval: AlphaInterval) -> float | None:
    """The alpha used when a scenario gives none: the geometric mean of [lo, hi_torque].

    It balances the relative margins of (25) and (26); lo = 0 gives hi/2, hi = 0
    gives lo (and (26) fails), an impossible (25) gives None.
    """
    lo, hi = interval.lo, interval.hi_torque
    if not math.isfinite(lo):
        return None
    if lo == 0 or hi == 0:
        return hi / 2 if lo == 0 else lo
    return math.sqrt(lo * hi)


@dataclass(frozen=True)
class AlphaCondition:
    """Assumption 3 ((25)) or 4 ((26)) at one alpha.

    Attributes
    ----------
    holds : bool or None
        None if there is no alpha to test ((25) impossible).
    margin : float or None
        3: 1 - lo/alpha, 4: 1 - alpha/hi_torque; the fraction by which alpha
        could move before the condition fails (< 0: it fails).
    alpha : float or None, 1/s
        The alpha tested (the scenario's, or :func:`common_alpha`).
    worst_q : ndarray or None, rad
        4: the configuration of the largest lambda_max(R); 3: None.
    detail : str
    """

    holds: bool | None
    margin: float | None
    alpha: float | None
    worst_q: np.ndarray | None
    detail: str


def assumptions34(interval: AlphaInterval, alpha: float | None = None) -> tuple[AlphaCondition, AlphaCondition]:
    """Assumptions 3 and 4 at ``alpha`` (default :func:`common_alpha`), torque reading."""
    given = alpha is not None
    a = alpha if given else common_alpha(interval)
    if a is None:
        text = "(25) cannot hold: K_I > 0 on a joint where K_P = 0"
        return (AlphaCondition(None, None, None, None, text),
                AlphaCondition(None, None, None, interval.worst_q, text))
    lo, hi = interval.lo, interval.hi_torque
    tor, acc = interval.torque, interval.acceleration
    which = f"alpha = {a:.4g}" + ("" if given else " (none given: the geometric mean of the (23) interval)")
    acc_text = f"[{acc[0]:.4g}, {acc[1]:.4g}]" if acc else "empty"
    m3 = 1 - lo / a
    m4 = 1 - a / hi if hi > 0 else -math.inf
    span = f"[{tor[0]:.4g}, {tor[1]:.4g}]" if tor else "empty"
    a3 = AlphaCondition(bool(a >= lo), m3, a, None,
                        f"(25) needs alpha >= 8 K_I/(7 K_P) = {lo:.4g}; {which}; interval for (23): {span}")
    a4 = AlphaCondition(bool(a <= hi), m4, a, interval.worst_q,
                        f"(26) needs alpha <= 3/4 min K_D / max lambda_max(R) = {hi:.4g} "
                        f"(lambda_max(R) = {interval.lambda_max_R:.4g} kg m^2); {which}; "
                        f"with J_vn = I (31): alpha in {acc_text}")
    return a3, a4


def cross_term_radius(robot: Robot, K_D, alpha: float, region) -> float:
    """The error size below which (28) <= (30) at every velocity, from (25)-(26).

    (28) - (30) = -e^T (15/16 alpha K_P - K_I) e - dq^T (3/4 K_D - alpha R) dq + alpha e^T g
    + alpha e^T M dq with M = -Rdot/2 + S linear in dq: the cross term is cubic,
    |alpha e^T M dq| <= alpha c(q) |e| |dq|^2 with c(q) = sqrt(sum_i ||M(q, e_i)||_2^2)
    (e_i the unit vectors). So with g0 = 0 and (25) (which makes the first term <= 0),
    (30) follows for every dq wherever

        |e| <= (3/4 lambda_min(K_D) - alpha lambda_max(R(q))) / (alpha c(q)),

    which is small only when alpha is near the top of (26). The chapter's "when dq
    approaches 0" is not what matters: the cross term competes with the velocity
    terms in proportion to |e|.

    Returns
    -------
    float, rad
        The minimum of the bound over the region (0 if (26) fails somewhere).
    """
    Q = _region(region)
    n = Q.shape[1]
    unit = np.eye(n)
    M = np.array([[-robot.Rdot(q, d) / 2 + robot.S(q, d) for d in unit] for q in Q])
    c = np.sqrt(np.sum(np.linalg.norm(M, ord=2, axis=(-2, -1)) ** 2, axis=1))
    lam = np.linalg.eigvalsh(np.array([robot.R(q) for q in Q]))[:, -1]
    slack = 0.75 * np.min(np.asarray(K_D, float)) - alpha * lam
    bound = np.divide(slack, alpha * c, out=np.full_like(slack, np.inf), where=c > 0)
    return float(max(0.0, np.min(bound)))


# --------------------------------------------------------------------------
# Joint disturbance observer: sampling margin
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class DOBMargin:
    """Sampling margin of the joint DOB: Ts g_dis rho(J_n R(q)^-1) < 2 (docs/interpretation.md section 3.5).

    Attributes
    ----------
    margin : float
        max over the region of Ts g_dis rho(J_n R(q)^-1) (dimensionless).
    stable : bool
        margin < 2.
    worst_q : ndarray, rad
        The configuration of the maximum.
    max_stable_g_dis : float, rad/s
        2 g_dis / margin: the observer is stable over the region for g_dis below it.
    per_q : ndarray (M,)
        The margin at each configuration of the region.
    Ts, g_dis : float
        s, rad/s.
    J_n : ndarray, kg m^2
    """

    margin: float
    stable: bool
    worst_q: np.ndarray
    max_stable_g_dis: float
    per_q: np.ndarray
    Ts: float
    g_dis: float
    J_n: np.ndarray


def dob_check(robot: Robot, J_n, Ts: float, g_dis: float, region) -> DOBMargin:
    """The DOB sampling margin over a region (nsctrl.simulation.dob_margin at each q).

    The condition concerns the observer mode alone; the sampled velocity feedback of
    the controllers (K_D in (31), K_D^work and the work-space observer) moves that
    mode further out, so the true limit of the closed loop lies a few percent below
    ``max_stable_g_dis`` (see tests/test_analysis.py).
    """
    Q = _region(region)
    J_n = np.asarray(J_n, float)
    per_q = np.array([dob_margin(robot, J_n, q, Ts, g_dis) for q in Q])
    worst = int(np.argmax(per_q))
    m = float(per_q[worst])
    return DOBMargin(m, bool(m < DOB_LIMIT), Q[worst].copy(), DOB_LIMIT * g_dis / m, per_q, Ts, g_dis, J_n)


def hold_scenario(scenario: Scenario, robot: Robot, q) -> Scenario:
    """The scenario holding the arm at rest at q: x_cmd = f(q) (and the orientation of the
    tip at q for the pose task), q_cmd = q, no blend."""
    q = tuple(float(v) for v in q)
    w = scenario.work
    rpy = matrix_rpy(robot.pose(q)[:3, :3].tolist()) if w.rpy is not None else None
    return replace(scenario, q0=q, dq0=(0.0,) * scenario.n,
                   work=replace(w, x_cmd=tuple(robot.fk(q)), xd_cmd=(0.0,) * w.m, rpy=rpy, path=None),
                   null=replace(scenario.null, q_cmd=q, blend_time=0.0, path=None))


def period_map_radius(scenario: Scenario, robot: Robot, step: float = 1e-7) -> float:
    """Spectral radius of the linearised one-period map of the whole sampled loop.

    The state is (q, dq, controller state); one period is the generated controller
    (docs/controller.md) followed by the RK4 plant with tau held. The map is
    linearised at the scenario's rest-consistent initial state (an equilibrium for a
    :func:`hold_scenario`) by central differences; torque limits and quantisation are
    not part of the linearisation. Below 1: the loop is locally stable.
    """
    ctrl = Controller(scenario, robot)
    n, dt = scenario.n, scenario.Ts / scenario.substeps
    x0 = np.concatenate([scenario.q0, scenario.dq0, ctrl.s])

    def F(x):
        q, dq, s = x[:n], x[n:2 * n], x[2 * n:]
        tau, s_next, _ = ctrl._step(0.0, q, dq, s, ctrl.r)
        for _ in range(scenario.substeps):
            q, dq = robot.rk4_step(q, dq, tau, dt)
        return np.concatenate([q, dq, s_next])

    A = np.empty((x0.size, x0.size))
    for j in range(x0.size):
        h = step * max(1.0, abs(x0[j]))
        e = np.zeros_like(x0)
        e[j] = h
        A[:, j] = (F(x0 + e) - F(x0 - e)) / (2 * h)
    # the integral z_i of a joint with K_I,i = 0 feeds nothing back: a pure integrator
    # (eigenvalue 1) that does not take part in the loop; leave it out
    keep = np.ones(x0.size, bool)
    if ctrl.kind == "pid":
        k = 2 * n + sum(size for name, size in ctrl.layouts["s"][:3])
        keep[k:k + n] = np.asarray(scenario.gains.K_I) != 0
    A = A[np.ix_(keep, keep)]
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def sampled_loop_limit(scenario: Scenario, robot: Robot, q, rtol: float = 1e-4) -> float:
    """Largest g_dis (rad/s) for which the linearised sampled loop holding the arm at q is
    stable (period-map spectral radius < 1), by bisection.

    Unlike the observer-only condition Ts g_dis rho(J_n R^-1) < 2 (:func:`dob_check`),
    this includes the controllers' sampled velocity feedback (K_D of (31), K_D^work, the
    work-space observer), which moves the observer mode out: the true limit is lower.
    J_n is the scenario's (default diag R(q(0)) of the scenario, not of q).
    Returns 0 if the loop is unstable for every g_dis tried (the null-space or
    work-space gains alone are unstable at this Ts).
    """
    J_n = nominal_inertia(scenario, robot)
    base = replace(hold_scenario(scenario, robot, q), dob=replace(scenario.dob, J_n=tuple(J_n)))

    def unstable(g):
        return period_map_radius(replace(base, dob=replace(base.dob, g_dis=g)), robot) >= 1.0

    hi = dob_check(robot, J_n, scenario.Ts, scenario.dob.g_dis, [q]).max_stable_g_dis * 1.5
    lo = hi / 1000
    if unstable(lo):
        return 0.0
    while not unstable(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return lo


# --------------------------------------------------------------------------
# The whole check
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Analysis:
    """Assumptions 1-4 and the DOB margin of one scenario over one region.

    Attributes
    ----------
    scenario : str
    controller : str or None
        The controller whose gains were checked (None: the scenario has no PID).
    kind : str or None
        ``"pid"`` (31) or ``"torque-pid"`` (20), None without a PID.
    note : str
        Which assumptions apply to which controller.
    region : ndarray (M, n), rad
    region_label : str
        How the region was chosen.
    gravity : float, m/s^2
    assumptions : dict of str to dataclass or None
        ``"1"`` :class:`GainDefiniteness`, ``"2"`` :class:`GravityCondition`,
        ``"3"``, ``"4"`` :class:`AlphaCondition`; None when there is no PID.
    alpha : AlphaInterval or None
    dob : DOBMargin
    radius30 : float or None, rad
        :func:`cross_term_radius` at the alpha tested (None when there is no PID).
    dob_loop_limit : float or None, rad/s
        :func:`sampled_loop_limit` of the scenario's selected sampled controller (pid or
        nso) holding the arm at the DOB's worst configuration; None for a torque-pid.
    """

    scenario: str
    controller: str | None
    kind: str | None
    note: str
    region: np.ndarray
    region_label: str
    gravity: float
    assumptions: dict | None
    alpha: AlphaInterval | None
    dob: DOBMargin
    radius30: float | None = None
    dob_loop_limit: float | None = None


PID_KINDS = ("pid", "torque-pid")


def pid_controller(scenario: Scenario) -> str | None:
    """The controller whose gains Assumptions 1-4 concern: the selected one if it is a
    PID (``pid`` (31) or ``torque-pid`` (20)), else the scenario's first PID, else None."""
    named = dict(scenario.controllers)
    names = [scenario.controller] + list(scenario.controller_names())
    return next((k for k in names if named[k].kind in PID_KINDS), None)


def analyse(robot: Robot, K_P, K_I, K_D, q_cmd, region, alpha: float | None = None) -> dict:
    """Assumptions 1-4 for gains (20)/(31) and a constant command over a region.

    Returns
    -------
    dict
        ``{"1": GainDefiniteness, "2": GravityCondition, "3": AlphaCondition,
        "4": AlphaCondition, "interval": AlphaInterval, "radius30": float or None}``.
    """
    interval = alpha_interval(robot, K_P, K_I, K_D, region)
    a3, a4 = assumptions34(interval, alpha)
    radius = None if a3.alpha is None else cross_term_radius(robot, K_D, a3.alpha, region)
    return {"1": assumption1(K_P, K_I, K_D), "2": assumption2(robot, K_P, q_cmd, region),
            "3": a3, "4": a4, "interval": interval, "radius30": radius}


def analyse_scenario(scenario: Scenario, region, region_label: str = "",
                     robot: Robot | None = None, controller: str | None = None) -> Analysis:
    """Assumptions 1-4 of the scenario's PID gains and its DOB margin over ``region``.

    The gains are those of ``controller`` (a name in the scenario; if it is not a PID
    the assumptions do not apply), default :func:`pid_controller`; the command is the final
    ``null.q_cmd`` (Proposition 1 is a regulator result); alpha is the
    torque-pid's, or :func:`common_alpha` for a ``pid`` (the chapter gives none).
    J_n is :func:`nsctrl.controller.nominal_inertia` (default diag R(q(0))).
    """
    robot = robot if robot is not None else Robot(scenario.robot)
    Q = _region(region)
    dob = dob_check(robot, nominal_inertia(scenario, robot), scenario.Ts, scenario.dob.g_dis, Q)
    loop = (sampled_loop_limit(scenario, robot, dob.worst_q)
            if scenario.gains.kind in ("pid", "nso") else None)
    name = pid_controller(scenario) if controller is None else controller
    selected = scenario.gains.kind
    if name is not None and dict(scenario.controllers)[name].kind not in PID_KINDS:
        name = None
    if name is None:
        note = (f"no PID controller in this scenario (controllers: "
                f"{', '.join(scenario.controller_names())}): Assumptions 1-4 and Proposition 1 concern "
                "the PID (20)/(31), not the null-space observer approach (32); the DOB margin applies "
                "to both sampled controllers (pid, nso)")
        return Analysis(scenario.name, None, None, note, Q, region_label, scenario.robot.gravity,
                        None, None, dob, dob_loop_limit=loop)
    gains = dict(scenario.controllers)[name]
    kind = gains.kind
    found = analyse(robot, gains.K_P, gains.K_I, gains.K_D, scenario.null.q_cmd, Q,
                    getattr(gains, "alpha", None))
    interval, radius = found.pop("interval"), found.pop("radius30")
    if kind == "pid":
        note = ("Assumptions 1-4 checked for the gains of the null-space PID (31) as in the torque-level "
                "loop (23) of Proposition 1 (robot R(q), g(q)); the alpha interval is also given for "
                "(31) itself, J_vn = I in place of R(q); behind the joint DOB g(q) is cancelled and (24) "
                "reduces to e^T K_P e >= 0")
    else:
        note = ("Assumptions 1-4 checked for the torque-level PID (20) of the loop (23); the joint "
                "DOB is not part of (23): its margin concerns the sampled controllers pid/nso")
    if name != scenario.controller:
        note += f"; the selected controller {scenario.controller!r} ({selected}) is not a PID"
    return Analysis(scenario.name, name, kind, note, Q, region_label, scenario.robot.gravity,
                    found, interval, dob, radius, loop)


# --------------------------------------------------------------------------
# The Lyapunov function along a torque-level run
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class LyapunovSummary:
    """(27)-(30) along a run of (23) (:func:`nsctrl.simulation.simulate_torque_pid`).

    Attributes
    ----------
    steps : int
        Recorded RK4 steps (every step of the run).
    ad_vs_28 : float
        max over the steps of |dS_ad - dS28| / max(|dS_ad|, |dS28|): the AD
        derivative of (27) along (23) against the formula (28).
    integral_error : float
        max over t of |int_0^t (28) dt - (S(t) - S(0))| / (max S - min S), the
        integral by the trapezoidal rule over the steps.
    violations29, violations30 : int
        Steps where (28) > (29), (28) > (30) (beyond 1e-12 relative).
    t29, t30 : tuple of float or None, s
        First and last time of those steps.
    cross_positive : int
        Steps where the cross term alpha e^T(-Rdot/2 + S) dq that (30) drops is > 0:
        there (30) does not follow from (29) by dropping it.
    max_cross : float, W
    max_dq : float, rad/s
    final_error : float, rad
        max |q_cmd - q| at the end.
    S_initial, S_final : float, J
    S_min, t_S_min : float, J and s
        The smallest S along the run and when; S_min < S_final means S rose on the
        way to the equilibrium ((28) > 0 there).
    S_equilibrium : float or None, J
        (27) at the equilibrium (K_I^-1 g(q_cmd), q_cmd, 0):
        alpha/2 g^T K_I^-1 g + U(q_cmd); (27) is centred only if this is 0.
    """

    steps: int
    ad_vs_28: float
    integral_error: float
    violations29: int
    t29: tuple | None
    violations30: int
    t30: tuple | None
    cross_positive: int
    max_cross: float
    max_dq: float
    final_error: float
    S_initial: float
    S_final: float
    S_min: float
    t_S_min: float
    S_equilibrium: float | None


def lyapunov_summary(tresult, robot: Robot | None = None, rtol: float = 1e-12) -> LyapunovSummary:
    """Compare (28), (29), (30) and the AD rate of (27) along a torque-level run."""
    r = tresult
    robot = robot if robot is not None else Robot(r.scenario.robot)
    scale = np.maximum(np.abs(r.dS_ad), np.abs(r.dS28))
    ad = float(np.max(np.abs(r.dS_ad - r.dS28) / np.where(scale > 0, scale, 1.0)))
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r.dS28[1:] + r.dS28[:-1]) * np.diff(r.t))])
    span = float(np.ptp(r.S27)) or 1.0

    def above(bound):  # (28) > bound beyond rounding
        return r.dS28 > bound + rtol * np.maximum(np.abs(bound), np.abs(r.dS28))

    def times(mask):  # first and last time of the steps in mask
        return (float(r.t[mask][0]), float(r.t[mask][-1])) if mask.any() else None

    v29, v30 = above(r.bound29), above(r.bound30)
    q_cmd = np.asarray(r.q_cmd[-1], float)
    S_eq = None
    if np.all(r.K_I > 0):
        g = robot.g(q_cmd)
        S_eq = float(r.alpha / 2 * g @ (g / r.K_I) + robot.U(q_cmd))
    return LyapunovSummary(
        steps=len(r.t), ad_vs_28=ad,
        integral_error=float(np.max(np.abs(integral - (r.S27 - r.S27[0]))) / span),
        violations29=int(v29.sum()), t29=times(v29), violations30=int(v30.sum()), t30=times(v30),
        cross_positive=int((r.cross > 0).sum()), max_cross=float(r.cross.max()),
        max_dq=float(np.abs(r.dq).max()), final_error=float(np.abs(r.q_cmd[-1] - r.q[-1]).max()),
        S_initial=float(r.S27[0]), S_final=float(r.S27[-1]), S_min=float(r.S27.min()),
        t_S_min=float(r.t[np.argmin(r.S27)]), S_equilibrium=S_eq)
