"""Closed-loop simulation: the generated controller against the robot's dynamics (1).

The plant is continuous: (1) is integrated by RK4 (``substeps`` steps per
sampling period) with tau held over each period (zero-order hold). The
controller sees q (quantised when the scenario asks) and dq at the sampling
instants. The loop runs in compiled code (``csrc/module.c``), in chunks so
that a long run can report progress; Python never runs once per period.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from .config import ConfigError, Scenario
from .controller import Controller, loop_vectors, pack, unpack
from .model import Robot, perturbed
from .null.potential import limit_values

CHUNK = 20_000  # sampling periods per call into C between progress reports


class SimulationError(RuntimeError):
    """The simulation could not run or diverged; ``result`` holds what was recorded."""

    def __init__(self, message: str, result: "Result | None" = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class Result:
    """Recorded signals of one run (N samples; every ``record_every``-th period and the last).

    Attributes (units): t (s); q, q_cmd (rad); dq (rad/s); tau, tau_dis_hat (N m);
    x, x_cmd (tip position and its command, m: 2 planar, 3 spatial); e_x (task error:
    x_cmd - x, then for the pose task the orientation error log(R_cmd R^T), rad); xd
    (task velocity, m/s then rad/s); xdd_dis_hat (m/s^2, rad/s^2); qdd_ref_work,
    qdd_ref_null, qdd_dis_hat (rad/s^2); z (rad s, PID integral, zero for the observer);
    cond_JJT (condition number of J J^T); state (controller state); points (joint and
    tip positions, m, N x (n+1) x d); tracked (joints with a command); tau_ext (the
    joint torque of the scenario's disturbances on the plant, N m); q_meas, dq_meas (what
    the controller measured, with noise; None without).
    """

    scenario: Scenario
    controller: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    x: np.ndarray
    e_x: np.ndarray
    xd: np.ndarray
    x_cmd: np.ndarray
    q_cmd: np.ndarray
    xdd_dis_hat: np.ndarray
    tau_dis_hat: np.ndarray
    qdd_ref_work: np.ndarray
    qdd_ref_null: np.ndarray
    qdd_dis_hat: np.ndarray
    z: np.ndarray
    cond_JJT: np.ndarray
    state: np.ndarray
    points: np.ndarray
    tracked: tuple
    tau_ext: np.ndarray = None
    q_meas: np.ndarray | None = None
    dq_meas: np.ndarray | None = None
    wall_time: float = 0.0
    completed: bool = True

    SIGNALS = ("t", "q", "dq", "tau", "x", "e_x", "xd", "x_cmd", "q_cmd", "xdd_dis_hat",
               "tau_dis_hat", "qdd_ref_work", "qdd_ref_null", "qdd_dis_hat", "z", "cond_JJT",
               "tau_ext")

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded signals by name (what the CLI saves); with measurement noise also the
        measurements the controller saw, q_meas and dq_meas."""
        out = {k: getattr(self, k) for k in self.SIGNALS}
        out.update({k: v for k in ("q_meas", "dq_meas") if (v := getattr(self, k)) is not None})
        return out


def n_records(n_periods: int, record_every: int) -> int:
    """Samples kept: instants k = 0, r, 2r, ... and the final one k = n_periods."""
    return n_periods // record_every + 1 + (n_periods % record_every != 0)


def dob_margin(model: Robot, J_n: np.ndarray, q, Ts: float, g_dis: float) -> float:
    """Ts g_dis rho(J_n R(q)^-1), stable while below 2 (docs/interpretation.md section 3.5)."""
    return Ts * g_dis * float(np.max(np.abs(np.linalg.eigvals(np.diag(J_n) @ np.linalg.inv(model.R(q))))))


def cond_JJT(robot: Robot, q, task: str = "position") -> float:
    """Condition number of J(q) J(q)^T of a task (infinite at a singular configuration)."""
    J = robot.task_jacobian(q, task)
    return float(np.linalg.cond(J @ J.T))


def _likely_cause(ctrl: Controller, q_last) -> str:
    sc = ctrl.scenario
    J_n = unpack(ctrl.c, ctrl.layouts["c"])["J_n"]
    if np.all(np.isfinite(q_last)):
        m = dob_margin(ctrl.model, J_n, q_last, sc.Ts, sc.dob.g_dis)
        if m >= 1.5:
            return (f"likely cause: the joint disturbance observer's sampling margin, "
                    f"Ts*g_dis*rho(J_n R^-1) = {m:.2f} (the observer alone is stable below 2, the "
                    "whole loop somewhat lower): lower dob.g_dis or Ts (python -m nsctrl.check shows "
                    "the limits)")
        if cond_JJT(ctrl.model, q_last, sc.work.task) > 1e6:
            return "likely cause: a singular configuration (J J^T ill-conditioned)"
    return "likely cause: gains too high for Ts, or an unstable null-space loop; check the gains"


