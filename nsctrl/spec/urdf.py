"""Serial chains from URDF files: the front end of the spatial model pipeline.

:func:`load_chain` reads a URDF with the ROS parser ``urdf_parser_py`` and reduces
its tree to what the derivation of a serial arm needs (docs/interpretation.md section 5): the
moving joints from a base link to a tip link (origin, axis, limits) and the one
rigid body each carries: its child link merged with every link fixed to it (also
beyond the tip: a hand) and every off-chain subtree whose moving joints are locked
at zero (fingers), as Pinocchio's ``buildReducedModel`` does. Mass fixed to the
base does not move and is dropped. Visuals and collisions (meshes) are never read.

URDF conventions: a joint's frame is its child link's frame at q = 0, placed by
``<origin xyz rpy>`` in the parent link's frame, R = Rz(yaw) Ry(pitch) Rx(roll);
``<axis>`` (default x) is in the joint frame; ``<inertial>`` holds the mass, the
centre of mass and axes (``<origin>``) and the inertia about the centre of mass in
those axes. Bodies merge by rotating each tensor into the carrying joint's frame
and the parallel-axis theorem. Transforms are plain Python floats, so that
:meth:`Chain.model_id` does not depend on a BLAS. Every problem is a one-line
:class:`URDFError`. Units: m, rad, kg, kg m^2, rad/s or m/s, N m or N.

References
----------
URDF XML specification (joint, link, inertial): http://wiki.ros.org/urdf/XML
urdf_parser_py: https://github.com/ros/urdf_parser_py (PyPI ``urdf-parser-py``)
R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008, ch. 2 (rigid-body inertia).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
from urdf_parser_py import urdf as _urdf
from urdf_parser_py.xml_reflection.core import ParseError as _ParseError

from . import ident
from .rotations import transform

MOVING = ("revolute", "continuous", "prismatic")
INERTIA_RTOL = 1e-9  # inertia checks, relative to the largest principal moment
INF = math.inf
_EYE = tuple(tuple(float(i == j) for j in range(4)) for i in range(4))


class URDFError(ValueError):
    """A URDF is unreadable or invalid, or not a chain nsctrl can model.

    One line, ``f"{file}: {element}: {problem}"``, e.g. ``arm.urdf: link 'link3'
    inertial: inertia tensor is not positive semidefinite (eigenvalues ...)``;
    ``file``, ``element`` and ``problem`` are attributes too.
    """

    def __init__(self, file: str, element: str, problem: str):
        self.file, self.element, self.problem = file, element, " ".join(str(problem).split())
        super().__init__(" ".join(f"{file}: {element}: {self.problem}".split()))


@dataclass(frozen=True)
class Joint:
    """A moving joint of the chain; limits inf (lower -inf) where the file gives none."""

    name: str
    kind: str       # "revolute" (also for URDF continuous) or "prismatic"
    origin: tuple   # 4x4 (rows, m) of the joint frame (= its child link frame at q = 0) in the previous
    #                 moving joint's frame (the base link's for the first), fixed joints composed in
    axis: tuple     # unit 3-vector in the joint frame (the file's, normalised)
    lower: float    # rad or m (continuous: -inf)
    upper: float    # rad or m (continuous: inf)
    velocity: float  # rad/s or m/s
    effort: float   # N m or N


@dataclass(frozen=True)
class Body:
    """Everything rigidly carried by moving joint i, merged into one body, in joint i's frame."""

    mass: float     # kg
    com: tuple      # centre of mass (3), m
    inertia: tuple  # (ixx, ixy, ixz, iyy, iyz, izz) about com, axes of joint i's frame, kg m^2


