"""Seeded random serial-chain URDFs and their Pinocchio reference, for the tests.

:func:`random_chain_urdf` writes the text of a valid URDF: a root link ``base``
(with mass, which does not move), n moving joints ``joint1..jointn`` with child
links ``link1..linkn``, the flange frame ``tip`` fixed to ``linkn``, and beyond
it a ``hand`` with two prismatic fingers (the second a mimic joint). Floats are
written with ``repr``, so the file holds exactly the drawn numbers.

:func:`pinocchio_reference` is the oracle: Pinocchio's own URDF parser, fixed
base, every joint off the path from base to tip locked at its neutral
configuration (zero) by ``buildReducedModel``; it does not use
:mod:`nsctrl.spec.urdf`.

References: Pinocchio, ``buildModelFromUrdf`` and ``buildReducedModel``,
https://stack-of-tasks.github.io/pinocchio/ ; URDF XML specification,
http://wiki.ros.org/urdf/XML.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin


def _f(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _rpy_of(R: np.ndarray) -> np.ndarray:
    """URDF roll, pitch, yaw of a rotation matrix (R = Rz(y) Ry(p) Rx(r)), rad."""
    return np.array([np.arctan2(R[2, 1], R[2, 2]), -np.arcsin(np.clip(R[2, 0], -1, 1)),
                     np.arctan2(R[1, 0], R[0, 0])])


def _rpy_matrix(rpy) -> np.ndarray:
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _origin(rng, scale: float = 0.4) -> str:
    return f'<origin xyz="{_f(rng.uniform(-scale, scale, 3))}" rpy="{_f(rng.uniform(-np.pi, np.pi, 3))}"/>'


def _inertial(rng, mass_range=(0.2, 5.0)) -> str:
    """Random mass, com and a valid inertia tensor (triangle inequality), sometimes rotated by rpy."""
    a, b = rng.uniform(1e-3, 5e-2, 2)
    moments = np.array([a, b, rng.uniform(abs(a - b), a + b)])
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    style = rng.integers(3)  # 0: rpy only, 1: full tensor only, 2: both
    rpy = _rpy_of(R) if style == 0 else rng.uniform(-np.pi, np.pi, 3) if style == 2 else np.zeros(3)
    R_tensor = np.eye(3) if style == 0 else R if style == 1 else _rpy_matrix(rpy).T @ R
    I = R_tensor @ np.diag(moments) @ R_tensor.T
    return (f'<inertial><origin xyz="{_f(rng.uniform(-0.15, 0.15, 3))}" rpy="{_f(rpy)}"/>'
            f'<mass value="{_f(rng.uniform(*mass_range))}"/>'
            f'<inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" iyy="{_f(I[1, 1])}" '
            f'iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/></inertial>')


def _axis(rng) -> np.ndarray:
    """A random axis: a coordinate axis now and then, otherwise any direction, not always unit."""
    if rng.random() < 0.25:
        return np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
    v = rng.normal(size=3)
    return v / np.linalg.norm(v) * (1.0 if rng.random() < 0.7 else rng.uniform(0.5, 2.0))


def random_chain_urdf(rng: np.random.Generator, n: int, *, prismatic: bool = True,
                      fixed_links: bool = True, hand: bool = True, fingers: bool = True) -> str:
    """Text of a random valid serial-chain URDF with n moving joints; the tip link is ``"tip"``.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    n : int
        Moving joints (revolute, continuous and, if ``prismatic``, prismatic).
    prismatic : bool
        Let some joints be prismatic.
    fixed_links : bool
        Insert massless fixed frames before some joints and fixed massive side links.
    hand, fingers : bool
        A fixed ``hand`` body beyond ``tip``; two prismatic fingers on it (off the chain).
    """
    out = [f'<robot name="random{n}">', f'<link name="base">{_inertial(rng)}</link>']
    parent = "base"
    kinds = ["revolute", "continuous"] + (["prismatic"] if prismatic else [])
    for i in range(1, n + 1):
        if fixed_links and rng.random() < 0.4:
            out += [f'<link name="frame{i}"/>', f'<joint name="frame{i}_joint" type="fixed">{_origin(rng)}'
                    f'<parent link="{parent}"/><child link="frame{i}"/></joint>']
            parent = f"frame{i}"
        kind = kinds[rng.integers(len(kinds))]
        lo = rng.uniform(-3.0, -0.1) if kind == "revolute" else rng.uniform(-0.3, 0.0)
        limit = (f'<limit effort="{_f(rng.uniform(1, 100))}" velocity="{_f(rng.uniform(0.5, 3))}"'
                 + ("" if kind == "continuous" else f' lower="{_f(lo)}" upper="{_f(lo + rng.uniform(0.1, 3))}"')
                 + "/>")
        out += [f'<link name="link{i}">{_inertial(rng)}</link>',
                f'<joint name="joint{i}" type="{kind}">{_origin(rng)}<parent link="{parent}"/>'
                f'<child link="link{i}"/><axis xyz="{_f(_axis(rng))}"/>{limit}</joint>']
        parent = f"link{i}"
        if fixed_links and rng.random() < 0.3:
            out += [f'<link name="housing{i}">{_inertial(rng, (0.05, 1.0))}</link>',
                    f'<joint name="housing{i}_joint" type="fixed">{_origin(rng, 0.1)}'
                    f'<parent link="link{i}"/><child link="housing{i}"/></joint>']
    out += ['<link name="tip"/>', f'<joint name="tip_joint" type="fixed">{_origin(rng, 0.1)}'
            f'<parent link="{parent}"/><child link="tip"/></joint>']
    if hand:
        out += [f'<link name="hand">{_inertial(rng, (0.3, 1.0))}</link>',
                f'<joint name="hand_joint" type="fixed">{_origin(rng, 0.05)}'
                '<parent link="tip"/><child link="hand"/></joint>']
        for side, mimic in ((("left", ""), ("right", '<mimic joint="finger_left_joint"/>')) if fingers else ()):
            out += [f'<link name="finger_{side}">{_inertial(rng, (0.01, 0.1))}</link>',
                    f'<joint name="finger_{side}_joint" type="prismatic">{_origin(rng, 0.1)}'
                    f'<parent link="hand"/><child link="finger_{side}"/><axis xyz="{_f(_axis(rng))}"/>'
                    f'<limit effort="20.0" velocity="0.2" lower="0.0" upper="0.04"/>{mimic}</joint>']
    return "\n".join(out + ["</robot>"]) + "\n"


def pinocchio_reference(urdf_text_or_path, base: str, tip: str):
    """Pinocchio's model of the chain from ``base`` to ``tip`` of a URDF.

    Parameters
    ----------
    urdf_text_or_path : str or os.PathLike
        URDF text (a string starting with ``<``) or the path of a URDF file.
    base, tip : str
        Link names.

    Returns
    -------
    (pinocchio.Model, pinocchio.Data, int)
        The fixed-base model reduced to the joints between base and tip (every other
        joint locked at zero), its data and the frame id of the tip link. Its
        velocity vector is the chain's dq, in chain order; a continuous joint has
        nq = 2 (cos, sin): make configurations with :func:`pinocchio_q`.
    """
    text = urdf_text_or_path
    if isinstance(text, str) and text.lstrip().startswith("<"):
        model = pin.buildModelFromXML(text)
    else:
        model = pin.buildModelFromUrdf(os.fspath(text))
    keep, j = [], model.frames[model.getFrameId(tip, pin.BODY)].parentJoint
    stop = model.frames[model.getFrameId(base, pin.BODY)].parentJoint
    while j != stop:
        if j == 0:
            raise ValueError(f"{tip} is not below {base}")
        keep.append(j)
        j = model.parents[j]
    lock = [j for j in range(1, model.njoints) if j not in keep]
    reduced = pin.buildReducedModel(model, lock, pin.neutral(model))
    return reduced, reduced.createData(), reduced.getFrameId(tip, pin.BODY)


def pinocchio_q(model, q) -> np.ndarray:
    """Pinocchio's configuration of joint coordinates q (angles, m): exp from the neutral one."""
    return pin.integrate(model, pin.neutral(model), np.asarray(q, dtype=float))
