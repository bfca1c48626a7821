"""Robot and scenario files: TOML in, frozen, validated dataclasses out.

A *robot file* (``nsctrl/robots/*.toml``) describes a planar arm (Table 1 of the
chapter, docs/interpretation.md section 1) or points at a URDF
(:mod:`nsctrl.robot_urdf`, section 5). A *scenario file* (``nsctrl/scenarios/*.toml``)
describes one run: the robot, the initial state, the work-space and joint-space
commands, the observers, sensing/actuation realism and one or more null-space
controllers (docs/interpretation.md sections 3 and 4, docs/controller.md).

Every value is checked on reading. Any problem with a file, whether it cannot be
read, is not TOML, has an unknown key, a wrong type, a wrong length or an
impossible value, raises :class:`ConfigError` with a one-line message
``"<file>: <field> = <value!r>: <what is wrong>"``; no other exception type
escapes :func:`load_robot` or :func:`load_scenario`.

Numbers may be TOML integers or floats, or strings holding an arithmetic
expression in ``pi`` such as ``"pi/3"``, ``"-pi/6"`` or ``"2*pi/3"`` (numbers,
``pi``, ``+ - * / **``, unary minus and parentheses only). Booleans are not numbers
and non-finite values are rejected.

Units are SI throughout: m, kg, kg m^2, s, rad, rad/s, N m, A.

This module depends on the standard library only, so that any other part of
nsctrl can use it.
"""

from __future__ import annotations

import ast
import json
import math
import operator
import os
import re
import tomllib
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, ClassVar

from .null.potential import margin_problem, spec_position_limits

__all__ = [
    "ConfigError",
    "RobotSpec",
    "robot_from_dict",
    "load_robot",
    "paper_robot",
    "robot_names",
    "WorkSpace",
    "JointDOB",
    "NullCommand",
    "Sensing",
    "Actuation",
    "PIDGains",
    "NSOGains",
    "TorquePIDGains",
    "Scenario",
    "scenario_from_dict",
    "load_scenario",
    "scenario_names",
    "eval_pi",
]

MAX_JOINTS = 7
MIN_JOINTS = 2
_MAX_EXPR = 200  # characters in a pi expression
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


MISSING: Any = _Missing()
"""The value reported by a :class:`ConfigError` for a required key that is absent."""


class ConfigError(ValueError):
    """A robot or scenario file is unreadable or invalid.

    Parameters
    ----------
    file : str
        The file (as given, or the shipped file's name) or ``"<scenario>"`` /
        ``"<robot>"`` for a dictionary.
    field : str
        Dotted name of the offending field, e.g. ``"controllers.pid.K_D"`` or
        ``"work.K_P[1]"``; ``"<file>"`` when the file itself cannot be read or parsed.
    value : object
        The offending value (:data:`MISSING` for an absent required key).
    problem : str
        What is wrong, in a few words.
    """

    def __init__(self, file: str, field: str, value: object, problem: str):
        self.file, self.field, self.value, self.problem = file, field, value, problem
        super().__init__(f"{file}: {field} = {_short_repr(value)}: {problem}")


def _short_repr(value: object, limit: int = 80) -> str:
    try:
        text = repr(value)
    except Exception:  # e.g. an int too long to print
        text = f"<{type(value).__name__}>"
    text = text.replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 3] + "..."


# --------------------------------------------------------------------------
# Reading values: one helper per kind of value
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Where:
    """Location of a value: file and dotted field name."""

    file: str
    field: str = ""

    def __truediv__(self, key: object) -> _Where:
        key = str(key)
        if not _BARE_KEY.fullmatch(key):  # quote as TOML does: work."K P"
            key = json.dumps(key, ensure_ascii=False)
        return _Where(self.file, f"{self.field}.{key}" if self.field else key)

    def at(self, i: int) -> _Where:
        return _Where(self.file, f"{self.field}[{i}]")

    def error(self, value: object, problem: str) -> ConfigError:
        return ConfigError(self.file, self.field or "<file>", value, problem)


Check = tuple[Callable[[float], bool], str]
_POSITIVE: Check = (lambda x: x > 0, "must be > 0")
_NONNEGATIVE: Check = (lambda x: x >= 0, "must be >= 0")
_AT_LEAST_ONE: Check = (lambda x: x >= 1, "must be >= 1")

_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


