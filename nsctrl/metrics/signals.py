"""The signals of one run that the metrics read, for every robot: the task and joint errors,
the orientation error of a pose task, the disturbances' start and end, the distances to the
joint limits, the joints' names (:class:`RunSignals`).

Times s, work-space positions m, orientations and joint quantities rad, torques N m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Fraction of the initial error that defines the reach time and the settling band.
BAND_FRACTION = 0.02
#: Lower bound of the step size used for a settling band (m for x, y, z; rad for the
#: orientation axes and the joints), so that an axis that hardly moves does not get a
#: band of zero width.
MIN_STEP = 1e-3
#: Names of the task coordinates: the position axes, then the orientation error axes.
POSITION_AXES = ("x", "y", "z")
ORIENTATION_AXES = ("rx", "ry", "rz")


def robot_of(result, robot=None):
    """The robot of a result: ``robot`` if given, else the :class:`~nsctrl.model.Robot` of
    ``result.scenario.robot``; None for a result without a scenario (synthetic signals)."""
    if robot is not None:
        return robot
    spec = getattr(getattr(result, "scenario", None), "robot", None)
    if spec is None:
        return None
    from ..model import Robot

    return Robot(spec)


def joint_labels(robot, n: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names of the joint angles and of the joint torques in the metrics.

    The robot's own joint names when its description names them (a URDF:
    ``panda_joint3``, for angles and torques alike); otherwise 1-based ``q1..qn`` and
    ``tau1..taun`` (the planar arms, as the README quotes them).
    """
    spec = getattr(robot, "spec", None)
    if spec is not None and spec.n == n:
        return spec.joint_labels()
    return tuple(f"q{j + 1}" for j in range(n)), tuple(f"tau{j + 1}" for j in range(n))


def disturbance_start(result) -> float | None:
    """The earliest start of the scenario's disturbances (``[disturbance.tip_force]``,
    ``[disturbance.joint_torque]``), s; None when it has none (or no scenario)."""
    dist = getattr(getattr(result, "scenario", None), "disturbance", None)
    loads = (getattr(dist, "tip_force", None), getattr(dist, "joint_torque", None))
    starts = [float(load.start) for load in loads if load is not None]
    return min(starts) if starts else None


def disturbance_end(result) -> float | None:
    """The latest end (``stop``) of the scenario's disturbances, s; None when it has none."""
    dist = getattr(getattr(result, "scenario", None), "disturbance", None)
    loads = (getattr(dist, "tip_force", None), getattr(dist, "joint_torque", None))
    stops = [float(load.stop) for load in loads if load is not None]
    return max(stops) if stops else None


def orientation_error(result) -> np.ndarray | None:
    """The orientation error log(R_cmd R^T) as a rotation vector (N, 3), rad: the columns of
    ``result.e_x`` after the position; None when the task has no orientation."""
    e_x = getattr(result, "e_x", None)
    d = np.shape(result.x)[1]
    if e_x is None or np.shape(e_x)[1] <= d:
        return None
    return np.asarray(e_x, dtype=float)[:, d:]


def limit_margins(q: np.ndarray, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """Distances of every sample to the lower and the upper position limit, (N, n) each,
    rad (negative outside the range; inf for an unlimited side)."""
    return q - np.asarray(lower, float), np.asarray(upper, float) - q


@dataclass(frozen=True)
class RunSignals:
    """The signals of one run that the metric families read (float arrays, N samples).

    Attributes
    ----------
    t : ndarray
        Sample times, s (N,).
    x, x_cmd : ndarray
        Tip position and its command, m (N, d).
    q, q_cmd : ndarray
        Joint positions and their commands, rad (N, n).
    tau : ndarray
        Joint torques, N m (N, n).
    tracked : list of int
        0-based indices of the joints with a joint command (the null-space joints).
    q_names, tau_names : tuple of str
        The joints' names in the metrics (:func:`joint_labels`).
    e_x : ndarray
        ``|x - x_cmd|``, the Euclidean norm of the position error, m (N,).
    e_o : ndarray or None
        The orientation error vector (:func:`orientation_error`), rad (N, 3); None without
        an orientation task.
    e_o_norm : ndarray or None
        ``|e_o|``, the angle of the remaining rotation, rad (N,); None with ``e_o``.
    """

    t: np.ndarray
    x: np.ndarray
    x_cmd: np.ndarray
    q: np.ndarray
    q_cmd: np.ndarray
    tau: np.ndarray
    tracked: list
    q_names: tuple
    tau_names: tuple
    e_x: np.ndarray
    e_o: np.ndarray | None
    e_o_norm: np.ndarray | None


def run_signals(result, robot) -> RunSignals:
    """The :class:`RunSignals` of a result (attributes as :func:`compute_metrics` reads them)
    and its robot (for the joint names; None: ``q1..qn``)."""
    x = np.asarray(result.x, dtype=float)
    x_cmd = np.asarray(result.x_cmd, dtype=float)
    q = np.asarray(result.q, dtype=float)
    q_names, tau_names = joint_labels(robot, q.shape[1])
    e_o = orientation_error(result)
    return RunSignals(
        t=np.asarray(result.t, dtype=float), x=x, x_cmd=x_cmd, q=q,
        q_cmd=np.asarray(result.q_cmd, dtype=float), tau=np.asarray(result.tau, dtype=float),
        tracked=[int(j) for j in result.tracked], q_names=q_names, tau_names=tau_names,
        e_x=np.linalg.norm(x - x_cmd, axis=1), e_o=e_o,
        e_o_norm=None if e_o is None else np.linalg.norm(e_o, axis=1))
