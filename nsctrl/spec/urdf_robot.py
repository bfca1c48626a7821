"""Robots described by a URDF: the spec (data) and its robot-file form.

A robot TOML file that points at a URDF (``nsctrl/robots/panda.toml``)::

    name = "panda"
    urdf = "panda.urdf"        # relative to this file
    tip = "panda_link8"        # default: the only leaf of the tree
    # base = "panda_link0"     # default: the root link
    gravity = 9.81             # g0 along -z of the base frame, m/s^2
    [payload]                  # optional, rigidly attached at the tip
    mass = 0.5                 # kg
    com = [0.0, 0.0, 0.05]     # m, tip frame
    inertia = [1e-3, 0, 0, 1e-3, 0, 1e-3]  # xx xy xz yy yz zz about the com, kg m^2

The chain itself (joints, bodies, limits) is read by :mod:`nsctrl.spec.urdf`; what the
derivation does with it is written in docs/spatial.md. :class:`URDFRobotSpec` implements
the robot-spec interface (:class:`nsctrl.spec.robot.RobotSpec`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType

from .reader import ConfigError, Table, Where, number, text, vector

__all__ = ["Payload", "URDFRobotSpec", "payload_from_dict", "urdf_spec", "urdf_robot_from_dict"]

_KEYS = ("name", "description", "urdf", "base", "tip", "gravity", "payload")


@dataclass(frozen=True)
class Payload:
    """A rigid payload at the tip: mass (kg), centre of mass (m, tip frame), inertia about the
    centre of mass (xx, xy, xz, yy, yz, zz, kg m^2, tip-frame axes)."""

    mass: float
    com: tuple = (0.0, 0.0, 0.0)
    inertia: tuple = (0.0,) * 6

    @classmethod
    def of(cls, value, where: str = "payload") -> "Payload | None":
        """A Payload from None, a Payload, a mass, or a dict with mass, com, inertia."""
        if value is None or isinstance(value, cls):
            return value
        d = {"mass": value} if isinstance(value, (int, float)) and not isinstance(value, bool) else value
        if isinstance(d, dict):
            d = {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}
        return payload_from_dict(d, Where("Robot.from_urdf", where))


def payload_from_dict(d, where: Where) -> Payload:
    """Validate a ``[payload]`` table (mass, com, inertia; the module docstring)."""
    t = Table(d, where, ("mass", "com", "inertia"))
    mass = t.get("mass", number, check=(lambda x: x >= 0, "must be >= 0 (kg)"))
    inertia = t.get("inertia", vector, default=(0.0,) * 6, n=6, what="xx, xy, xz, yy, yz, zz")
    xx, xy, xz, yy, yz, zz = inertia
    eig = sorted(_eigenvalues(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))))
    tol = 1e-9 * max(1e-12, eig[-1])
    if eig[0] < -tol:
        raise (where / "inertia").error(list(inertia), "not positive semidefinite")
    if eig[0] + eig[1] < eig[2] - tol:
        raise (where / "inertia").error(list(inertia), "breaks the triangle inequality of the "
                                        f"principal moments ({eig[0]:.4g} + {eig[1]:.4g} < {eig[2]:.4g})")
    return Payload(mass, t.get("com", vector, default=(0.0,) * 3, n=3, what="x, y, z"), inertia)


def _eigenvalues(A) -> list[float]:
    import numpy as np

    return list(np.linalg.eigvalsh(np.array(A, float)))


@dataclass(frozen=True)
class URDFRobotSpec:
    """A serial arm from a URDF (docs/interpretation.md section 5, docs/spatial.md).

    Attributes
    ----------
    name, description : str
    urdf : str
        Path of the URDF file.
    base, tip : str
        Links of the chain (resolved: the defaults filled in).
    gravity : float
        g0 >= 0 along -z of the base frame, m/s^2.
    payload : Payload or None
    chain : nsctrl.spec.urdf.Chain
        The parsed chain: joints (origins, axes, limits) and bodies.
    """

    name: str
    description: str
    urdf: str
    base: str
    tip: str
    gravity: float
    payload: Payload | None
    chain: object = field(repr=False, compare=False)

    # -- the robot-spec interface (nsctrl.spec.robot.RobotSpec) ---------------------
    position_dim = 3
    position_key = "position"
    tasks = MappingProxyType({"position": 3, "pose": 6})
    default_task = "pose"

    @property
    def n(self) -> int:
        """Number of moving joints."""
        return self.chain.n

    @property
    def source(self) -> str:
        """What messages name the robot by: its URDF file."""
        return self.urdf

    @property
    def summary(self) -> str:
        """One line about the kinematics, for progress messages."""
        return f"{self.n} joints, {self.base} -> {self.tip}"

    @property
    def joint_names(self) -> tuple:
        """The URDF's names of the moving joints, base to tip."""
        return self.chain.joint_names

    def joint_labels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Names of the joint angles and torques in metrics: the URDF's joint names, for both."""
        return self.joint_names, self.joint_names

    def model_id(self) -> str:
        """The id of the generated model: a hash of the chain's kinematic structure."""
        return self.chain.model_id()

    def kinematics(self):
        """What the generator needs (:func:`nsctrl.derive.pipeline.chain_for`): the chain."""
        return self.chain

    def param_values(self) -> dict:
        """The physical parameters by the block names of the manifest's ``params.robot``."""
        bodies, pl = self.chain.bodies, self.payload
        return {"m": [b.mass for b in bodies], "c": [x for b in bodies for x in b.com],
                "I": [x for b in bodies for x in b.inertia],
                "payload_m": (pl.mass if pl else 0.0,), "payload_c": pl.com if pl else (0.0,) * 3,
                "payload_I": pl.inertia if pl else (0.0,) * 6, "g0": (self.gravity,)}

    def perturbed(self, error) -> URDFRobotSpec:
        """The arm a :class:`~nsctrl.spec.disturbance.PlantError` makes of this one: each body's
        mass and inertia scaled, the payload replaced when the error gives one."""
        if error is None:
            return self
        bodies = tuple(replace(b, mass=b.mass * k, inertia=tuple(x * j for x in b.inertia))
                       for b, k, j in zip(self.chain.bodies, error.mass_scale, error.inertia_scale))
        return replace(self, chain=replace(self.chain, bodies=bodies),
                       payload=error.payload if error.payload is not None else self.payload)

    def limits(self) -> tuple[tuple[float, ...], ...]:
        """(lower, upper, velocity, effort) per joint from the URDF's ``<limit>`` (inf where none)."""
        js = self.chain.joints
        return tuple(tuple(getattr(j, k) for j in js) for k in ("lower", "upper", "velocity", "effort"))

    def read_payload(self, value: object, where: Where) -> Payload:
        """A ``[plant.payload]`` table."""
        return payload_from_dict(value, where)

    def missing(self, what: str) -> str | None:
        """What the robot lacks for ``what`` (``"quantum"``: a URDF gives no encoders;
        ``"tau_max"``: the effort limits are the file's), or None."""
        if what == "quantum":
            return f"needs encoder data, which the URDF robot {self.name!r} does not give"
        return None

    def reach(self):
        """Not defined for a spatial arm (see :meth:`reach_problem`)."""
        raise ValueError(f"reach(): {self.name!r} is not a planar arm")

    def reach_problem(self, x_cmd, points) -> str | None:
        """Why the tip cannot reach ``x_cmd``, or None: farther from the first joint than the
        length of the chain of joint origins ``points`` (of q(0), base to tip)."""
        reach = sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))
        r = math.dist(x_cmd, points[0])
        if r <= reach:
            return None
        return f"out of reach: {r:.4g} m from the first joint, the arm reaches {reach:.4g} m"

    def quantum(self):
        """A URDF gives no encoders: always a :class:`ConfigError`."""
        raise ConfigError(self.urdf, "actuators", None, "a URDF robot has no encoder data")

    def tau_max(self) -> tuple[float, ...]:
        """Effort limit per joint from the URDF, N m (N for a prismatic joint)."""
        return tuple(j.effort for j in self.chain.joints)


