"""Construction of a robot model from its spec, for :class:`nsctrl.model.Robot`.

What a :class:`~nsctrl.model.Robot` is made of before any of its methods is called: the
generated model of its spec found (or, for a URDF nsctrl has not seen, derived:
:mod:`nsctrl.derived`) and loaded as a :class:`~nsctrl.library.Library`, the parameter
vector p packed by the layout its manifest records (the spec's physical parameters and a
plant's drive terms), the model's functions bound to p; the spec of a planar arm from
link data; a perturbed plant's spec; the joint limits' record. The flow is one way:
spec, derived, library -> construction -> model.

Units: lengths m, masses kg, inertias kg m^2, gravity m/s^2, armature kg m^2, damping
N m s/rad, friction N m.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from .derived import ensure_generated
from .library import Library
from .spec import robot_from_dict

#: The generated functions a Robot binds to its p (those its manifest has).
MODEL_FUNCTIONS = ("R", "S", "g", "U", "fk", "J", "Jdot", "Rdot", "h", "qdd", "points", "rk4",
                   "energy", "dgdq", "pose")

#: The plant's drive terms of p, per joint (manifest blocks).
JOINT_DYNAMICS = ("armature", "damping", "friction")


def joint_dynamics_values(n: int, joint_dynamics=None) -> dict:
    """The plant's drive terms of p (manifest blocks ``armature``, kg m^2, ``damping``,
    N m s/rad, ``friction``, N m) from anything with those per-joint attributes, such as a
    scenario's ``[plant]``; missing or empty: zero, the rigid arm (1)."""
    out = {}
    for name in JOINT_DYNAMICS:
        v = getattr(joint_dynamics, name, ()) if joint_dynamics is not None else ()
        out[name] = tuple(v) if len(v) else (0.0,) * n
    return out


def perturbed(spec, error):
    """The robot a :class:`~nsctrl.spec.disturbance.PlantError` makes of ``spec`` (each link's or
    body's mass and inertia scaled, a URDF arm's payload replaced when one is given)."""
    return spec.perturbed(error)


def model_id_of(spec) -> str:
    """The model id of a robot spec (a URDF nsctrl has not seen is derived first), as
    :class:`~nsctrl.model.Robot` finds it."""
    return ensure_generated(spec)[0]


@dataclass(frozen=True)
class JointLimits:
    """Per joint: position range (rad or m), speed (rad/s or m/s) and effort (N m or N); inf
    where none is given."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def joint_limits(spec) -> JointLimits:
    """The :class:`JointLimits` of a robot spec (its ``limits()``: lower, upper, velocity,
    effort, as float arrays)."""
    return JointLimits(*(np.array(v, float) for v in spec.limits()))


@dataclass(frozen=True)
class LoadedModel:
    """A spec's generated model, loaded: its id, its :class:`~nsctrl.library.Library`, the
    parameter vector p (read-only) and the model's functions bound to p, by name
    (those of :data:`MODEL_FUNCTIONS` the manifest has)."""

    model_id: str
    lib: Library
    p: np.ndarray
    functions: dict


def load_model(spec, joint_dynamics=None) -> LoadedModel:
    """Find (or derive), compile and load the generated model of ``spec`` and bind its
    functions to p: the spec's parameter values and the drive terms of ``joint_dynamics``
    (:func:`joint_dynamics_values`; None: the rigid arm (1)). A model derived here says on
    stderr how long compiling took."""
    model_id, derived = ensure_generated(spec)
    t0 = time.perf_counter()
    lib = Library(model_id)
    if derived:
        print(f"nsctrl: {spec.source}: compiled in {time.perf_counter() - t0:.1f} s",
              file=sys.stderr, flush=True)
    p = lib.pack("robot", None, {**spec.param_values(),
                                 **joint_dynamics_values(spec.n, joint_dynamics)})
    p.setflags(write=False)
    functions = {name: lib.function(name, p) for name in MODEL_FUNCTIONS if lib.has_function(name)}
    return LoadedModel(model_id, lib, p, functions)


def planar_spec(lengths, masses, inertias, com=None, gravity=9.81):
    """The spec of a planar arm from link data (docs/interpretation.md section 1), validated
    as a robot file's ``[robot]`` table would be (errors name ``Robot.planar``); the arguments
    and their units are :meth:`nsctrl.model.Robot.planar`'s."""
    d = {"lengths": _listed(lengths), "masses": _listed(masses), "inertias": _listed(inertias),
         "gravity": gravity}
    if com is not None:
        d["com"] = _listed(com)
    return robot_from_dict(d, file="Robot.planar")


def checked_gravity(gravity) -> float:
    """``gravity`` (g0, m/s^2) as a float; ValueError unless a finite number >= 0."""
    if not (isinstance(gravity, (int, float)) and math.isfinite(gravity) and gravity >= 0):
        raise ValueError(f"gravity = {gravity!r}: must be a finite number >= 0 (m/s^2)")
    return float(gravity)


def _listed(v):
    """Sequences become lists (for the validator); anything else is passed through to be rejected."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return list(v)
    return v
