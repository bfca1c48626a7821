"""The scenario's observer, null-space command, sensing, actuation, limit and singularity
settings (``[dob]``, ``[null]``, ``[sensing]``, ``[actuation]``, ``[limits]``,
``[singularity]``; docs/interpretation.md sections 3 and 4) and the controllers' gains
(``[controllers.*]``, docs/controller.md).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

from ..trajectory.spec import MotionLimits, Trajectory
from .reader import NONNEGATIVE, POSITIVE, Table, Where, number, vector

__all__ = ["Limits", "JointDOB", "NullCommand", "Sensing", "Actuation", "Singularity",
           "PIDGains", "NSOGains", "TorquePIDGains", "Gains", "GAINS", "read_gains"]


@dataclass(frozen=True)
class Limits:
    """Joint position limits (URDF arms; docs/interpretation.md section 5).

    Attributes
    ----------
    action : str
        ``"stop"``: the run stops (exit 1) once a joint leaves its range, naming the
        joint and the time; ``"report"``: it goes on, the result records it.
    """

    action: str = "stop"


@dataclass(frozen=True)
class JointDOB:
    """Joint disturbance observer.

    Attributes
    ----------
    g_dis : float
        Cut-off > 0, rad/s.
    J_n : tuple of float or None
        Nominal inertia diagonal > 0, kg m^2; None means diag(R(q(0))).
    """

    g_dis: float
    J_n: tuple[float, ...] | None


@dataclass(frozen=True)
class NullCommand:
    """Joint command of the null-space controller.

    Attributes
    ----------
    q_cmd : tuple of float
        Final joint command, rad (default q(0)).
    blend_time : float
        Duration >= 0 of the quintic blend from q(0) to ``q_cmd``, s (0: a step).
    limit_margin : tuple of float or None
        Joint-limit avoidance (:mod:`nsctrl.null`): the margin delta_i >= 0 from each
        position limit inside which the potential U_L acts, rad; None: no avoidance.
    limit_gain : tuple of float or None
        Its gain K_L,i >= 0, in the units of the controller's K_P.
    """

    q_cmd: tuple[float, ...]
    blend_time: float
    path: Trajectory | None = None            # [[null.waypoints]] (nsctrl/trajectory/spec.py)
    motion_limits: MotionLimits | None = None  # of online targets (Controller.set_null_target)
    limit_margin: tuple[float, ...] | None = None  # limit avoidance (nsctrl/null/)
    limit_gain: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Sensing:
    """Joint sensing.

    Attributes
    ----------
    quantize : bool
        Quantise q with the encoder quantum (needs the robot's ratio and ppr).
    velocity : str
        ``"measured"`` (ideal dq) or ``"pseudo-diff"`` (pseudo-differentiated q).
    g_v : float
        Pseudo-differentiation cut-off > 0, rad/s.
    """

    quantize: bool
    velocity: str
    g_v: float


@dataclass(frozen=True)
class Actuation:
    """Actuation.

    Attributes
    ----------
    torque_limit : bool
        Clip tau to +-K_t i_max (needs the robot's K_t and i_max).
    """

    torque_limit: bool


@dataclass(frozen=True)
class Singularity:
    """What to do near a singular configuration (J J^T ill-conditioned).

    Attributes
    ----------
    cond_max : float
        Threshold > 1 on the condition number of J J^T (default 1e4).
    action : str
        ``"damp"``: above the threshold the controller uses the damped
        pseudo-inverse J^T (J J^T + damping^2 I)^-1; ``"stop"``: the run stops
        with a message naming the time and the condition number.
    damping : float
        Damping lambda >= 0 of the damped pseudo-inverse, m (default 0.01).
    """

    cond_max: float
    action: str
    damping: float


@dataclass(frozen=True)
class PIDGains:
    """Null-space PID (31), table ``[controllers.pid]``.

    Attributes
    ----------
    K_P : tuple of float
        >= 0, 1/s^2.
    K_I : tuple of float
        >= 0, 1/s^3.
    K_D : tuple of float
        >= 0, 1/s.
    """

    kind: ClassVar[str] = "pid"
    K_P: tuple[float, ...]
    K_I: tuple[float, ...]
    K_D: tuple[float, ...]


@dataclass(frozen=True)
class NSOGains:
    """Null-space observer approach (32), table ``[controllers.nso]``.

    Attributes
    ----------
    K_P : tuple of float
        >= 0, 1/s^2.
    K_D : tuple of float
        >= 0, 1/s.
    g_N : float
        Null-space observer cut-off > 0, rad/s.
    """

    kind: ClassVar[str] = "nso"
    K_P: tuple[float, ...]
    K_D: tuple[float, ...]
    g_N: float


@dataclass(frozen=True)
class TorquePIDGains:
    """Torque-level PID (20) on all joints, table ``[controllers.torque-pid]``.

    Attributes
    ----------
    K_P : tuple of float
        >= 0, N m/rad.
    K_I : tuple of float
        >= 0, N m/(rad s).
    K_D : tuple of float
        >= 0, N m s/rad.
    alpha : float
        The alpha > 0 of the Lyapunov function (27) and Assumptions 2-4, 1/s.
    """

    kind: ClassVar[str] = "torque-pid"
    K_P: tuple[float, ...]
    K_I: tuple[float, ...]
    K_D: tuple[float, ...]
    alpha: float


Gains = PIDGains | NSOGains | TorquePIDGains
GAINS: dict[str, type] = {g.kind: g for g in (PIDGains, NSOGains, TorquePIDGains)}


def read_gains(value: object, where: Where, cls: type, n: int) -> Gains:
    """Gain vectors ``K_*`` (n entries >= 0) and positive scalars of ``cls``."""
    names = tuple(f.name for f in fields(cls))
    t = Table(value, where, names)
    return cls(**{
        k: t.get(k, vector, n=n, check=NONNEGATIVE) if k.startswith("K_")
        else t.get(k, number, check=POSITIVE)
        for k in names
    })