@dataclass(frozen=True)
class Chain:
    """The serial chain from ``base`` to ``tip`` of one URDF; ``joints[i]`` carries ``bodies[i]``."""

    file: str       # as named by the caller
    robot: str
    base: str       # link names
    tip: str
    joints: tuple   # the n >= 2 moving joints (Joint), base to tip
    bodies: tuple   # n Body
    tip_offset: tuple  # 4x4 (rows, m) of the tip link frame in the last moving joint's frame
    source_sha256: str  # of the file's bytes

    @property
    def n(self) -> int:
        """Number of moving joints."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple:
        return tuple(j.name for j in self.joints)

    def structure(self) -> dict:
        """Joint kinds, origins, axes and the tip offset; floats as exact ``float.hex()``.

        Nothing inertial, no names, no limits; -0.0 is written as 0.0.
        """
        def h(values):
            return [(float(x) + 0.0).hex() for x in values]
        return {"joints": [{"kind": j.kind, "origin": [h(r) for r in j.origin], "axis": h(j.axis)}
                           for j in self.joints],
                "tip_offset": [h(r) for r in self.tip_offset]}

    def model_id(self) -> str:
        """The id of this chain's generated model (:func:`nsctrl.spec.ident.model_id` of
        :func:`nsctrl.spec.ident.urdf_structure`): ``urdf<n>_`` and 12 hex digits."""
        return ident.model_id(ident.urdf_structure(self))


# -- numbers, checked as they are read ---------------------------------------

def _finite(values, file: str, element: str, what: str) -> tuple:
    values = tuple(float(v) for v in values)
    if not all(map(math.isfinite, values)):
        raise URDFError(file, element, f"{what} {' '.join(map(repr, values))} is not finite")
    return values


def _mul(a: tuple, b: tuple) -> tuple:
    """Product of two 4x4 transforms (tuples of rows)."""
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)) for i in range(4))


def _pose(origin, file: str, element: str) -> tuple:
    """4x4 transform of ``<origin xyz rpy>`` (None: identity), R = Rz(y) Ry(p) Rx(r)."""
    if origin is None:
        return _EYE
    return transform(_finite(origin.xyz, file, element, "origin xyz"),
                     _finite(origin.rpy, file, element, "origin rpy"))


def _axis(joint, file: str, element: str) -> tuple:
    axis = _finite(joint.axis if joint.axis is not None else (1, 0, 0), file, element, "axis")
    norm = math.hypot(*axis)
    if norm == 0.0:
        raise URDFError(file, element, "axis is zero")
    return tuple(a / norm for a in axis)


def _limits(joint, file: str, element: str) -> tuple:
    """(lower, upper, velocity, effort) of a moving joint; inf where there is no ``<limit>``.

    An absent ``lower`` or ``upper`` of a ``<limit>`` is 0, the specification's default.
    """
    if joint.limit is None:
        return -INF, INF, INF, INF
    lim = joint.limit
    lower, upper, velocity, effort = _finite((lim.lower, lim.upper, lim.velocity, lim.effort),
                                             file, element, "limit (lower upper velocity effort)")
    if velocity < 0 or effort < 0:
        raise URDFError(file, element, f"limit velocity {velocity!r} or effort {effort!r} is negative")
    if joint.type == "continuous":
        return -INF, INF, velocity, effort
    if lower > upper:
        raise URDFError(file, element, f"limit lower {lower!r} > upper {upper!r}")
    return lower, upper, velocity, effort


def _inertial(link, file: str):
    """(mass kg, com (3,) m, inertia (3x3) about the com, kg m^2) of a link, in its frame."""
    if link.inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    where, inertial, t = f"link '{link.name}' inertial", link.inertial, link.inertial.inertia
    (mass,) = _finite((inertial.mass,), file, where, "mass")
    if mass < 0:
        raise URDFError(file, where, f"mass {mass!r} kg is negative")
    T = np.array(_pose(inertial.origin, file, where))
    i = (0.0,) * 6 if t is None else _finite((t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz), file, where,
                                             "inertia (ixx ixy ixz iyy iyz izz)")
    inertia = np.array([[i[0], i[1], i[2]], [i[1], i[3], i[4]], [i[2], i[4], i[5]]])
    ev = np.linalg.eigvalsh(inertia)
    tol = INERTIA_RTOL * max(abs(ev).max(), np.finfo(float).tiny)
    moments = ", ".join(f"{e:.6g}" for e in ev)
    if ev[0] < -tol:
        raise URDFError(file, where, f"inertia tensor is not positive semidefinite (eigenvalues {moments} kg m^2)")
    if ev[0] + ev[1] < ev[2] - tol:
        raise URDFError(file, where, "inertia tensor violates the triangle inequality (principal moments "
                        f"{moments} kg m^2: the first two sum to less than the third)")
    R = T[:3, :3]
    return mass, T[:3, 3], R @ inertia @ R.T


def _merge(parts) -> Body:
    """One rigid body of (mass, com, inertia about com) parts given in one frame; mass > 0."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(I + m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com))
                  for m, c, I in parts)
    return Body(float(mass), tuple(map(float, com)),
                tuple(float(inertia[i, j]) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))