def check_feasible(scenario: Scenario, robot: Robot) -> None:
    """Reject, before anything runs, a scenario the arm cannot do.

    Raises :class:`~nsctrl.config.ConfigError` naming the field when the position
    command lies outside the reach (planar: the annulus; spatial: the ball about the
    first joint whose radius is the length of the chain of joint origins at q(0)),
    when q(0) is outside a joint's position limits, or when J J^T is singular at q(0)
    (condition number above ``singularity.cond_max``).
    """
    file = scenario.path or scenario.name
    x_cmd = scenario.work.x_cmd
    if len(x_cmd) == 2:
        r_min, r_max = robot.reach()
        r = float(np.hypot(*x_cmd))
        if not r_min <= r <= r_max:
            raise ConfigError(file, "work.x_cmd", x_cmd,
                              f"outside the reachable annulus {r_min:.4g} m <= |x| <= {r_max:.4g} m "
                              f"(|x_cmd| = {r:.4g} m)")
    else:
        pts = robot.points(scenario.q0)
        reach = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
        r = float(np.linalg.norm(np.asarray(x_cmd) - pts[0]))
        if r > reach:
            raise ConfigError(file, "work.position", x_cmd,
                              f"out of reach: {r:.4g} m from the first joint, the arm reaches "
                              f"{reach:.4g} m")
    lim = robot.limits
    for i, (v, lo, hi) in enumerate(zip(scenario.q0, lim.lower, lim.upper)):
        if not lo <= v <= hi:
            raise ConfigError(file, f"initial.q[{i}]", v, f"outside the position limits "
                              f"[{lo:g}, {hi:g}] of {robot.joint_names[i]}")
    cond = cond_JJT(robot, scenario.q0, scenario.work.task)
    if not cond <= scenario.singularity.cond_max:
        raise ConfigError(file, "initial.q", scenario.q0,
                          f"J J^T is singular there (condition number {cond:.3g} > "
                          f"singularity.cond_max = {scenario.singularity.cond_max:g})")


