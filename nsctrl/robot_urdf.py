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

The chain itself (joints, bodies, limits) is read by :mod:`derive.urdf`; what the
derivation does with it is written in docs/spatial.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from .config import ConfigError, _number, _Table, _text, _vector, _Where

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
        return payload_from_dict(d, _Where("Robot.from_urdf", where))


def payload_from_dict(d, where: _Where) -> Payload:
    t = _Table(d, where, ("mass", "com", "inertia"))
    mass = t.get("mass", _number, check=(lambda x: x >= 0, "must be >= 0 (kg)"))
    inertia = t.get("inertia", _vector, default=(0.0,) * 6, n=6, what="xx, xy, xz, yy, yz, zz")
    xx, xy, xz, yy, yz, zz = inertia
    eig = sorted(_eigenvalues(((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))))
    tol = 1e-9 * max(1e-12, eig[-1])
    if eig[0] < -tol:
        raise (where / "inertia").error(list(inertia), "not positive semidefinite")
    if eig[0] + eig[1] < eig[2] - tol:
        raise (where / "inertia").error(list(inertia), "breaks the triangle inequality of the "
                                        f"principal moments ({eig[0]:.4g} + {eig[1]:.4g} < {eig[2]:.4g})")
    return Payload(mass, t.get("com", _vector, default=(0.0,) * 3, n=3, what="x, y, z"), inertia)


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
    chain : derive.urdf.Chain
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

    @property
    def n(self) -> int:
        return self.chain.n

    @property
    def joint_names(self) -> tuple:
        return self.chain.joint_names

    def tau_max(self) -> tuple[float, ...]:
        """Effort limit per joint from the URDF, N m (N for a prismatic joint)."""
        return tuple(j.effort for j in self.chain.joints)


def urdf_spec(path, *, base=None, tip=None, gravity=9.81, payload=None, name=None,
              description="") -> URDFRobotSpec:
    """Read a URDF into a :class:`URDFRobotSpec`.

    Raises
    ------
    derive.urdf.URDFError
        The file is not a chain nsctrl can model (one line: file, element, problem).
    ConfigError
        gravity or payload is invalid.
    """
    from derive.urdf import load_chain

    if isinstance(gravity, bool) or not isinstance(gravity, (int, float)) or \
            not math.isfinite(gravity) or gravity < 0:
        raise ConfigError(str(path), "gravity", gravity, "must be a finite number >= 0 (m/s^2)")
    chain = load_chain(path, base=base, tip=tip)
    return URDFRobotSpec(name=name or Path(path).stem, description=description, urdf=str(path),
                         base=chain.base, tip=chain.tip, gravity=float(gravity),
                         payload=Payload.of(payload), chain=chain)


def urdf_robot_from_dict(d: dict, file: str, prefix: str = "", base_dir: Path | None = None) -> URDFRobotSpec:
    """Validate a robot table with ``urdf = ...`` (format: the module docstring)."""
    where = _Where(file, prefix.rstrip("."))
    t = _Table(d, where, _KEYS)
    ref = t.get("urdf", _text)
    path = (base_dir if base_dir is not None else Path(file).parent) / ref
    payload = payload_from_dict(d["payload"], where / "payload") if "payload" in t else None
    return urdf_spec(path, base=t.get("base", _text, default=None), tip=t.get("tip", _text, default=None),
                     gravity=t.get("gravity", _number, default=9.81,
                                   check=(lambda x: x >= 0, "must be >= 0 (m/s^2)")),
                     payload=payload, name=t.get("name", _text, default=Path(file).stem),
                     description=t.get("description", _text, default=""))
