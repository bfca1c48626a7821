"""The trajectory parts of a scenario: ``[[work.waypoints]]``, ``work.trajectory`` (a CSV
file), ``[work.motion_limits]``, ``[[null.waypoints]]``, ``[null.motion_limits]`` and
``relative`` (docs/controller.md, "Trajectories"). Read into frozen dataclasses; any bad
value raises :class:`PathError` naming the file, the field and the waypoint index or
CSV row (nsctrl.config turns it into its ConfigError).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WORK_KEYS = ("waypoints", "trajectory", "relative", "motion_limits")
NULL_KEYS = ("waypoints", "relative", "motion_limits")


class PathError(ValueError):
    """A bad trajectory value: file, field, value, problem (as nsctrl.config.ConfigError)."""

    def __init__(self, file: str, field: str, value: object, problem: str):
        self.file, self.field, self.value, self.problem = file, field, value, problem
        super().__init__(f"{file}: {field} = {value!r}: {problem}")


@dataclass(frozen=True)
class MotionLimits:
    """Limits of an online target's motion (Ruckig), one per coordinate, all > 0:
    velocity (m/s, rad/s), acceleration (m/s^2, rad/s^2), jerk (m/s^3, rad/s^3)."""

    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]


@dataclass(frozen=True)
class Trajectory:
    """A commanded path: ``kind`` ``"waypoints"`` or ``"sampled"`` (a CSV file).

    Attributes
    ----------
    t : tuple of float
        Strictly increasing times, s.
    points : tuple of tuple of float
        Task positions (m) or joint angles (rad), one row per time.
    rotation : tuple of tuple of float or None
        Pose task: one orientation per time, as ``rotation_kind`` (``"rpy"``: roll,
        pitch, yaw; ``"rotvec"``: rotation vector, rad, base frame); None: held.
    relative : bool
        Positions are offsets from the start (x(q(0)), q(0)) and rotations are applied
        to the start orientation, R = R_rel R(q(0)).
    source : str
        The file (scenario or CSV) and field, for messages.
    """

    kind: str
    t: tuple[float, ...]
    points: tuple[tuple[float, ...], ...]
    rotation: tuple[tuple[float, ...], ...] | None = None
    rotation_kind: str = "rpy"
    relative: bool = False
    source: str = ""


def _err(file, field, value, problem):
    return PathError(file, field, value, problem)


def number(v, file, field, positive=False) -> float:
    """A finite float (> 0 with ``positive``) from a TOML number."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(file, field, v, "expected a number")
    x = float(v)
    if not math.isfinite(x):
        raise _err(file, field, v, "must be finite")
    if positive and not x > 0:
        raise _err(file, field, v, "must be > 0")
    return x


def vector(v, n, file, field, what) -> tuple[float, ...]:
    """A list of n finite numbers."""
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise _err(file, field, v, f"expected a list of {n} entries ({what})")
    return tuple(number(x, file, f"{field}[{i}]") for i, x in enumerate(v))


def check_times(t, file, field, row_name="waypoint"):
    """At least two times, strictly increasing."""
    if len(t) < 2:
        raise _err(file, field, len(t), f"needs at least two {row_name}s")
    for i in range(1, len(t)):
        if not t[i] > t[i - 1]:
            raise _err(file, f"{field}[{i}].t" if row_name == "waypoint" else f"{field} row {i + 1}",
                       t[i], f"times must be strictly increasing (previous {t[i - 1]!r})")


def motion_limits(v, n, file, field, what) -> MotionLimits:
    """``[*.motion_limits]``: velocity, acceleration, jerk, each one number or n."""
    if not isinstance(v, dict):
        raise _err(file, field, v, "expected a table with velocity, acceleration, jerk")
    out = {}
    for key in v:
        if key not in ("velocity", "acceleration", "jerk"):
            raise _err(file, f"{field}.{key}", v[key], "unknown key (allowed: velocity, "
                       "acceleration, jerk)")
    for key in ("velocity", "acceleration", "jerk"):
        if key not in v:
            raise _err(file, f"{field}.{key}", "<missing>", "required key is missing")
        x = v[key]
        vals = [x] * n if isinstance(x, (int, float)) and not isinstance(x, bool) else x
        if not isinstance(vals, (list, tuple)) or len(vals) != n:
            raise _err(file, f"{field}.{key}", x, f"expected one number or {n} ({what})")
        out[key] = tuple(number(e, file, f"{field}.{key}[{i}]", positive=True)
                         for i, e in enumerate(vals))
    return MotionLimits(**out)


def waypoints(v, keys: tuple[str, ...], sizes: dict, file, field, relative) -> Trajectory:
    """``[[<field>]]``: tables with ``t`` and the keys (``position``, ``rpy`` or ``q``)."""
    if not isinstance(v, list) or not all(isinstance(w, dict) for w in v):
        raise _err(file, field, v, "expected an array of tables [[...]] with t and "
                   + ", ".join(keys))
    if len(v) < 2:
        raise _err(file, field, len(v), "needs at least two waypoints")
    rows = {k: [] for k in ("t", *keys)}
    for i, w in enumerate(v):
        where = f"{field}[{i}]"
        for key in w:
            if key not in ("t", *keys):
                raise _err(file, f"{where}.{key}", w[key], f"unknown key (allowed: t, {', '.join(keys)})")
        for key in ("t", *keys):
            if key not in w:
                raise _err(file, f"{where}.{key}", "<missing>", "required key is missing")
        rows["t"].append(number(w["t"], file, f"{where}.t"))
        for key in keys:
            rows[key].append(vector(w[key], sizes[key], file, f"{where}.{key}", key))
    check_times(rows["t"], file, field)
    rot = keys[1] if len(keys) > 1 else None
    return Trajectory("waypoints", tuple(rows["t"]), tuple(rows[keys[0]]),
                tuple(rows[rot]) if rot else None, "rpy", relative, f"{file}: {field}")