def simulate(scenario: Scenario, *, plant: Robot | None = None, model: Robot | None = None,
             progress: bool | None = None, dq_limit: float = 1e3) -> Result:
    """Run a scenario's selected controller against the robot's dynamics.

    Parameters
    ----------
    scenario : Scenario
        What to run (robot, gains, commands, Ts, duration, recording).
    plant : Robot, optional
        The simulated robot; default the scenario's robot with its ``[plant]`` errors
        (masses, inertias, payload). A different ``model`` (the controller's) gives a
        model-error study.
    model : Robot, optional
        The controller's model; default the scenario's robot when its ``[plant]`` makes
        the default plant differ, else the plant.
    progress : bool, optional
        Print a progress line to stderr once the run has taken over a second
        (default: when stderr is a terminal).
    dq_limit : float
        A joint speed above this (rad/s) counts as divergence.

    Raises
    ------
    ConfigError
        If the scenario is infeasible for the arm (:func:`check_feasible`).
    SimulationError
        On divergence (non-finite state or |dq| > dq_limit), naming the time and
        the likely cause; ``.result`` holds the samples up to then.
    """
    if plant is None:
        plant = Robot(perturbed(scenario.robot, scenario.plant))
        if model is None and scenario.plant is not None:
            model = Robot(scenario.robot)  # the controller's model; the plant is perturbed
    model = plant if model is None else model
    check_feasible(scenario, plant)
    ctrl = Controller(scenario, model)
    vec = loop_vectors(scenario, plant, ctrl.model)
    if progress is None:
        progress = sys.stderr.isatty()
    N, every, n = scenario.n_periods, scenario.record_every, scenario.n
    R = n_records(N, every)
    ns = sum(s for _, s in ctrl.layouts["s"])
    ny = sum(s for _, s in ctrl.layouts["y"])
    noisy = bool(np.any(vec.q_std > 0) or np.any(vec.dq_std > 0))
    rec = {"t": np.zeros(R), "q": np.zeros((R, n)), "dq": np.zeros((R, n)), "tau": np.zeros((R, n)),
           "s": np.zeros((R, ns)), "y": np.zeros((R, ny)),
           "q_meas": np.zeros((R if noisy else 0, n)), "dq_meas": np.zeros((R if noisy else 0, n))}
    q = np.array(scenario.q0, float)
    dq = np.array(scenario.dq0, float)
    s = ctrl.s.copy()
    sing = scenario.singularity
    t0 = time.perf_counter()
    k, status, shown = 0, 0, False
    try:  # in chunks of CHUNK periods, with a progress line after the first second
        while k <= N and status == 0:
            k1 = min(k + CHUNK, N + 1)
            status, k = plant.lib.simulate(
                vec.law, k, k1, N, scenario.substeps, scenario.Ts, every, dq_limit, vec.cond_stop,
                vec.cond_index, vec.limit_stop, vec.seed, q, dq, s, vec.p_plant, vec.p_ctrl, vec.c,
                vec.quantum, vec.q_lower, vec.q_upper, vec.d, vec.q_std, vec.dq_std,
                rec["t"], rec["q"], rec["dq"], rec["tau"], rec["s"], rec["y"], rec["q_meas"],
                rec["dq_meas"])
            elapsed = time.perf_counter() - t0
            if progress and elapsed > 1.0:
                shown = True
                print(f"\r  {scenario.name}/{ctrl.kind}: {min(k, N) / N:6.1%} "
                      f"({min(k, N) * scenario.Ts:.2f} of {scenario.duration:g} s simulated, "
                      f"{elapsed:.1f} s)", end="", file=sys.stderr, flush=True)
    finally:  # end the progress line, also when interrupted
        if shown:
            print(file=sys.stderr)
    wall = time.perf_counter() - t0
    kept = R if status == 0 else min(R, (k - 1) // every + 1)
    result = _make_result(scenario, ctrl, plant, vec, rec, kept, wall, status == 0)
    if status == 4:
        lim = plant.limits
        i = int(np.argmax(np.maximum(lim.lower - q, q - lim.upper)))
        raise SimulationError(
            f"{scenario.name}/{ctrl.kind}: stopped at t = {k * scenario.Ts:.4f} s: joint "
            f"{plant.joint_names[i]} left its position limits [{lim.lower[i]:g}, {lim.upper[i]:g}] "
            f"(q = {q[i]:.4g}) (set limits.action = \"report\" to go on)", result)
    if status == 3:
        cond = cond_JJT(ctrl.model, q, scenario.work.task)
        raise SimulationError(
            f"{scenario.name}/{ctrl.kind}: stopped at t = {k * scenario.Ts:.4f} s: near-singular "
            f"configuration, cond(J J^T) = {cond:.6g} > singularity.cond_max = {sing.cond_max:g} "
            "(set singularity.action = \"damp\" to continue with a damped pseudo-inverse)", result)
    if status:
        t_div = k * scenario.Ts
        what = "a non-finite state" if status == 1 else f"a joint speed above {dq_limit:g} rad/s"
        raise SimulationError(f"{scenario.name}/{ctrl.kind}: diverged at t = {t_div:.4f} s "
                              f"({what}); {_likely_cause(ctrl, rec['q'][kept - 1])}", result)
    return result


def _make_result(scenario, ctrl, plant, vec, rec, kept, wall, completed) -> Result:
    y = unpack(rec["y"][:kept], ctrl.layouts["y"])
    s = unpack(rec["s"][:kept], ctrl.layouts["s"])
    q = rec["q"][:kept]
    d = len(scenario.work.x_cmd)
    points = plant.points_along(q) if np.all(np.isfinite(q)) else \
        np.full((kept, scenario.n + 1, d), np.nan)
    x_cmd = np.broadcast_to(np.asarray(scenario.work.x_cmd, float), (kept, d)).copy()
    z = s["z"] if "z" in s else np.zeros_like(q)
    t = rec["t"][:kept]
    tau_ext = np.zeros_like(q)
    if np.any(vec.d) and np.all(np.isfinite(q)):  # what the plant received at the samples
        tau_ext = plant.lib.function("disturbance", vec.p_plant, vec.d).map(t[:, None], q)
    meas = {k: rec[k][:kept] if len(rec[k]) else None for k in ("q_meas", "dq_meas")}
    return Result(scenario=scenario, controller=ctrl.kind, t=t, q=q, tau_ext=tau_ext, **meas,
                  dq=rec["dq"][:kept], tau=rec["tau"][:kept], x=y["x"], e_x=y["e_x"], xd=y["xd"],
                  x_cmd=x_cmd,
                  q_cmd=y["q_cmd"], xdd_dis_hat=y["xdd_dis_hat"], tau_dis_hat=y["tau_dis_hat"],
                  qdd_ref_work=y["qdd_ref_work"], qdd_ref_null=y["qdd_ref_null"],
                  qdd_dis_hat=y["qdd_dis_hat"], z=z, cond_JJT=y["cond_JJT"][:, 0],
                  state=rec["s"][:kept], points=points, tracked=scenario.tracked, wall_time=wall,
                  completed=completed)


@dataclass(frozen=True)
class TorquePIDResult:
    """Every RK4 step of the torque-level closed loop (23) (units as in :class:`Result`).

    S27 is the Lyapunov candidate (27) (J); dS_ad its time derivative along (23) by
    automatic differentiation; dS28, bound29, bound30 the right-hand sides of (28),
    (29), (30) (W); cross the term alpha e^T(-Rdot/2 + S) dq that (30) drops. With
    ``[null] limit_margin``: S27 includes the limit potential U_L (J, also recorded
    alone) and dS28 its term dS_L = alpha e^T dU_L/dq (W) (docs/interpretation.md
    section 6); both are 0 without.
    """

    scenario: Scenario
    t: np.ndarray
    z: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_cmd: np.ndarray
    tau: np.ndarray
    S27: np.ndarray
    dS_ad: np.ndarray
    dS28: np.ndarray
    bound29: np.ndarray
    bound30: np.ndarray
    cross: np.ndarray
    alpha: float
    gravity: float
    K_P: np.ndarray
    K_I: np.ndarray
    K_D: np.ndarray
    U_L: np.ndarray | None = None
    dS_L: np.ndarray | None = None
    wall_time: float = 0.0
    controller: str = "torque-pid"

    SIGNALS = ("t", "z", "q", "dq", "q_cmd", "tau", "S27", "dS_ad", "dS28", "bound29", "bound30",
               "cross", "alpha", "gravity", "K_P", "K_I", "K_D", "U_L", "dS_L")

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.SIGNALS}


