"""The torque-level PID (20) on all joints: the continuous closed loop (23) of Proposition 1.

Integrated in compiled code (``csrc/loop.c``, ``integrate``) by RK4, with the
Lyapunov candidate (27) and the right-hand sides of (28)-(30) at every step, for
:mod:`nsctrl.analysis.lyapunov`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .spec import Scenario
from .model import Robot
from .null.potential import limit_values
from .simulation import SimulationError


@dataclass(frozen=True)
class TorquePIDResult:
    """Every RK4 step of the torque-level closed loop (23) (units as in :class:`Result`).

    S27 is the Lyapunov candidate (27) (J); dS_ad its time derivative along (23) by
    automatic differentiation; dS28, bound29, bound30 the right-hand sides of (28),
    (29), (30) (W); cross the term alpha e^T(-Rdot/2 + S) dq that (30) drops. With
    ``[null] limit_margin``: S27 includes the limit potential U_L (J, also recorded
    alone) and dS28 its term dS_L = alpha e^T dU_L/dq (W) (docs/interpretation.md
    section 7); both are 0 without.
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

    Parameters
    ----------
    scenario : Scenario
        A scenario whose selected controller is a ``torque-pid`` one.
    plant : Robot, optional
        The simulated arm; default the scenario's robot.

    Returns
    -------
    TorquePIDResult
        The recorded run with the Lyapunov candidate (27) and the terms of (28)-(30).
    """
    plant = plant if plant is not None else Robot(scenario.robot)
    g = scenario.gains
    if g.kind != "torque-pid":
        raise ValueError(f"controller {scenario.controller!r} is not a torque-pid controller")
    lib = plant.lib
    c = lib.pack("tpid", "c", {"q_cmd": scenario.null.q_cmd, "K_P": g.K_P, "K_I": g.K_I,
                               "K_D": g.K_D, "alpha": g.alpha,
                               **limit_values(scenario.null, plant.limits.lower, plant.limits.upper)})
    dt = scenario.Ts / scenario.substeps
    N = scenario.n_periods * scenario.substeps
    x = lib.pack("tpid", "x", {"z": np.zeros(scenario.n), "q": scenario.q0, "dq": scenario.dq0})
    rec_x, rec_y = np.zeros((N + 1, x.size)), np.zeros((N + 1, lib.size("tpid", "y")))
    t0 = time.perf_counter()
    status, k = lib.integrate(rk4=lib.name("tpid", "rk4"), out=lib.name("tpid", "out"), n_steps=N,
                              dt=dt, x=x, p=plant.p, c=c, rec_x=rec_x, rec_y=rec_y)
    wall = time.perf_counter() - t0
    if status:
        raise SimulationError(f"{scenario.name}/torque-pid: diverged at t = {k * dt:.4f} s "
                              "(a non-finite state); likely cause: gains too high for the step")
    X, Y = lib.unpack("tpid", "x", rec_x), lib.unpack("tpid", "y", rec_y)
    return TorquePIDResult(
        scenario=scenario, t=np.arange(N + 1) * dt, z=X["z"], q=X["q"], dq=X["dq"],
        q_cmd=np.broadcast_to(np.asarray(scenario.null.q_cmd, float), (N + 1, scenario.n)).copy(),
        tau=Y["tau"], S27=Y["S27"][:, 0], dS_ad=Y["dS_ad"][:, 0], dS28=Y["dS28"][:, 0],
        bound29=Y["bound29"][:, 0], bound30=Y["bound30"][:, 0], cross=Y["cross"][:, 0],
        U_L=Y["U_L"][:, 0], dS_L=Y["dS_L"][:, 0],
        alpha=float(g.alpha), gravity=float(scenario.robot.gravity), K_P=np.asarray(g.K_P, float),
        K_I=np.asarray(g.K_I, float), K_D=np.asarray(g.K_D, float), wall_time=wall)