ROTATION_COLUMNS = {"rotvec": ("rx", "ry", "rz"), "rpy": ("roll", "pitch", "yaw")}


def _columns(p: int, pose: bool) -> dict[str, tuple[str, ...]]:
    pos = ("x", "y") if p == 2 else ("x", "y", "z")
    if not pose:
        return {"": ("t", *pos)}
    return {k: ("t", *pos, *cols) for k, cols in ROTATION_COLUMNS.items()}


def read_csv(source, name: str, p: int, pose: bool, relative: bool) -> Trajectory:
    """Read and check a trajectory CSV; ConfigError names the file, the column and the row."""
    try:
        text = source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PathError(name, "<file>", str(source), f"cannot read: {exc}") from None
    lines = [(i + 1, ln.split("#", 1)[0].strip()) for i, ln in enumerate(text.splitlines())]
    lines = [(i, ln) for i, ln in lines if ln]
    if not lines:
        raise PathError(name, "<header>", "", "empty file (expected a header row)")
    header = tuple(h.strip() for h in lines[0][1].split(","))
    choices = _columns(p, pose)
    kind = next((k for k, cols in choices.items() if cols == header), None)
    if kind is None:
        raise PathError(name, "<header>", ",".join(header), "expected the columns "
                          + " or ".join(",".join(c) for c in choices.values()))
    rows = []
    for line_no, ln in lines[1:]:
        cells = ln.split(",")
        if len(cells) != len(header):
            raise PathError(name, f"row {line_no}", ln, f"expected {len(header)} columns "
                              f"({','.join(header)}), got {len(cells)}")
        row = []
        for col, cell in zip(header, cells):
            try:
                x = float(cell)
            except ValueError:
                raise PathError(name, f"{col} (row {line_no})", cell.strip(), "not a number") from None
            if not math.isfinite(x):
                raise PathError(name, f"{col} (row {line_no})", cell.strip(), "must be finite")
            row.append(x)
        rows.append(row)
    if len(rows) < 2:
        raise PathError(name, "rows", len(rows), "needs at least two samples")
    t = [r[0] for r in rows]
    for k in range(1, len(t)):
        if not t[k] > t[k - 1]:
            raise PathError(name, f"t (row {lines[k + 1][0]})", t[k],
                              f"times must be strictly increasing (previous {t[k - 1]!r})")
    pts = tuple(tuple(r[1:1 + p]) for r in rows)
    rot = tuple(tuple(r[1 + p:]) for r in rows) if pose else None
    return Trajectory("sampled", tuple(t), pts, rot, kind or "rpy", relative, name)


def work_path(w: dict, file: str, base, p: int, pose: bool) -> tuple[Trajectory | None, MotionLimits | None]:
    """The path and the motion limits of a ``[work]`` table (the keys of WORK_KEYS)."""
    relative = w.get("relative", False)
    if not isinstance(relative, bool):
        raise _err(file, "work.relative", relative, "expected true or false")
    if "waypoints" in w and "trajectory" in w:
        raise _err(file, "work.trajectory", w["trajectory"], "give waypoints or a trajectory file, "
                   "not both")
    path = None
    if "waypoints" in w:
        keys = ("position", "rpy") if pose else ("position",)
        path = waypoints(w["waypoints"], keys, {"position": p, "rpy": 3}, file, "work.waypoints",
                         relative)
    elif "trajectory" in w:
        name = w["trajectory"]
        if not isinstance(name, str):
            raise _err(file, "work.trajectory", name, "expected the path of a CSV file")
        path = read_csv(base / name, str(name), p, pose, relative)
    elif relative:
        raise _err(file, "work.relative", True, "needs waypoints or a trajectory")
    m = p + 3 if pose else p
    limits = (motion_limits(w["motion_limits"], m, file, "work.motion_limits",
                            "one per task coordinate") if "motion_limits" in w else None)
    return path, limits


def null_path(c: dict, file: str, n: int) -> tuple[Trajectory | None, MotionLimits | None]:
    """The path and the motion limits of a ``[null]`` table (the keys of NULL_KEYS)."""
    relative = c.get("relative", False)
    if not isinstance(relative, bool):
        raise _err(file, "null.relative", relative, "expected true or false")
    path = None
    if "waypoints" in c:
        for key in ("q_cmd", "blend_time"):
            if key in c:
                raise _err(file, f"null.{key}", c[key], "not with null.waypoints (the waypoints "
                           "are the joint command)")
        path = waypoints(c["waypoints"], ("q",), {"q": n}, file, "null.waypoints", relative)
    elif relative:
        raise _err(file, "null.relative", True, "needs waypoints")
    limits = (motion_limits(c["motion_limits"], n, file, "null.motion_limits", "one per joint")
              if "motion_limits" in c else None)
    return path, limits
