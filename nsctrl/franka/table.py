"""The ``[franka]`` table of a robot scenario: what the 1 kHz torque loop needs (docs/franka.md).

A robot scenario (``fr3-pose``, ``fr3-null-sweep``) is an ordinary scenario (it loads,
simulates and checks as any other: its ``[initial] q`` is franka-sim's start posture, its
``[work]`` and ``[null]`` the targets from there) plus this table, which
``nsctrl.config`` leaves to this module::

    [franka]
    targets = "relative"     # or "absolute": the scenario's targets as written
    task_blend = 2.0         # s: the task command's quintic blend from the measured pose
    torque_rate = 980.0      # N m/s: per-cycle change of the sent torque (FCI: 1000)
    joint_margin = 0.05      # rad: nearer a position limit than this ends the motion
    velocity_fraction = 0.5  # of the URDF velocity limit: faster ends the motion
                             # (up to 2: above 1 the robot's own reflex comes first)
    mass_tolerance = 1e-3    # relative (Frobenius) difference of the robot's mass matrix
    pose_tolerance = 1e-3    # m and rad: of the robot's flange pose (O_T_EE)
    keep_core_awake = true   # the loop's core kept out of idle while it runs (a spinner
                             # at SCHED_IDLE on that core: docs/franka.md, "Timing")
    [[franka.waypoint]]      # optional: null-space joint command waypoints (else [null])
    t = 6.0                  # s, increasing
    q = [...]                # rad, like null.q_cmd (relative: offsets from [initial] q)

With ``targets = "relative"`` the offsets of the targets from the scenario's ``[initial]``
posture (flange position, flange rotation in the base frame, null-space joint commands)
are applied to the posture the arm is measured in, so the scenario works wherever the
arm stands.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..spec import ConfigError, Scenario, eval_pi, load_scenario

FCI_TORQUE_RATE = 1000.0  # N m/s, the FCI's limit on the commanded torque's rate
KEYS = ("targets", "task_blend", "torque_rate", "joint_margin", "velocity_fraction",
        "mass_tolerance", "pose_tolerance", "keep_core_awake", "waypoint")


@dataclass(frozen=True)
class Waypoint:
    """A null-space joint command q (rad, the scenario's frame) reached at time t (s)."""

    t: float
    q: tuple[float, ...]


@dataclass(frozen=True)
class FrankaSpec:
    """The robot-side data of a scenario (units as in the module docstring)."""

    targets: str = "relative"
    task_blend: float = 2.0
    torque_rate: float = 980.0
    joint_margin: float = 0.05
    velocity_fraction: float = 0.5
    mass_tolerance: float = 1e-3
    pose_tolerance: float = 1e-3
    keep_core_awake: bool = True
    waypoints: tuple[Waypoint, ...] = ()


def _num(d: dict, key: str, file: str, default: float, lo: float, hi: float,
         open_lo: bool = True) -> float:
    v = d.get(key, default)
    try:
        x = eval_pi(v) if isinstance(v, str) else float(v)
    except (TypeError, ValueError):
        raise ConfigError(file, f"franka.{key}", v, "must be a number") from None
    if isinstance(v, bool) or not math.isfinite(x) or not (lo < x if open_lo else lo <= x) \
            or x > hi:
        raise ConfigError(file, f"franka.{key}", v, f"must be in {'(' if open_lo else '['}"
                          f"{lo:g}, {hi:g}]")
    return x


def _waypoints(items, file: str, n: int, duration: float) -> tuple[Waypoint, ...]:
    if not isinstance(items, list):
        raise ConfigError(file, "franka.waypoint", items, "must be an array of tables")
    out, last = [], 0.0
    for i, w in enumerate(items):
        where = f"franka.waypoint[{i}]"
        if not isinstance(w, dict) or set(w) - {"t", "q"} or not {"t", "q"} <= set(w):
            raise ConfigError(file, where, w, "must be a table with t and q (and nothing else)")
        t = _num(w, "t", file, 0.0, last, duration)
        q = w["q"]
        if not isinstance(q, list) or len(q) != n:
            raise ConfigError(file, f"{where}.q", q, f"must be {n} joint angles")
        try:
            qv = tuple(eval_pi(x) if isinstance(x, str) else float(x) for x in q)
        except (TypeError, ValueError):
            raise ConfigError(file, f"{where}.q", q, "must be numbers") from None
        out.append(Waypoint(t, qv))
        last = t
    return tuple(out)


def franka_from_dict(d: dict, file: str, n: int, duration: float) -> FrankaSpec:
    """Validate a ``[franka]`` table (unknown keys and impossible values: ConfigError)."""
    if not isinstance(d, dict):
        raise ConfigError(file, "franka", d, "must be a table")
    for k in d:
        if k not in KEYS:
            raise ConfigError(file, f"franka.{k}", d[k], f"unknown key (known: {', '.join(KEYS)})")
    awake = d.get("keep_core_awake", True)
    if not isinstance(awake, bool):
        raise ConfigError(file, "franka.keep_core_awake", awake, "must be true or false")
    targets = d.get("targets", "relative")
    if targets not in ("relative", "absolute"):
        raise ConfigError(file, "franka.targets", targets, 'must be "relative" or "absolute"')
    return FrankaSpec(
        targets=targets,
        task_blend=_num(d, "task_blend", file, 2.0, 0.0, duration, open_lo=False),
        torque_rate=_num(d, "torque_rate", file, 980.0, 0.0, FCI_TORQUE_RATE),
        joint_margin=_num(d, "joint_margin", file, 0.05, 0.0, 1.0, open_lo=False),
        velocity_fraction=_num(d, "velocity_fraction", file, 0.5, 0.0, 2.0),
        mass_tolerance=_num(d, "mass_tolerance", file, 1e-3, 0.0, 1.0),
        pose_tolerance=_num(d, "pose_tolerance", file, 1e-3, 0.0, 1.0),
        keep_core_awake=awake,
        waypoints=_waypoints(d.get("waypoint", []), file, n, duration))


def load(name_or_path: str, controller: str | None = None) -> tuple[Scenario, FrankaSpec]:
    """A robot scenario and its ``[franka]`` table (ConfigError naming file and field)."""
    scenario = load_scenario(name_or_path, controller=controller)
    path = Path(scenario.path) if scenario.path else None
    raw = {}
    if path is not None and path.is_file():
        with open(path, "rb") as f:
            raw = tomllib.load(f).get("franka", {})
    file = str(scenario.path or scenario.name)
    if scenario.work.x_cmd is None or len(scenario.work.x_cmd) != 3:
        raise ConfigError(file, "robot", scenario.robot.name, "the Franka needs a URDF arm")
    if not math.isclose(scenario.Ts, 1e-3, rel_tol=1e-9):
        raise ConfigError(file, "Ts", scenario.Ts, "must be 0.001 s, the FCI's rate (1 kHz)")
    return scenario, franka_from_dict(raw, file, scenario.n, scenario.duration)