# -- parsing: urdf_parser_py, every failure a URDFError ----------------------

_TOKEN = re.compile(r"\[@name='([^']*)'\]|\[@(\w+)\]|\[(\d+)\]|/([^/\[]+)")


def _element(path: str) -> str:
    """The parser's ``/robot[@name='r']/link[@name='a']/inertial`` as ``link 'a' inertial``."""
    words = [f"'{name}'" if name else attr or (f"#{index}" if index else tag)
             for name, attr, index, tag in _TOKEN.findall(path)]
    if words[:1] == ["robot"] and len(words) > 2 and words[1].startswith("'"):
        words = words[2:]
    return " ".join(words) or "robot"


def _locate(root: ET.Element) -> str:
    """The top-level link or joint the parser fails on (some of its errors carry no path)."""
    parsers = {"link": _urdf.Link, "joint": _urdf.Joint}
    for el in root:
        try:
            if el.tag in parsers:
                parsers[el.tag].from_xml_string(ET.tostring(el))
        except Exception:
            return f"{el.tag} '{el.get('name')}'"
    return f"robot '{root.get('name')}'"


def _parse(data: bytes, file: str):
    try:  # the stdlib only tells "not XML" and "not a URDF"; the parser reads the rest
        root = ET.fromstring(data)
    except (ET.ParseError, ValueError) as e:
        raise URDFError(file, "<file>", f"not XML: {e}") from None
    if root.tag != "robot":
        raise URDFError(file, "<file>", f"not a URDF: the root element is <{root.tag}>, not <robot>")
    with contextlib.redirect_stderr(io.StringIO()):  # it prints unknown tags and attributes
        try:
            return _urdf.URDF.from_xml_string(data)
        except _ParseError as e:
            raise URDFError(file, _element(str(e.path)), str(e.e)) from None
        except Exception as e:  # bare ValueError, TypeError, AssertionError, ...
            raise URDFError(file, _locate(root), f"cannot be parsed: {type(e).__name__}: {e}") from None


def _tree(robot, file: str):
    """(links by name, parent joint by link, child joints by link, root link) of one tree."""
    links, parent, children, names, where = {}, {}, {}, set(), f"robot '{robot.name}'"
    for link in robot.links:
        if link.name in links:
            raise URDFError(file, f"link '{link.name}'", "defined more than once")
        links[link.name] = link
    for j in robot.joints:
        if j.name in names:
            raise URDFError(file, f"joint '{j.name}'", "defined more than once")
        names.add(j.name)
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                raise URDFError(file, f"joint '{j.name}'", f"{role} link '{link}' does not exist")
        if j.child in parent:
            raise URDFError(file, f"link '{j.child}'", f"is the child of joints '{parent[j.child].name}' "
                            f"and '{j.name}': a closed loop, not a tree")
        parent[j.child] = j
        children.setdefault(j.parent, []).append(j)
    roots = [name for name in links if name not in parent]
    if len(roots) != 1:
        raise URDFError(file, where, f"has {len(roots)} root links ({', '.join(roots) or 'a cycle'}), "
                        "not one tree")
    lost = set(links) - set(_subtree(roots[0], children))
    if lost:
        raise URDFError(file, where, f"links not connected to the root (a cycle): {', '.join(sorted(lost))}")
    return links, parent, children, roots[0]


def _subtree(link: str, children: dict) -> list:
    """``link`` and every link below it, depth first."""
    out, stack = [], [link]
    while stack:
        out.append(stack.pop())
        stack.extend(reversed([j.child for j in children.get(out[-1], ())]))
    return out