def urdf_spec(path, *, base=None, tip=None, gravity=9.81, payload=None, name=None,
              description="") -> URDFRobotSpec:
    """Read a URDF into a :class:`URDFRobotSpec`.

    Raises
    ------
    nsctrl.spec.urdf.URDFError
        The file is not a chain nsctrl can model (one line: file, element, problem).
    ConfigError
        gravity or payload is invalid.
    """
    from .urdf import load_chain  # the URDF parser (and NumPy) only when a URDF is read

    if isinstance(gravity, bool) or not isinstance(gravity, (int, float)) or \
            not math.isfinite(gravity) or gravity < 0:
        raise ConfigError(str(path), "gravity", gravity, "must be a finite number >= 0 (m/s^2)")
    chain = load_chain(path, base=base, tip=tip)
    return URDFRobotSpec(name=name or Path(path).stem, description=description, urdf=str(path),
                         base=chain.base, tip=chain.tip, gravity=float(gravity),
                         payload=Payload.of(payload), chain=chain)


def urdf_robot_from_dict(d: dict, file: str, prefix: str = "", base_dir: Path | None = None) -> URDFRobotSpec:
    """Validate a robot table with ``urdf = ...`` (format: the module docstring)."""
    where = Where(file, prefix.rstrip("."))
    t = Table(d, where, _KEYS)
    ref = t.get("urdf", text)
    path = (base_dir if base_dir is not None else Path(file).parent) / ref
    payload = payload_from_dict(d["payload"], where / "payload") if "payload" in t else None
    return urdf_spec(path, base=t.get("base", text, default=None), tip=t.get("tip", text, default=None),
                     gravity=t.get("gravity", number, default=9.81,
                                   check=(lambda x: x >= 0, "must be >= 0 (m/s^2)")),
                     payload=payload, name=t.get("name", text, default=Path(file).stem),
                     description=t.get("description", text, default=""))
