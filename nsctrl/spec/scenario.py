"""Scenario files: TOML in, a frozen, validated :class:`Scenario` out.

A *scenario file* (``nsctrl/scenarios/*.toml``) describes one run: the robot, the
initial state, the work-space and joint-space commands, the observers,
sensing/actuation realism and one or more null-space controllers
(docs/interpretation.md sections 3 and 4, docs/controller.md). The parts are read by
:mod:`nsctrl.spec.task`, :mod:`nsctrl.spec.parts` and :mod:`nsctrl.spec.disturbance`
with the one reader toolkit (:mod:`nsctrl.spec.reader`); any problem raises a one-line
:class:`~nsctrl.spec.reader.ConfigError` ``"<file>: <field> = <value!r>: <what is wrong>"``.

Units are SI throughout: m, kg, kg m^2, s, rad, rad/s, N m, A.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from ..trajectory import spec as trajectory_spec
from .disturbance import Disturbance, Noise, PlantError, read_disturbances
from .parts import (GAINS, Actuation, Gains, JointDOB, Limits, NullCommand, Sensing, Singularity,
                    read_gains)
from .reader import (AT_LEAST_ONE, NONNEGATIVE, POSITIVE, ConfigError, Table, Where, data_dir,
                     flag, integer, is_name, number, per_joint, read_toml, shipped_names, text, vector)
from .robot import RobotSpec, preset_robot, robot_file, robot_names
from .planar import robot_from_dict
from .task import WorkSpace, read_work
from ..null.potential import margin_problem

__all__ = ["Scenario", "scenario_from_dict", "load_scenario", "scenario_names"]


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``nsctrl/scenarios/``."""
    return shipped_names("scenarios")


@dataclass(frozen=True)
class Scenario:
    """One run: robot, initial state, commands, observers and controllers.

    Attributes
    ----------
    name, description : str
    path : str or None
        The file it was read from (None for a dictionary).
    robot : RobotSpec
        A planar or a URDF arm (the robot-spec interface, :mod:`nsctrl.spec.robot`).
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

        Parameters
        ----------
        name : str
            A controller of the scenario's ``[controllers]`` table (``pid``, ``nso``, ...).

        Raises
        ------
        ConfigError
            (a ValueError) if the scenario has no such controller.
        """
        return replace(self, controller=select(name, self.controllers,
                                                Where(self.path or self.name, "controller")))


SCENARIO_KEYS = ("name", "description", "duration", "Ts", "substeps", "record_every",
                  "controller", "robot", "initial", "work", "null", "dob", "sensing",
                  "actuation", "singularity", "limits", "disturbance", "noise", "plant",
                  "controllers",
                  "franka")  # the robot loop's table: validated by nsctrl/franka/table.py


def select(name: object, controllers: tuple, where: Where) -> str:
    names = [k for k, _ in controllers]
    if name not in names:
        raise where.error(name, f"no such controller in this scenario (available: {', '.join(names)})")
    return name


def read_robot(value: object, where: Where, base) -> RobotSpec:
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
    t = Table(value, where, (key,))  # checked above, with a better message; the schema's variant
    if key == "preset":
        return preset_robot(t.get("preset", text, choices=tuple(robot_names())))
    source = base / t.get("file", text)
    return robot_file(source, str(source), where / key)



def _limit_avoidance(c: Table, robot, n: int) -> dict:
    """``[null] limit_margin`` and ``limit_gain`` (both or neither; :mod:`nsctrl.null`)."""
    if "limit_margin" not in c and "limit_gain" not in c:
        return {}
    for key, other in (("limit_margin", "limit_gain"), ("limit_gain", "limit_margin")):
        if key not in c:
            raise (c.where / other).error(c.d[other], f"needs [null] {key} as well")
    margin = c.get("limit_margin", per_joint, n=n, check=NONNEGATIVE)
    gain = c.get("limit_gain", per_joint, n=n, check=NONNEGATIVE)
    lower, upper = robot.limits()[:2]
    problem = margin_problem(margin, lower, upper)
    if problem:
        raise (c.where / "limit_margin").error(c.d["limit_margin"], problem)
    return {"limit_margin": margin, "limit_gain": gain}