def eval_pi(text: str) -> float:
    """Evaluate an arithmetic expression in ``pi``.

    Parameters
    ----------
    text : str
        E.g. ``"pi/3"``, ``"-pi/6"``, ``"2*pi/3"``, ``"0.5*pi"``, ``"1.5"``. Allowed:
        int and float literals, the name ``pi``, ``+ - * / **``, unary ``-``/``+``
        and parentheses. Arithmetic is done in floats.

    Returns
    -------
    float
        The value (not checked for finiteness).

    Raises
    ------
    ValueError
        If the text is not such an expression or cannot be evaluated
        (division by zero, overflow, complex result).
    """
    if len(text) > _MAX_EXPR:
        raise ValueError(f"expression longer than {_MAX_EXPR} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ValueError('not a number or an expression in pi such as "pi/3"') from None

    def value(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](value(node.left), value(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](value(node.operand))
        raise ValueError("only numbers, pi, + - * / ** and parentheses are allowed")

    try:
        result = value(tree.body)
    except (ZeroDivisionError, OverflowError, RecursionError):
        raise ValueError("cannot be evaluated (division by zero or overflow)") from None
    if not isinstance(result, float):  # e.g. (-8)**(1/3) is complex
        raise ValueError("not a real number")
    return result


def _number(value: object, where: _Where, check: Check | None = None) -> float:
    """A finite float from a TOML int, float or pi expression."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise where.error(value, 'expected a number or an expression in pi such as "pi/3"')
    if isinstance(value, str):
        try:
            x = eval_pi(value)
        except ValueError as e:
            raise where.error(value, str(e)) from None
    else:
        try:
            x = float(value)
        except OverflowError:
            raise where.error(value, "too large") from None
    if not math.isfinite(x):
        raise where.error(value, "must be finite")
    if check is not None and not check[0](x):
        raise where.error(value, check[1])
    return x


def _integer(value: object, where: _Where, check: Check | None = None) -> int:
    """A TOML integer (not a bool, not a float)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise where.error(value, "expected an integer")
    if check is not None and not check[0](value):
        raise where.error(value, check[1])
    return value


def _flag(value: object, where: _Where) -> bool:
    """A TOML boolean."""
    if not isinstance(value, bool):
        raise where.error(value, "expected true or false")
    return value


def _text(value: object, where: _Where, choices: tuple[str, ...] | None = None) -> str:
    """A string, optionally one of ``choices``."""
    if not isinstance(value, str):
        raise where.error(value, "expected a string")
    if choices is not None and value not in choices:
        raise where.error(value, f"expected one of {', '.join(map(repr, choices))}")
    return value


def _vector(
    value: object,
    where: _Where,
    n: int | None = None,
    what: str = "one per joint",
    check: Check | None = None,
    item: Callable[..., Any] = _number,
) -> tuple:
    """A list of ``n`` entries (any length if ``n`` is None), each read by ``item``."""
    if not isinstance(value, (list, tuple)):
        count = "a list" if n is None else f"a list of {n} entries ({what})"
        raise where.error(value, f"expected {count}")
    if n is not None and len(value) != n:
        raise where.error(value, f"expected {n} entries ({what}), got {len(value)}")
    return tuple(item(v, where.at(i), check=check) for i, v in enumerate(value))


class _Table:
    """A TOML table being read: rejects unknown keys, hands out checked values."""

    def __init__(self, value: object, where: _Where, allowed: tuple[str, ...]):
        if not isinstance(value, dict):
            raise where.error(value, f"expected a table with keys {', '.join(allowed)}")
        for key in value:
            if key not in allowed:
                raise (where / key).error(
                    value[key], f"unknown key (allowed: {', '.join(allowed)})"
                )
        self.d, self.where = value, where

    def __contains__(self, key: str) -> bool:
        return key in self.d

    def get(self, key: str, read: Callable[..., Any], default: Any = MISSING, **kw: Any) -> Any:
        """Read ``key`` with ``read(value, where, **kw)``; ``default`` if absent."""
        if key not in self.d:
            if default is MISSING:
                raise (self.where / key).error(MISSING, "required key is missing")
            return default
        return read(self.d[key], self.where / key, **kw)

    def table(self, key: str, allowed: tuple[str, ...], required: bool = False) -> _Table:
        """A sub-table (an empty one if absent and not required)."""
        if key not in self.d and not required:
            return _Table({}, self.where / key, allowed)
        return self.get(key, _Table, allowed=allowed)


# --------------------------------------------------------------------------
# Files and shipped data
# --------------------------------------------------------------------------


def _data_dir(kind: str):
    """The shipped ``nsctrl/<kind>`` directory as an importlib.resources Traversable."""
    return resources.files("nsctrl") / kind


def _shipped(kind: str) -> list[str]:
    return sorted(
        p.name[: -len(".toml")] for p in _data_dir(kind).iterdir() if p.name.endswith(".toml")
    )


def robot_names() -> list[str]:
    """Names of the robots shipped in ``nsctrl/robots/`` (usable as ``preset``)."""
    return _shipped("robots")


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``nsctrl/scenarios/``."""
    return _shipped("scenarios")


def _read_toml(source, label: str, where: _Where | None = None) -> dict:
    """Parse a TOML file; every failure becomes a :class:`ConfigError`.

    ``source`` is a Path or Traversable; ``label`` names it in messages; ``where``
    is the field that referred to the file (default ``<file>`` of ``label``).
    """
    where = where or _Where(label, "<file>")
    try:
        data = source.read_bytes()
    except (OSError, ValueError) as e:  # ValueError: a NUL byte in the path
        raise where.error(str(source), f"cannot read: {getattr(e, 'strerror', None) or e}") from None
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise where.error(str(source), f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    except (ValueError, RecursionError) as e:  # tomllib.TOMLDecodeError is a ValueError
        raise where.error(str(source), f"not TOML: {e}") from None


# --------------------------------------------------------------------------
# Robot
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class RobotSpec:
    """A planar serial arm with n revolute joints (docs/interpretation.md section 1).

    Attributes
    ----------
    name, description : str
    lengths : tuple of float
        Link lengths l_i > 0, m.
    masses : tuple of float
        Link masses m_i > 0, kg.
    inertias : tuple of float
        Link inertias I_i >= 0 about the centre of mass and z, kg m^2.
    com : tuple of float
        Distance lc_i >= 0 of the centre of mass from joint i along the link, m
        (default ``lengths / 2``).
    gravity : float
        g0 >= 0, m/s^2, acting along -y (0 for a horizontal arm).
    ratio : tuple of float or None
        Reduction ratio per joint (joint angle / motor angle), e.g. 0.01.
    ppr : tuple of int or None
        Encoder pulses per motor revolution.
    K_t : tuple of float or None
        Torque constant, N m/A (joint torque per motor current).
    i_max : tuple of float or None
        Current limit, A.
    """

    name: str
    description: str
    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    inertias: tuple[float, ...]
    com: tuple[float, ...]
    gravity: float
    ratio: tuple[float, ...] | None = None
    ppr: tuple[int, ...] | None = None
    K_t: tuple[float, ...] | None = None
    i_max: tuple[float, ...] | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.lengths)

    def _need(self, *names: str) -> None:
        for name in names:
            if getattr(self, name) is None:
                raise ConfigError(
                    f"robot {self.name!r}", f"actuators.{name}", MISSING, "not given"
                )

    def quantum(self) -> tuple[float, ...]:
        """Joint angle quantum 2 pi ratio / (4 PPR) per joint, rad.

        Raises
        ------
        ConfigError
            If ``actuators.ratio`` or ``actuators.ppr`` is not given.
        """
        self._need("ratio", "ppr")
        return tuple(2 * math.pi * r / (4 * p) for r, p in zip(self.ratio, self.ppr))

    def tau_max(self) -> tuple[float, ...]:
        """Torque limit K_t i_max per joint, N m.

        Raises
        ------
        ConfigError
            If ``actuators.K_t`` or ``actuators.i_max`` is not given.
        """
        self._need("K_t", "i_max")
        return tuple(k * i for k, i in zip(self.K_t, self.i_max))


_ROBOT_KEYS = ("name", "description", "lengths", "masses", "inertias", "com", "gravity",
               "actuators")
_ACTUATOR_KEYS = ("ratio", "ppr", "K_t", "i_max")


def robot_from_dict(d: dict, file: str = "<robot>", prefix: str = "") -> RobotSpec:
    """Validate a robot table.

    Parameters
    ----------
    d : dict
        The parsed TOML table (keys as in ``nsctrl/robots/paper.toml``).
    file : str
        File name used in error messages.
    prefix : str
        Dotted prefix of the field names in error messages, e.g. ``"robot"`` for a
        robot given inline in a scenario (fields then read ``robot.lengths``).

    Returns
    -------
    RobotSpec

    Raises
    ------
    ConfigError
    """
    t = _Table(d, _Where(file, prefix.rstrip(".")), _ROBOT_KEYS)
    lengths = t.get("lengths", _vector, check=_POSITIVE)
    n = len(lengths)
    if not MIN_JOINTS <= n <= MAX_JOINTS:
        raise (t.where / "lengths").error(
            d["lengths"], f"expected {MIN_JOINTS} to {MAX_JOINTS} entries (one per link), got {n}"
        )
    a = t.table("actuators", _ACTUATOR_KEYS)
    return RobotSpec(
        name=t.get("name", _text, default=Path(file).stem if not prefix else "inline"),
        description=t.get("description", _text, default=""),
        lengths=lengths,
        masses=t.get("masses", _vector, n=n, check=_POSITIVE),
        inertias=t.get("inertias", _vector, n=n, check=_NONNEGATIVE),
        com=t.get("com", _vector, default=tuple(l / 2 for l in lengths), n=n, check=_NONNEGATIVE),
        gravity=t.get("gravity", _number, check=_NONNEGATIVE),
        ratio=a.get("ratio", _vector, default=None, n=n, check=_POSITIVE),
        ppr=a.get("ppr", _vector, default=None, n=n, check=_AT_LEAST_ONE, item=_integer),
        K_t=a.get("K_t", _vector, default=None, n=n, check=_POSITIVE),
        i_max=a.get("i_max", _vector, default=None, n=n, check=_POSITIVE),
    )


def _robot_file(source, label: str, where: _Where | None = None):
    """A robot file: a planar arm (:class:`RobotSpec`) or, with ``urdf = ...``, a URDF arm
    (:class:`nsctrl.robot_urdf.URDFRobotSpec`)."""
    d = _read_toml(source, label, where)
    if "urdf" in d:
        from .robot_urdf import urdf_robot_from_dict

        return urdf_robot_from_dict(d, label, base_dir=Path(str(source)).parent)
    return robot_from_dict(d, label)


def load_robot(path: str | os.PathLike) -> RobotSpec:
    """Read a robot file.

    Parameters
    ----------
    path : str or os.PathLike
        Path of a ``.toml`` robot file.

    Returns
    -------
    RobotSpec

    Raises
    ------
    ConfigError
        For any unreadable or invalid file.
    """
    return _robot_file(Path(path), str(path))


def _preset(name: str) -> RobotSpec:
    return _robot_file(_data_dir("robots") / f"{name}.toml", f"{name}.toml")


def preset_robot(name: str):
    """A shipped robot file ``nsctrl/robots/<name>.toml`` (planar or URDF)."""
    return _preset(name)


def paper_robot() -> RobotSpec:
    """The 4-link arm of Table 1 (``nsctrl/robots/paper.toml``)."""
    return _preset("paper")


# --------------------------------------------------------------------------
# Scenario parts
# --------------------------------------------------------------------------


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

    @property
    def m(self) -> int:
        """Task dimension."""
        return len(self.K_P)

    def R_cmd(self) -> tuple[tuple[float, ...], ...]:
        """The commanded rotation matrix (rows) from :attr:`rpy`."""
        return rpy_matrix(self.rpy)


def rpy_matrix(rpy) -> tuple[tuple[float, ...], ...]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF convention), rows."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def matrix_rpy(R) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation matrix (rows), the inverse of :func:`rpy_matrix`, rad."""
    return (math.atan2(R[2][1], R[2][2]), -math.asin(max(-1.0, min(1.0, R[2][0]))),
            math.atan2(R[1][0], R[0][0]))


@dataclass(frozen=True)
class Load:
    """A disturbance over the interval [start, stop): a step, or a sine of ``frequency``.

    Attributes
    ----------
    kind : str
        ``"step"`` (constant ``amplitude``) or ``"sine"`` (``amplitude sin(2 pi f (t - start))``).
    amplitude : tuple of float
        A tip force in the base frame (N; 2 planar, 3 spatial) or one torque per joint (N m).
    start, stop : float
        The interval, s (0 <= start < stop).
    frequency : float
        Hz, > 0 for a sine (0 for a step).
    """

    kind: str
    amplitude: tuple[float, ...]
    start: float
    stop: float
    frequency: float = 0.0


@dataclass(frozen=True)
class Disturbance:
    """External disturbances on the simulated plant (``[disturbance.tip_force]``,
    ``[disturbance.joint_torque]``); the controller does not know them."""

    tip_force: Load | None = None
    joint_torque: Load | None = None


@dataclass(frozen=True)
class Noise:
    """Seeded white noise on the measured q (rad) and dq (rad/s), standard deviation per joint."""

    q_std: tuple[float, ...]
    dq_std: tuple[float, ...]
    seed: int = 0


@dataclass(frozen=True)
class PlantError:
    """The simulated plant differs from the controller's model: masses and inertias scaled
    per link or body, and (URDF arms) a payload at the tip the controller does not know."""

    mass_scale: tuple[float, ...]
    inertia_scale: tuple[float, ...]
    payload: object = None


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
        Joint-limit avoidance (:mod:`nsctrl.limits`): the margin delta_i >= 0 from each
        position limit inside which the potential U_L acts, rad; None: no avoidance.
    limit_gain : tuple of float or None
        Its gain K_L,i >= 0, in the units of the controller's K_P.
    """

    q_cmd: tuple[float, ...]
    blend_time: float
    limit_margin: tuple[float, ...] | None = None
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
_GAINS: dict[str, type] = {g.kind: g for g in (PIDGains, NSOGains, TorquePIDGains)}


def _gains(value: object, where: _Where, cls: type, n: int) -> Gains:
    """Gain vectors ``K_*`` (n entries >= 0) and positive scalars of ``cls``."""
    names = tuple(f.name for f in fields(cls))
    t = _Table(value, where, names)
    return cls(**{
        k: t.get(k, _vector, n=n, check=_NONNEGATIVE) if k.startswith("K_")
        else t.get(k, _number, check=_POSITIVE)
        for k in names
    })


# --------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """One run: robot, initial state, commands, observers and controllers.

    Attributes
    ----------
    name, description : str
    path : str or None
        The file it was read from (None for a dictionary).
    robot : RobotSpec
    q0 : tuple of float
        Initial joint angles, rad.
    dq0 : tuple of float
        Initial joint velocities, rad/s (default 0).
    duration : float
        Simulated time > 0, s.
    Ts : float
        Sampling period, 0 < Ts <= duration, s.
    substeps : int
        Plant integration steps per sampling period (>= 1, default 1).
    record_every : int
        Keep every k-th sample in the result (>= 1, default 1).
    work : WorkSpace
    dob : JointDOB
    null : NullCommand
    sensing : Sensing
    actuation : Actuation
    singularity : Singularity
    limits : Limits
    disturbance : Disturbance
    noise : Noise or None
    plant : PlantError or None
        What the simulated plant does that the controller's model does not know.
    controllers : tuple of (str, gains)
        The controller tables in file order.
    controller : str
        The selected controller, a key of ``controllers``.
    """

    name: str
    description: str
    path: str | None
    robot: RobotSpec
    q0: tuple[float, ...]
    dq0: tuple[float, ...]
    duration: float
    Ts: float
    substeps: int
    record_every: int
    work: WorkSpace
    dob: JointDOB
    null: NullCommand
    sensing: Sensing
    actuation: Actuation
    singularity: Singularity
    controllers: tuple[tuple[str, Gains], ...]
    controller: str
    limits: Limits = Limits()
    disturbance: Disturbance = Disturbance()
    noise: Noise | None = None
    plant: PlantError | None = None

    @property
    def law(self) -> str:
        """The generated law of the selected controller: ``<kind>_<task>``."""
        return f"{self.gains.kind}_{self.work.task}"

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.robot.n

    @property
    def gains(self) -> Gains:
        """Gains of the selected controller."""
        return dict(self.controllers)[self.controller]

    @property
    def n_periods(self) -> int:
        """Number of sampling periods, round(duration / Ts)."""
        return int(round(self.duration / self.Ts))

    @property
    def tracked(self) -> tuple[int, ...]:
        """0-based joints with nonzero K_P or K_I in the selected controller."""
        g = self.gains
        K_I = getattr(g, "K_I", (0.0,) * self.n)
        return tuple(i for i in range(self.n) if g.K_P[i] != 0 or K_I[i] != 0)

    def controller_names(self) -> tuple[str, ...]:
        """Names of the controllers of this scenario, in file order."""
        return tuple(name for name, _ in self.controllers)

    def with_controller(self, name: str) -> Scenario:
        """The same scenario with controller ``name`` selected.

        Raises
        ------
        ConfigError
            (a ValueError) if the scenario has no such controller.
        """
        return replace(self, controller=_select(name, self.controllers,
                                                _Where(self.path or self.name, "controller")))


_SCENARIO_KEYS = ("name", "description", "duration", "Ts", "substeps", "record_every",
                  "controller", "robot", "initial", "work", "null", "dob", "sensing",
                  "actuation", "singularity", "limits", "disturbance", "noise", "plant",
                  "controllers")


def _per_joint(value: object, where: _Where, n: int, check: Check | None = None) -> tuple:
    """n numbers: a list of n, or one number for every joint."""
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        return (_number(value, where, check=check),) * n
    return _vector(value, where, n=n, check=check)


def _limit_avoidance(c: _Table, robot, n: int) -> dict:
    """``[null] limit_margin`` and ``limit_gain`` (both or neither; nsctrl.limits)."""
    if "limit_margin" not in c and "limit_gain" not in c:
        return {}
    for key in ("limit_margin", "limit_gain"):
        if key not in c:
            other = "limit_gain" if key == "limit_margin" else "limit_margin"
            raise (c.where / other).error(c.d[other], f"needs [null] {key} as well")
    margin = c.get("limit_margin", _per_joint, n=n, check=_NONNEGATIVE)
    gain = c.get("limit_gain", _per_joint, n=n, check=_NONNEGATIVE)
    problem = margin_problem(margin, *spec_position_limits(robot))
    if problem:
        raise (c.where / "limit_margin").error(c.d["limit_margin"], problem)
    return {"limit_margin": margin, "limit_gain": gain}


def _load(value: object, where: _Where, amplitude: str, n: int, duration: float) -> Load:
    t = _Table(value, where, ("kind", amplitude, "start", "stop", "frequency"))
    kind = t.get("kind", _text, default="step", choices=("step", "sine"))
    start = t.get("start", _number, default=0.0, check=_NONNEGATIVE)
    stop = t.get("stop", _number, default=duration,
                 check=(lambda x: x > start, f"must be > start = {start!r}"))
    freq = t.get("frequency", _number, default=0.0, check=_NONNEGATIVE)
    if kind == "sine" and freq <= 0:
        raise (where / "frequency").error(value.get("frequency", MISSING), "a sine needs a frequency > 0 (Hz)")
    if kind == "step" and freq:
        raise (where / "frequency").error(freq, 'only for kind = "sine"')
    what = ("x, y" if n == 2 else "x, y, z") if amplitude == "force" else "one per joint"
    return Load(kind, t.get(amplitude, _vector, n=n, what=what), start, stop, freq)


def _disturbances(t: _Table, robot, n: int, duration: float):
    """``[disturbance]``, ``[noise]`` and ``[plant]`` (docs/studies.md lists them)."""
    dt = t.table("disturbance", ("tip_force", "joint_torque"))
    dim = 2 if isinstance(robot, RobotSpec) else 3
    disturbance = Disturbance(
        tip_force=dt.get("tip_force", _load, default=None, amplitude="force", n=dim, duration=duration),
        joint_torque=dt.get("joint_torque", _load, default=None, amplitude="torque", n=n,
                            duration=duration))
    noise = None
    if "noise" in t:
        nt = t.table("noise", ("q_std", "dq_std", "seed"))
        noise = Noise(q_std=nt.get("q_std", _per_joint, default=(0.0,) * n, n=n, check=_NONNEGATIVE),
                      dq_std=nt.get("dq_std", _per_joint, default=(0.0,) * n, n=n, check=_NONNEGATIVE),
                      seed=nt.get("seed", _integer, default=0,
                                  check=(lambda x: 0 <= x < 2**63, "must be in 0 .. 2**63 - 1")))
    plant = None
    if "plant" in t:
        pt = t.table("plant", ("mass_scale", "inertia_scale", "payload"))
        payload = None
        if "payload" in pt:
            if isinstance(robot, RobotSpec):
                raise (pt.where / "payload").error(pt.d["payload"], "a payload needs a URDF arm")
            from .robot_urdf import payload_from_dict

            payload = payload_from_dict(pt.d["payload"], pt.where / "payload")
        plant = PlantError(
            mass_scale=pt.get("mass_scale", _per_joint, default=(1.0,) * n, n=n, check=_POSITIVE),
            inertia_scale=pt.get("inertia_scale", _per_joint, default=(1.0,) * n, n=n,
                                 check=_POSITIVE),
            payload=payload)
    return disturbance, noise, plant


def _work(t: _Table, planar: bool) -> WorkSpace:
    """``[work]``: planar ``x_cmd`` (m = 2); URDF arms ``task``, ``position`` and, for the pose
    task, ``rpy`` (m = 3 or 6)."""
    common = ("xd_cmd", "K_P", "K_D", "g_W", "observer", "task")
    w = t.table("work", ("x_cmd", *common) if planar else ("position", "rpy", *common),
                required=True)
    task = w.get("task", _text, default="position" if planar else "pose",
                 choices=("position",) if planar else ("position", "pose"))
    p = 2 if planar else 3
    m = 6 if task == "pose" else p
    what = "x, y" if planar else ("x, y, z" if m == 3 else "x, y, z, then about x, y, z")
    if not planar and task == "position" and "rpy" in w:
        raise (w.where / "rpy").error(w.d["rpy"], 'only for task = "pose"')
    return WorkSpace(
        x_cmd=w.get("x_cmd" if planar else "position", _vector, n=p, what="x, y" if planar else "x, y, z"),
        xd_cmd=w.get("xd_cmd", _vector, default=(0.0,) * m, n=m, what=what),
        K_P=w.get("K_P", _vector, n=m, what=what, check=_POSITIVE),
        K_D=w.get("K_D", _vector, n=m, what=what, check=_POSITIVE),
        g_W=w.get("g_W", _number, check=_POSITIVE),
        observer=w.get("observer", _flag, default=True),
        task=task,
        rpy=w.get("rpy", _vector, n=3, what="roll, pitch, yaw") if task == "pose" else None,
    )


def _select(name: object, controllers: tuple, where: _Where) -> str:
    names = [k for k, _ in controllers]
    if name not in names:
        raise where.error(name, f"no such controller in this scenario (available: {', '.join(names)})")
    return name


def _scenario_robot(value: object, where: _Where, base) -> RobotSpec:
    """``[robot]``: ``preset = "name"``, ``file = "path"`` or the fields inline."""
    if not isinstance(value, dict):
        raise where.error(value, 'expected a table: preset = "paper", file = "arm.toml" '
                                 "or the robot's fields")
    given = [k for k in ("preset", "file") if k in value]
    if not given:
        return robot_from_dict(value, where.file, where.field)
    key = given[0]
    for other in value:
        if other != key:
            raise (where / other).error(
                value[other], f"cannot be combined with robot.{key} (give a preset, "
                              "a file or the robot's fields inline)")
    w = where / key
    ref = _text(value[key], w)
    if key == "preset":
        _text(ref, w, tuple(robot_names()))
        return _preset(ref)
    source = base / ref
    return _robot_file(source, str(source), w)


def scenario_from_dict(d: dict, file: str = "<scenario>", controller: str | None = None,
                       *, base=None) -> Scenario:
    """Validate a scenario table.

    Parameters
    ----------
    d : dict
        The parsed TOML document (keys as in ``nsctrl/scenarios/paper.toml``).
    file : str
        File name used in error messages and as ``Scenario.path`` (unless it is
        ``"<scenario>"``, which gives ``path = None``).
    controller : str, optional
        Select this controller instead of the file's ``controller``.
    base : Path or Traversable, optional
        Directory against which ``robot.file`` is resolved (default: the directory
        of ``file``).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
    """
    t = _Table(d, _Where(file), _SCENARIO_KEYS)
    robot = t.get("robot", _scenario_robot, base=Path(file).parent if base is None else base)
    n = robot.n

    initial = t.table("initial", ("q", "dq"), required=True)
    q0 = initial.get("q", _vector, n=n)
    duration = t.get("duration", _number, check=_POSITIVE)
    Ts = t.get("Ts", _number, check=(
        lambda x: 0 < x <= duration and math.isfinite(duration / x),
        f"must be > 0 and <= duration = {duration!r} (and duration / Ts finite)"))

    work = _work(t, isinstance(robot, RobotSpec))
    o = t.table("dob", ("g_dis", "J_n"), required=True)
    dob = JointDOB(g_dis=o.get("g_dis", _number, check=_POSITIVE),
                   J_n=o.get("J_n", _vector, default=None, n=n, check=_POSITIVE))
    c = t.table("null", ("q_cmd", "blend_time", "limit_margin", "limit_gain"))
    null = NullCommand(q_cmd=c.get("q_cmd", _vector, default=q0, n=n),
                       blend_time=c.get("blend_time", _number, default=0.0, check=_NONNEGATIVE),
                       **_limit_avoidance(c, robot, n))
    s = t.table("sensing", ("quantize", "velocity", "g_v"))
    sensing = Sensing(
        quantize=s.get("quantize", _flag, default=False),
        velocity=s.get("velocity", _text, default="measured", choices=("measured", "pseudo-diff")),
        g_v=s.get("g_v", _number, default=1000.0, check=_POSITIVE),
    )
    a = t.table("actuation", ("torque_limit",))
    actuation = Actuation(torque_limit=a.get("torque_limit", _flag, default=False))
    disturbance, noise, plant = _disturbances(t, robot, n, duration)
    lim = t.table("limits", ("action",))
    limits = Limits(action=lim.get("action", _text, default="stop", choices=("stop", "report")))
    g = t.table("singularity", ("cond_max", "action", "damping"))
    singularity = Singularity(
        cond_max=g.get("cond_max", _number, default=1e4,
                       check=(lambda x: x > 1, "must be > 1 (a condition number)")),
        action=g.get("action", _text, default="damp", choices=("damp", "stop")),
        damping=g.get("damping", _number, default=0.01, check=_NONNEGATIVE),
    )
    for on, where, needs in ((sensing.quantize, s.where / "quantize", ("ratio", "ppr")),
                             (actuation.torque_limit, a.where / "torque_limit", ("K_t", "i_max"))):
        if not isinstance(robot, RobotSpec):  # a URDF arm: effort limits from the file, no encoders
            if on and needs[0] == "ratio":
                raise where.error(True, f"needs encoder data, which the URDF robot {robot.name!r} "
                                        "does not give")
            continue
        missing = [k for k in needs if getattr(robot, k) is None]
        if on and missing:
            raise where.error(True, f"needs the robot's actuators.{' and actuators.'.join(missing)}"
                                    f" (not given for robot {robot.name!r})")

    ct = t.table("controllers", tuple(_GAINS), required=True)
    if not ct.d:
        raise ct.where.error(ct.d, f"expected at least one of {', '.join(_GAINS)}")
    controllers = tuple((k, ct.get(k, _gains, cls=_GAINS[k], n=n)) for k in ct.d)
    selected = t.get("controller", _text, default=controllers[0][0])
    selected = _select(selected, controllers, t.where / "controller")
    if controller is not None:
        selected = _select(controller, controllers, _Where(file, "controller"))

    return Scenario(
        name=t.get("name", _text, default=Path(file).stem),
        description=t.get("description", _text, default=""),
        path=None if file == "<scenario>" else file,
        robot=robot,
        q0=q0,
        dq0=initial.get("dq", _vector, default=(0.0,) * n, n=n),
        duration=duration,
        Ts=Ts,
        substeps=t.get("substeps", _integer, default=1, check=_AT_LEAST_ONE),
        record_every=t.get("record_every", _integer, default=1, check=_AT_LEAST_ONE),
        work=work,
        dob=dob,
        null=null,
        sensing=sensing,
        actuation=actuation,
        singularity=singularity,
        controllers=controllers,
        controller=selected,
        limits=limits,
        disturbance=disturbance,
        noise=noise,
        plant=plant,
    )


def load_scenario(name_or_path: str | os.PathLike, controller: str | None = None) -> Scenario:
    """Read a shipped or user scenario.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        The name of a scenario shipped in ``nsctrl/scenarios/`` (``"paper"`` reads
        ``paper.toml``; see :func:`scenario_names`), or the path of a ``.toml``
        file. A string without a path separator and without ``.toml`` is a name.
    controller : str, optional
        Select this controller instead of the file's default.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        For an unknown name and any unreadable or invalid file.
    """
    if isinstance(name_or_path, str) and not name_or_path.endswith(".toml") \
            and "/" not in name_or_path and os.sep not in name_or_path:
        names = scenario_names()
        if name_or_path not in names:
            raise ConfigError("<scenario>", "name", name_or_path,
                              f"no such shipped scenario (available: {', '.join(names)}),"
                              " and not a .toml path")
        base = _data_dir("scenarios")
        source, label = base / f"{name_or_path}.toml", f"{name_or_path}.toml"
    else:
        source = Path(name_or_path)
        base, label = source.parent, str(name_or_path)
    scenario = scenario_from_dict(_read_toml(source, label), label, controller, base=base)
    return replace(scenario, path=str(source))