def _body(joint, end: str | None, links: dict, children: dict, file: str) -> Body:
    """The body carried by ``joint``: its child's subtree up to the chain joint ``end``, locked at 0."""
    parts, stack = [], [(joint.child, _EYE)]
    while stack:
        name, T = stack.pop()
        m, c, inertia = _inertial(links[name], file)
        R, p = np.array(T)[:3, :3], np.array(T)[:3, 3]
        parts.append((m, R @ c + p, R @ inertia @ R.T))
        stack.extend((j.child, _mul(T, _pose(j.origin, file, f"joint '{j.name}'")))
                     for j in children.get(name, ()) if j.name != end)
    if sum(m for m, _, _ in parts) == 0:
        raise URDFError(file, f"joint '{joint.name}'", "the body it moves (its child link and everything "
                        "rigidly attached) has zero mass")
    body = _merge(parts)
    if not all(map(math.isfinite, body.com + body.inertia)):
        raise URDFError(file, f"joint '{joint.name}'", "the inertia of the body it moves is not finite")
    return body


def _build(data: bytes, file: str, base: str | None, tip: str | None) -> Chain:
    robot = _parse(data, file)
    links, parent, children, root = _tree(robot, file)
    base = root if base is None else base
    for role, name in (("base", base), ("tip", tip)):
        if name is not None and name not in links:
            raise URDFError(file, f"{role} link '{name}'", f"no such link in robot '{robot.name}'")
    if tip is None:
        leaves = [name for name in _subtree(base, children) if name not in children]
        if len(leaves) != 1:
            raise URDFError(file, "tip", f"not given, and the tree below base '{base}' has {len(leaves)} "
                            f"leaves: {', '.join(leaves)}; pass one of them as tip")
        tip = leaves[0]
    path, link = [], tip
    while link != base:
        if link not in parent:
            raise URDFError(file, f"tip link '{tip}'", f"is not a descendant of base link '{base}'")
        path.insert(0, parent[link])
        link = parent[link].parent
    joints, moving, pending = [], [], _EYE
    for j in path:
        where = f"joint '{j.name}'"
        pending = _mul(pending, _pose(j.origin, file, where))
        if j.type == "fixed":
            continue
        if j.type not in MOVING:
            raise URDFError(file, where, f"{j.type} joints are not supported on the chain from base to tip")
        if j.mimic is not None:
            raise URDFError(file, where, f"mimics joint '{j.mimic.joint}': a mimic joint on the chain "
                            "from base to tip is not supported")
        joints.append(Joint(j.name, "prismatic" if j.type == "prismatic" else "revolute", pending,
                            _axis(j, file, where), *_limits(j, file, where)))
        moving.append(j)
        pending = _EYE
    if len(joints) < 2:
        raise URDFError(file, f"tip link '{tip}'", f"{len(joints)} moving joint(s) between base '{base}' "
                        f"and tip '{tip}'; at least 2 are needed")
    bodies = tuple(_body(j, end.name if end else None, links, children, file)
                   for j, end in zip(moving, moving[1:] + [None]))
    return Chain(file, robot.name, base, tip, tuple(joints), bodies, pending, hashlib.sha256(data).hexdigest())


def load_chain(path: str | os.PathLike, *, base: str | None = None, tip: str | None = None) -> Chain:
    """Read the serial chain from ``base`` to ``tip`` of a URDF file.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file; named as given in messages and in ``Chain.file``.
    base : str, optional
        Base link, default the root link. It, and what is fixed to it, does not move.
    tip : str, optional
        Tip link, default the only leaf below ``base`` (required if there are several).

    Raises
    ------
    URDFError
        The file cannot be read or parsed, or is not a chain nsctrl can model.
    """
    file = os.fspath(path) if isinstance(path, os.PathLike) else str(path)
    try:
        with open(path, "rb") as f:
            data = f.read()
    except (OSError, TypeError, ValueError) as e:  # ValueError: a NUL byte in the path
        raise URDFError(file, "<file>", f"cannot read: {getattr(e, 'strerror', None) or e}") from None
    return _build(data, file, base, tip)


def chain_from_string(text: str, *, file: str = "<urdf>", base: str | None = None,
                      tip: str | None = None) -> Chain:
    """:func:`load_chain` of URDF text, ``file`` naming it; the hash is of its UTF-8 bytes."""
    try:
        data = text.encode("utf-8")
    except (UnicodeEncodeError, AttributeError) as e:
        raise URDFError(file, "<file>", f"not text: {e}") from None
    return _build(data, file, base, tip)
