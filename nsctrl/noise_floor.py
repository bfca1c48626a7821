"""The noise floor of a loop: how far white measurement noise keeps the arm from its
command, through the linearised sampled loop.

The scenario's ``[noise]`` adds ``q_std N(0, 1)`` and ``dq_std N(0, 1)`` to the q and dq
the controller measures, a new draw every sampling period (docs/studies.md, "Settling
bands"). Linearised at rest at the commanded configuration q* (the arm held there,
:func:`nsctrl.analysis.hold_scenario`), one period of the whole loop (the generated
controller, then the RK4 plant with tau held) is

    x_{k+1} = A x_k + B w_k,    x = (q, dq, controller state),  w = (noise of q, of dq),

with A and B by central differences (the controller with its model, the plant with
the scenario's ``[plant]`` errors). The covariance of the deviation the noise makes,
started from none, is ``P_N = sum_{k<N} A^k B W B^T (A^T)^k`` (W = diag(q_std^2,
dq_std^2)), summed over the run's N periods by doubling (finite also for the loop's
pure integrators, such as the integral of a joint with K_I = 0, which feed nothing
back). The standard deviations of the task error (J(q*) dq for the position and the
orientation axes) and of each joint are the square roots of its diagonal: the spread
a loop that has settled shows at its end, where the noise alone moves it.
"""

from __future__ import annotations

import numpy as np

from .spec import Scenario
from .model import Robot

__all__ = ["NoiseFloor", "noise_floor"]


class NoiseFloor:
    """Standard deviations the measurement noise keeps in the loop (linearised).

    Attributes
    ----------
    task : ndarray, (m,)
        Of the task error: m, the position axes, then rad, the orientation axes (pose task).
    joints : ndarray, (n,)
        Of every joint angle, rad.
    """

    def __init__(self, task: np.ndarray, joints: np.ndarray):
        self.task, self.joints = task, joints


def _period_maps(scenario: Scenario, robot: Robot, plant: Robot, step: float = 1e-7):
    """A and B of one period of the loop held at rest at the scenario's q(0) (see the
    module docstring), by central differences: the controller with the model ``robot``,
    the RK4 step of ``plant``."""
    from .analysis.margins import central_jacobian
    from .controller import Controller

    ctrl = Controller(scenario, robot)
    n, dt = scenario.n, scenario.Ts / scenario.substeps
    x0 = np.concatenate([scenario.q0, scenario.dq0, ctrl.s])

    def F(x, w):
        q, dq = x[:n], x[n:2 * n]
        tau, s_next, _ = ctrl.period(q + w[:n], dq + w[n:], x[2 * n:], 0.0)
        for _ in range(scenario.substeps):
            q, dq = plant.rk4_step(q, dq, tau, dt)
        return np.concatenate([q, dq, s_next])

    w0 = np.zeros(2 * n)
    return central_jacobian(lambda x: F(x, w0), x0, step), central_jacobian(lambda w: F(x0, w), w0, step)


def _covariance(A: np.ndarray, Q: np.ndarray, periods: int) -> np.ndarray:
    """``sum_{k<N} A^k Q (A^T)^k`` for N = ``periods`` (at least), by doubling:
    P_{2N} = P_N + A^N P_N (A^N)^T."""
    P, Ak, N = Q.copy(), A.copy(), 1
    while N < periods:
        P = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        N *= 2
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Ak))):
            return np.full_like(P, np.inf)  # a loop the noise drives away: no floor to state
    return P


def noise_floor(scenario: Scenario, robot: Robot | None = None, q=None,
                plant: Robot | None = None) -> NoiseFloor | None:
    """The noise floor of ``scenario`` (see the module docstring), None without noise.

    Parameters
    ----------
    scenario : Scenario
        Its ``noise`` (q_std rad, dq_std rad/s per joint), gains, Ts and duration.
    robot : Robot, optional
        The scenario's robot (default ``Robot(scenario.robot)``).
    q : array_like, optional
        The configuration to linearise at, rad (default the final null-space command; a
        run's final q is the better choice where the task fixes the joints the null
        space leaves free).
    plant : Robot, optional
        The simulated plant (default the scenario's ``[plant]`` errors applied to
        ``robot``, as nsctrl.simulate does).

    Returns
    -------
    NoiseFloor or None
        The standard deviations; infinite where the linearised loop does not contain the
        noise (an unstable loop has no floor).
    """
    from .analysis import hold_scenario
    from .model import perturbed

    noise = scenario.noise
    if noise is None or not (any(noise.q_std) or any(noise.dq_std)):
        return None
    robot = robot if robot is not None else Robot(scenario.robot)
    q = np.asarray(scenario.null.q_cmd if q is None else q, float)
    held = hold_scenario(scenario, robot, q)
    if plant is None:
        plant = robot if scenario.plant is None else Robot(perturbed(scenario.robot, scenario.plant))
    A, B = _period_maps(held, robot, plant)
    W = np.diag(np.concatenate([noise.q_std, noise.dq_std]) ** 2)
    P = _covariance(A, B @ W @ B.T, scenario.n_periods)
    n = scenario.n
    Pq = P[:n, :n]
    J = robot.task_jacobian(q, scenario.work.task)
    with np.errstate(invalid="ignore"):
        task = np.sqrt(np.abs(np.einsum("ij,jk,ik->i", J, Pq, J)))
        joints = np.sqrt(np.abs(np.diag(Pq)))
    return NoiseFloor(task, joints)