def simulate_torque_pid(scenario: Scenario, *, plant: Robot | None = None) -> TorquePIDResult:
    """Integrate the closed loop (23): robot (1) under the PID torque law (20) on all joints.

    Continuous time (no sampling), constant q_cmd = null.q_cmd (the regulator problem),
    RK4 with step Ts / substeps; every step is recorded.
    """
    plant = plant if plant is not None else Robot(scenario.robot)
    g = scenario.gains
    if g.kind != "torque-pid":
        raise ValueError(f"controller {scenario.controller!r} is not a torque-pid controller")
    layouts = plant.manifest["params"]["tpid"]
    c = pack({"q_cmd": scenario.null.q_cmd, "K_P": g.K_P, "K_I": g.K_I, "K_D": g.K_D,
              "alpha": g.alpha, **limit_values(scenario.null, plant.limits.lower, plant.limits.upper)},
             layouts["c"])
    dt = scenario.Ts / scenario.substeps
    N = scenario.n_periods * scenario.substeps
    x = np.concatenate([np.zeros(scenario.n), scenario.q0, scenario.dq0]).astype(float)
    nx, ny = x.size, sum(s for _, s in layouts["y"])
    rec_x, rec_y = np.zeros((N + 1, nx)), np.zeros((N + 1, ny))
    t0 = time.perf_counter()
    status, k = plant.lib.integrate("tpid", N, dt, x, plant.p, c, rec_x, rec_y)
    wall = time.perf_counter() - t0
    if status:
        raise SimulationError(f"{scenario.name}/torque-pid: diverged at t = {k * dt:.4f} s "
                              "(a non-finite state); likely cause: gains too high for the step")
    X, Y = unpack(rec_x, layouts["x"]), unpack(rec_y, layouts["y"])
    return TorquePIDResult(
        scenario=scenario, t=np.arange(N + 1) * dt, z=X["z"], q=X["q"], dq=X["dq"],
        q_cmd=np.broadcast_to(np.asarray(scenario.null.q_cmd, float), (N + 1, scenario.n)).copy(),
        tau=Y["tau"], S27=Y["S27"][:, 0], dS_ad=Y["dS_ad"][:, 0], dS28=Y["dS28"][:, 0],
        bound29=Y["bound29"][:, 0], bound30=Y["bound30"][:, 0], cross=Y["cross"][:, 0],
        U_L=Y["U_L"][:, 0], dS_L=Y["dS_L"][:, 0],
        alpha=float(g.alpha), gravity=float(scenario.robot.gravity), K_P=np.asarray(g.K_P, float),
        K_I=np.asarray(g.K_I, float), K_D=np.asarray(g.K_D, float), wall_time=wall)