def _settings(t: Table, robot, n: int, q0: tuple, duration: float, base) -> dict:
    """The parts of a scenario after its robot, initial state and timing, by field name (read
    in this order, so that the first problem of a file is the one reported)."""
    parts = {"work": read_work(t, robot, base)}
    o = t.table("dob", ("g_dis", "J_n"), required=True)
    parts["dob"] = JointDOB(g_dis=o.get("g_dis", number, check=POSITIVE),
                            J_n=o.get("J_n", vector, default=None, n=n, check=POSITIVE))
    c = t.table("null", ("q_cmd", "blend_time", "limit_margin", "limit_gain",
                         *trajectory_spec.NULL_KEYS))
    try:  # [[null.waypoints]], [null.motion_limits] (nsctrl/trajectory/spec.py)
        null_path, null_limits = trajectory_spec.null_path(c.d, c.where.file, n)
    except trajectory_spec.PathError as e:
        raise ConfigError(e.file, e.field, e.value, e.problem) from None
    parts["null"] = NullCommand(q_cmd=c.get("q_cmd", vector, default=q0, n=n),
                                blend_time=c.get("blend_time", number, default=0.0, check=NONNEGATIVE),
                                path=null_path, motion_limits=null_limits,
                                **_limit_avoidance(c, robot, n))
    s = t.table("sensing", ("quantize", "velocity", "g_v"))
    parts["sensing"] = Sensing(
        quantize=s.get("quantize", flag, default=False),
        velocity=s.get("velocity", text, default="measured", choices=("measured", "pseudo-diff")),
        g_v=s.get("g_v", number, default=1000.0, check=POSITIVE))
    a = t.table("actuation", ("torque_limit",))
    parts["actuation"] = Actuation(torque_limit=a.get("torque_limit", flag, default=False))
    parts["disturbance"], parts["noise"], parts["plant"] = read_disturbances(t, robot, n, duration)
    lim = t.table("limits", ("action",))
    parts["limits"] = Limits(action=lim.get("action", text, default="stop", choices=("stop", "report")))
    g = t.table("singularity", ("cond_max", "action", "damping"))
    parts["singularity"] = Singularity(
        cond_max=g.get("cond_max", number, default=1e4,
                       check=(lambda x: x > 1, "must be > 1 (a condition number)")),
        action=g.get("action", text, default="damp", choices=("damp", "stop")),
        damping=g.get("damping", number, default=0.01, check=NONNEGATIVE))
    for on, where, what in ((parts["sensing"].quantize, s.where / "quantize", "quantum"),
                            (parts["actuation"].torque_limit, a.where / "torque_limit", "tau_max")):
        problem = robot.missing(what) if on else None
        if problem:
            raise where.error(True, problem)
    return parts


def _controllers(t: Table, n: int, file: str, controller: str | None) -> dict:
    """``[controllers.*]`` in file order and the selected one."""
    ct = t.table("controllers", tuple(GAINS), required=True)
    if not ct.d:
        raise ct.where.error(ct.d, f"expected at least one of {', '.join(GAINS)}")
    controllers = tuple((k, ct.get(k, read_gains, cls=GAINS[k], n=n)) for k in ct.d)
    selected = t.get("controller", text, default=controllers[0][0])
    selected = select(selected, controllers, t.where / "controller")
    if controller is not None:
        selected = select(controller, controllers, Where(file, "controller"))
    return dict(controllers=controllers, controller=selected)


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
    t = Table(d, Where(file), SCENARIO_KEYS)
    robot = t.get("robot", read_robot, base=Path(file).parent if base is None else base)
    n = robot.n
    initial = t.table("initial", ("q", "dq"), required=True)
    q0 = initial.get("q", vector, n=n)
    duration = t.get("duration", number, check=POSITIVE)
    Ts = t.get("Ts", number, check=(
        lambda x: 0 < x <= duration and math.isfinite(duration / x),
        f"must be > 0 and <= duration = {duration!r} (and duration / Ts finite)"))
    settings = _settings(t, robot, n, q0, duration, Path(file).parent if base is None else base)
    settings.update(_controllers(t, n, file, controller))
    return Scenario(
        name=t.get("name", text, default=Path(file).stem),
        description=t.get("description", text, default=""),
        path=None if file == "<scenario>" else file,
        robot=robot,
        q0=q0,
        dq0=initial.get("dq", vector, default=(0.0,) * n, n=n),
        duration=duration,
        Ts=Ts,
        substeps=t.get("substeps", integer, default=1, check=AT_LEAST_ONE),
        record_every=t.get("record_every", integer, default=1, check=AT_LEAST_ONE),
        **settings,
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
    if is_name(name_or_path):
        names = scenario_names()
        if name_or_path not in names:
            raise ConfigError("<scenario>", "name", name_or_path,
                              f"no such shipped scenario (available: {', '.join(names)}),"
                              " and not a .toml path")
        base = data_dir("scenarios")
        source, label = base / f"{name_or_path}.toml", f"{name_or_path}.toml"
    else:
        source = Path(name_or_path)
        base, label = source.parent, str(name_or_path)
    scenario = scenario_from_dict(read_toml(source, label), label, controller, base=base)
    return replace(scenario, path=str(source))
