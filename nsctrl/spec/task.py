"""The work-space task of a scenario, table ``[work]``: the PD (15) and the observer (12)
for a task of dimension m (docs/interpretation.md sections 3 and 5, docs/controller.md).

The robot decides the task's keys and dimensions (:class:`nsctrl.spec.robot.RobotSpec`):
a planar arm commands ``x_cmd`` (m = 2); a spatial arm ``position`` and, for the pose task,
``rpy`` (m = 3 or 6).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..trajectory import spec as trajectory_spec
from ..trajectory.spec import MotionLimits, Trajectory
from .reader import MISSING, POSITIVE, ConfigError, Table, flag, number, text, vector
from .rotations import rpy_matrix

__all__ = ["WorkSpace", "read_work"]


@dataclass(frozen=True)
class WorkSpace:
    """Work-space PD (15) and observer (12) for a task of dimension m.

    Attributes
    ----------
    x_cmd : tuple of float
        Commanded end-effector position, m (2 for a planar arm, 3 in the base frame for
        a URDF arm: the file's ``position``).
    xd_cmd : tuple of float
        Commanded task velocity, m entries (m/s, then rad/s for the pose task).
    K_P : tuple of float
        Position (and orientation) gains > 0, m entries, 1/s^2.
    K_D : tuple of float
        Velocity gains > 0, m entries, 1/s.
    g_W : float
        Observer cut-off > 0, rad/s.
    observer : bool
        Whether the work-space observer is on.
    task : str
        ``"position"`` (m = 2 planar, 3 spatial) or ``"pose"`` (m = 6, URDF arms).
    rpy : tuple of float or None
        Commanded orientation of the tip frame, roll-pitch-yaw (URDF convention
        R = Rz(yaw) Ry(pitch) Rx(roll)) in the base frame, rad; pose task only.
    """

    x_cmd: tuple[float, ...]
    xd_cmd: tuple[float, ...]
    K_P: tuple[float, ...]
    K_D: tuple[float, ...]
    g_W: float
    observer: bool
    task: str = "position"
    rpy: tuple[float, float, float] | None = None
    path: Trajectory | None = None            # a moving command (nsctrl/trajectory/spec.py)
    motion_limits: MotionLimits | None = None  # of online targets (Controller.set_target)

    @property
    def m(self) -> int:
        """Task dimension."""
        return len(self.K_P)

    def R_cmd(self) -> tuple[tuple[float, ...], ...]:
        """The commanded rotation matrix (rows) from :attr:`rpy`."""
        return rpy_matrix(self.rpy)



COMMON_KEYS = ("xd_cmd", "K_P", "K_D", "g_W", "observer", "task", *trajectory_spec.WORK_KEYS)
_AXES = {2: "x, y", 3: "x, y, z", 6: "x, y, z, then about x, y, z"}


def read_work(t: Table, robot, base=None) -> WorkSpace:
    """``[work]`` of the scenario table ``t`` for ``robot`` (a RobotSpec): its position key,
    ``rpy`` if it has the pose task, the common keys; a moving command
    (:mod:`nsctrl.trajectory.spec`; a CSV file relative to ``base``), with which the position
    and ``rpy`` default to the path's last point."""
    pose = "pose" in robot.tasks
    keys = (robot.position_key, *(("rpy",) if pose else ()), *COMMON_KEYS)
    w = t.table("work", keys, required=True)
    task = w.get("task", text, default=robot.default_task, choices=tuple(robot.tasks))
    p, m = robot.position_dim, robot.tasks[task]
    if pose and task != "pose" and "rpy" in w:
        raise (w.where / "rpy").error(w.d["rpy"], 'only for task = "pose"')
    try:
        path, limits = trajectory_spec.work_path(w.d, w.where.file, base, p, m > p)
    except trajectory_spec.PathError as e:
        raise ConfigError(e.file, e.field, e.value, e.problem) from None
    end = path.points[-1] if path is not None else MISSING  # the final command (offset if relative)
    end_rpy = path.rotation[-1] if path is not None and path.rotation else MISSING
    return WorkSpace(
        path=path, motion_limits=limits,
        x_cmd=w.get(robot.position_key, vector, n=p, what=_AXES[p], default=end),
        xd_cmd=w.get("xd_cmd", vector, default=(0.0,) * m, n=m, what=_AXES[m]),
        K_P=w.get("K_P", vector, n=m, what=_AXES[m], check=POSITIVE),
        K_D=w.get("K_D", vector, n=m, what=_AXES[m], check=POSITIVE),
        g_W=w.get("g_W", number, check=POSITIVE),
        observer=w.get("observer", flag, default=True),
        task=task,
        rpy=w.get("rpy", vector, n=3, what="roll, pitch, yaw", default=end_rpy) if task == "pose" else None,
    )
