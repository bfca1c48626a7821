"""Assumptions 1-4 of Proposition 1 (Section 3.2) over a region.

Assumption 1: positive definite diagonal gains (20); Assumption 2: the gravity
condition (24) and its gravity-difference form; Assumptions 3 and 4: the interval
of alpha from (25) and (26), and the error size below which (30) follows from (28)
(:func:`cross_term_radius`). Two readings where they differ: *torque* (the loop
(23), the robot's R(q) and g(q)), which the verdicts use, and *acceleration* (the
null-space controller (31) behind the joint disturbance observer, J_vn = I in place
of R(q)). Units: q rad, gains as in the scenario, alpha 1/s, g N m, R kg m^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model import Robot
from .regions import as_region

#: The gravity factor of (24) and of the gravity-difference form.
GRAVITY_FACTOR = 16.0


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
    Q = as_region(region)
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
    Q = as_region(region)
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
    Q = as_region(region)
    n = Q.shape[1]
    unit = np.eye(n)
    M = np.array([[-robot.Rdot(q, d) / 2 + robot.S(q, d) for d in unit] for q in Q])
    c = np.sqrt(np.sum(np.linalg.norm(M, ord=2, axis=(-2, -1)) ** 2, axis=1))
    lam = np.linalg.eigvalsh(np.array([robot.R(q) for q in Q]))[:, -1]
    slack = 0.75 * np.min(np.asarray(K_D, float)) - alpha * lam
    bound = np.divide(slack, alpha * c, out=np.full_like(slack, np.inf), where=c > 0)
    return float(max(0.0, np.min(bound)))
