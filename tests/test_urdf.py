"""derive/urdf.py: URDF chains against Pinocchio, every rejection, model ids, meshes.

The oracle is Pinocchio's own URDF parser with the joints off the chain locked at
zero (:func:`urdf_gen.pinocchio_reference`); the arms are the shipped Panda and
seeded random chains (:func:`urdf_gen.random_chain_urdf`).
"""

from __future__ import annotations

import copy
import math
import pickle
import re
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from nsctrl.spec.urdf import URDFError, chain_from_string, load_chain
from urdf_gen import pinocchio_q, pinocchio_reference, random_chain_urdf

PANDA = Path(str(resources.files("nsctrl") / "robots" / "panda.urdf"))
RTOL = 1e-12  # agreement with Pinocchio, relative to the size of the quantity
N_POSES = 5  # random configurations per arm

RANDOM = [dict(seed=seed, n=2 + seed % 6, prismatic=seed % 3 != 0, fixed_links=seed % 4 != 1,
               hand=seed % 5 != 2, fingers=seed % 7 != 3) for seed in range(20)]


def _matrix(six) -> np.ndarray:
    ixx, ixy, ixz, iyy, iyz, izz = six
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _motion(joint, q: float) -> np.ndarray:
    """4x4 transform of a joint's motion by q (rad or m) in its frame (Rodrigues)."""
    a, T = np.array(joint.axis), np.eye(4)
    if joint.kind == "prismatic":
        T[:3, 3] = a * q
    else:
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        T[:3, :3] = np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * K @ K
    return T


def tip_pose(chain, q) -> np.ndarray:
    """Tip link frame in the base link frame from the chain's data alone, 4x4."""
    T = np.eye(4)
    for joint, qi in zip(chain.joints, q):
        T = T @ np.array(joint.origin) @ _motion(joint, qi)
    return T @ np.array(chain.tip_offset)


def _random_q(chain, rng) -> np.ndarray:
    return np.array([rng.uniform(j.lower, j.upper) if math.isfinite(j.lower) else rng.uniform(-4, 4)
                     for j in chain.joints])


def _close(a, b, what: str) -> None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(), np.finfo(float).tiny)
    assert np.abs(a - b).max() <= RTOL * scale, f"{what}: {a} != {b} (Pinocchio)"


def _check_against_pinocchio(chain, source, seed: int) -> None:
    model, data, tip_id = pinocchio_reference(source, chain.base, chain.tip)
    assert model.nv == chain.n and tuple(model.names)[1:] == chain.joint_names
    _close(sum(b.mass for b in chain.bodies), sum(model.inertias[i].mass for i in range(1, model.njoints)),
           "total moving mass")
    for i, body in enumerate(chain.bodies):  # Pinocchio: inertia of joint i+1's body in its joint frame
        Y = model.inertias[i + 1]
        _close(body.mass, Y.mass, f"body {i} mass")
        _close(body.com, Y.lever, f"body {i} com")
        _close(_matrix(body.inertia), Y.inertia, f"body {i} inertia about the com")
    for i, joint in enumerate(chain.joints):
        iq, iv = model.idx_qs[i + 1], model.idx_vs[i + 1]
        assert (joint.velocity, joint.effort) == (model.velocityLimit[iv], model.effortLimit[iv])
        if model.nqs[i + 1] == 1:  # a continuous joint has (cos, sin) in Pinocchio
            assert (joint.lower, joint.upper) == (model.lowerPositionLimit[iq], model.upperPositionLimit[iq])
        else:
            assert (joint.lower, joint.upper) == (-math.inf, math.inf)
    base_id = model.getFrameId(chain.base, pin.BODY)
    rng = np.random.default_rng(seed)
    for _ in range(N_POSES):
        q = _random_q(chain, rng)
        pin.framesForwardKinematics(model, data, pinocchio_q(model, q))
        expected = (data.oMf[base_id].inverse() * data.oMf[tip_id]).homogeneous
        mine = tip_pose(chain, q)
        assert np.abs(mine - expected).max() <= RTOL * max(1.0, np.abs(expected[:3, 3]).max()), (q, mine, expected)


# -- (a) against Pinocchio -----------------------------------------------------

def test_panda_matches_pinocchio():
    chain = load_chain(PANDA, tip="panda_link8")
    assert (chain.n, chain.robot, chain.base, chain.tip) == (7, "panda", "panda_link0", "panda_link8")
    assert chain.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert all(j.kind == "revolute" and j.axis == (0.0, 0.0, 1.0) for j in chain.joints)
    assert chain.tip_offset[2][3] == 0.107
    j4 = chain.joints[3]
    assert (j4.lower, j4.upper, j4.velocity, j4.effort) == (-3.0718, -0.0698, 2.175, 87.0)
    # body 7: link 7, the hand and both fingers (the base's 0.629769 kg does not move)
    assert chain.bodies[6].mass == pytest.approx(0.735522 + 0.73 + 2 * 0.015, rel=1e-15)
    _check_against_pinocchio(chain, PANDA, seed=7)


@pytest.mark.parametrize("case", RANDOM, ids=lambda c: f"seed{c['seed']}-n{c['n']}")
def test_random_chain_matches_pinocchio(case):
    case = dict(case)
    seed, n = case.pop("seed"), case.pop("n")
    text = random_chain_urdf(np.random.default_rng(seed), n, **case)
    chain = chain_from_string(text, file=f"random{seed}.urdf", tip="tip")
    assert chain.n == n and chain.joint_names == tuple(f"joint{i}" for i in range(1, n + 1))
    _check_against_pinocchio(chain, text, seed)


def test_base_below_the_root_matches_pinocchio():
    text = random_chain_urdf(np.random.default_rng(99), 5)
    chain = chain_from_string(text, base="link1", tip="tip")
    assert chain.joint_names == ("joint2", "joint3", "joint4", "joint5")
    _check_against_pinocchio(chain, text, seed=99)


def test_default_tip_is_the_only_leaf_and_chain_is_a_value():
    text = random_chain_urdf(np.random.default_rng(5), 3, hand=False)
    chain = chain_from_string(text)
    assert (chain.base, chain.tip) == ("base", "tip")
    assert pickle.loads(pickle.dumps(chain)) == chain and hash(chain) == hash(chain_from_string(text))


def test_axis_is_normalised():
    text = random_chain_urdf(np.random.default_rng(3), 2)
    text = re.sub(r'(<joint name="joint1".*?<axis xyz=")[^"]*', r"\g<1>0 0 2.5", text, flags=re.S)
    assert chain_from_string(text, tip="tip").joints[0].axis == (0.0, 0.0, 1.0)


# -- (b) rejections ---------------------------------------------------------------

ARM = """<robot name="arm">
  <link name="l0"><inertial><mass value="2"/>
    <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <link name="l1"><inertial><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l3"><inertial><mass value="0.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="flange"><inertial><mass value="0"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="j1" type="revolute"><origin xyz="0 0 0.3" rpy="0 0 0"/><parent link="l0"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" velocity="2" effort="50"/></joint>
  <joint name="j2" type="revolute"><origin xyz="0.3 0 0" rpy="1.5 0 0"/><parent link="l1"/><child link="l2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="2" effort="50"/></joint>
  <joint name="j3" type="prismatic"><origin xyz="0.3 0 0" rpy="0 0 0"/><parent link="l2"/><child link="l3"/>
    <axis xyz="1 0 0"/><limit lower="0" upper="0.2" velocity="1" effort="100"/></joint>
  <joint name="j_flange" type="fixed"><origin xyz="0 0 0.1" rpy="0 0 0"/><parent link="l3"/>
    <child link="flange"/></joint>
</robot>
"""


def _edit(old: str, new: str) -> str:
    assert old in ARM, old
    return ARM.replace(old, new, 1)


J2_LIMIT = '<axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="2" effort="50"/>'
L2_INERTIA = '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>'

# (id, text, load_chain keywords, element, problem pattern)
REJECTED = [
    ("not-xml", "this is not XML", {}, "<file>", r"not XML: syntax error"),
    ("empty", "", {}, "<file>", r"not XML"),
    ("not-urdf", "<sdf version='1.6'><model name='m'/></sdf>", {}, "<file>",
     r"not a URDF: the root element is <sdf>"),
    ("no-name", ARM.replace('<robot name="arm">', "<robot>"), {}, "robot", r"Required attribute not set.*name"),
    ("bad-number", _edit('<mass value="1"/>', '<mass value="heavy"/>'), {}, "link 'l1'",
     r"cannot be parsed: ValueError: could not convert string to float: 'heavy'"),
    ("short-vector", _edit('xyz="0.3 0 0" rpy="1.5 0 0"', 'xyz="0.3 0" rpy="1.5 0 0"'), {}, "joint 'j2' origin xyz",
     r"Invalid vector length"),
    ("short-axis", _edit('<axis xyz="0 1 0"/>', '<axis xyz="0 1"/>'), {}, "joint 'j2'",
     r"cannot be parsed: AssertionError: Invalid vector length"),
    ("joint-type", _edit('name="j2" type="revolute"', 'name="j2" type="hinge"'), {}, "joint 'j2'",
     r"Invalid joint type: hinge"),
    ("no-base", ARM, {"base": "nope"}, "base link 'nope'", r"no such link in robot 'arm'"),
    ("no-tip", ARM, {"tip": "nope"}, "tip link 'nope'", r"no such link in robot 'arm'"),
    ("tip-above-base", ARM, {"base": "l2", "tip": "l1"}, "tip link 'l1'", r"is not a descendant of base link 'l2'"),
    ("floating", _edit('name="j2" type="revolute"', 'name="j2" type="floating"'), {}, "joint 'j2'",
     r"floating joints are not supported on the chain from base to tip"),
    ("planar", _edit('name="j2" type="revolute"', 'name="j2" type="planar"'), {}, "joint 'j2'",
     r"planar joints are not supported on the chain from base to tip"),
    ("mimic", _edit(J2_LIMIT, J2_LIMIT + '<mimic joint="j1"/>'), {}, "joint 'j2'",
     r"mimics joint 'j1': a mimic joint on the chain from base to tip is not supported"),
    ("negative-mass", _edit('<mass value="0.5"/>', '<mass value="-0.5"/>'), {}, "link 'l3' inertial",
     r"mass -0\.5 kg is negative"),
    ("not-psd", _edit(L2_INERTIA, L2_INERTIA.replace('ixy="0"', 'ixy="0.05"')), {}, "link 'l2' inertial",
     r"inertia tensor is not positive semidefinite \(eigenvalues -0\.0\d+, .* kg m\^2\)"),
    ("triangle", _edit(L2_INERTIA, L2_INERTIA.replace('izz="0.02"', 'izz="0.031"')), {}, "link 'l2' inertial",
     r"inertia tensor violates the triangle inequality \(principal moments 0\.01, 0\.02, 0\.031 kg m\^2"),
    ("zero-mass-body", _edit(f'<mass value="1"/>\n    {L2_INERTIA}', '<mass value="0"/>'), {}, "joint 'j2'",
     r"the body it moves .* has zero mass"),
    ("no-inertial-body", _edit(f'<inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="1"/>\n    {L2_INERTIA}'
                               '</inertial>', ""), {}, "joint 'j2'", r"has zero mass"),
    ("zero-axis", _edit('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>'), {}, "joint 'j2'", r"axis is zero"),
    ("nan-mass", _edit('<mass value="0.5"/>', '<mass value="nan"/>'), {}, "link 'l3' inertial",
     r"mass nan is not finite"),
    ("inf-inertia", _edit(L2_INERTIA, L2_INERTIA.replace('iyy="0.02"', 'iyy="inf"')), {}, "link 'l2' inertial",
     r"inertia \(ixx ixy ixz iyy iyz izz\) .* inf .* is not finite"),
    ("nan-com", _edit('<origin xyz="0.1 0 0" rpy="0 0 0"/>', '<origin xyz="0.1 nan 0" rpy="0 0 0"/>'), {},
     "link 'l2' inertial", r"origin xyz 0\.1 nan 0\.0 is not finite"),
    ("inf-origin", _edit('xyz="0.3 0 0" rpy="1.5 0 0"', 'xyz="0.3 0 0" rpy="1.5 0 -inf"'), {}, "joint 'j2'",
     r"origin rpy 1\.5 0\.0 -inf is not finite"),
    ("nan-axis", _edit('<axis xyz="0 1 0"/>', '<axis xyz="0 nan 0"/>'), {}, "joint 'j2'", r"axis .* is not finite"),
    ("inf-limit", _edit('upper="0.2" velocity="1"', 'upper="inf" velocity="1"'), {}, "joint 'j3'",
     r"limit \(lower upper velocity effort\) 0\.0 inf 1\.0 100\.0 is not finite"),
    ("inf-fixed-origin", _edit('xyz="0 0 0.1"', 'xyz="0 0 inf"'), {}, "joint 'j_flange'",
     r"origin xyz .* not finite"),
    ("limits-crossed", _edit('lower="0" upper="0.2"', 'lower="0.3" upper="0.2"'), {}, "joint 'j3'",
     r"limit lower 0\.3 > upper 0\.2"),
    ("negative-effort", _edit('effort="100"', 'effort="-100"'), {}, "joint 'j3'", r"effort -100\.0 is negative"),
    ("one-joint", ARM, {"tip": "l1"}, "tip link 'l1'",
     r"1 moving joint\(s\) between base 'l0' and tip 'l1'; at least 2"),
    ("fixed-only", ARM, {"base": "l3", "tip": "flange"}, "tip link 'flange'", r"0 moving joint\(s\)"),
    ("tip-required", _edit("</robot>", '<link name="side"/><joint name="js" type="fixed"><parent link="l1"/>'
                           '<child link="side"/></joint></robot>'), {}, "tip",
     r"not given, and the tree below base 'l0' has 2 leaves: .*flange.*side.*; pass one of them as tip"),
    ("closed-loop", _edit("</robot>", '<joint name="jloop" type="fixed"><parent link="l1"/><child link="l3"/></joint>'
                          "</robot>"), {}, "link 'l3'", r"is the child of joints 'j3' and 'jloop': a closed loop"),
    ("two-roots", _edit("</robot>", '<link name="stray"/></robot>'), {}, "robot 'arm'",
     r"has 2 root links \(l0, stray\), not one tree"),
    ("duplicate-link", _edit("</robot>", '<link name="l2"/></robot>'), {}, "link 'l2'", r"defined more than once"),
    ("missing-link", _edit('<child link="flange"/>', '<child link="flnage"/>'), {}, "joint 'j_flange'",
     r"child link 'flnage' does not exist"),
    ("version", ARM.replace('<robot name="arm">', '<robot name="arm" version="2.0">'), {}, "robot 'arm'",
     r"Invalid version"),
]


@pytest.mark.parametrize("text, kwargs, element, problem",
                         [case[1:] for case in REJECTED], ids=[case[0] for case in REJECTED])
def test_rejected_with_one_line(tmp_path, capfd, text, kwargs, element, problem):
    path = tmp_path / "arm.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(URDFError) as info:
        load_chain(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {element}: "), message
    assert re.search(problem, message), message
    assert (info.value.file, info.value.element) == (str(path), element)
    assert capfd.readouterr() == ("", ""), "nothing printed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.urdf"], "nothing written"


FUZZ_VALUES = ["nan", "-1", "1e400", "x", "", "0 0", "0 0 0 0", "inf", "0", "1 1 1", "floating", "planar",
               "fixed", "unknown", "base", "tip", "link1", "1e-300"]


def test_garbage_is_always_a_urdf_error(capfd):
    """Seeded random damage to valid files (attributes changed or dropped, elements removed or
    doubled): every outcome is a Chain or a one-line URDFError, and nothing is printed."""
    rng = np.random.default_rng(2024)
    outcomes = {"chain": 0, "error": 0}
    for _ in range(300):
        root = ET.fromstring(random_chain_urdf(rng, int(rng.integers(2, 5))))
        parents = {child: parent for parent in root.iter() for child in parent}
        for _ in range(rng.integers(1, 3)):
            el = list(parents)[rng.integers(len(parents))]
            action = rng.random()
            if action < 0.2 and el in list(parents[el]):
                parents[el].remove(el)
            elif action < 0.3:
                parents[el].append(copy.deepcopy(el))
            elif el.attrib:
                key = list(el.attrib)[rng.integers(len(el.attrib))]
                el.attrib.pop(key) if action < 0.4 else el.set(key, FUZZ_VALUES[rng.integers(len(FUZZ_VALUES))])
        try:
            chain_from_string(ET.tostring(root, encoding="unicode"), file="fuzz.urdf", tip="tip")
            outcomes["chain"] += 1
        except URDFError as e:
            assert "\n" not in str(e) and str(e).startswith("fuzz.urdf: "), str(e)
            outcomes["error"] += 1
    assert min(outcomes.values()) > 20, outcomes
    assert capfd.readouterr() == ("", "")


def test_unreadable_file(tmp_path):
    with pytest.raises(URDFError, match=r"^.*missing\.urdf: <file>: cannot read: No such file"):
        load_chain(tmp_path / "missing.urdf")
    with pytest.raises(URDFError, match=r": <file>: cannot read"):
        load_chain(tmp_path)


def test_the_unrejected_edits_of_the_arm_load():
    """Off-chain mimic, massless frames with zero or absent inertia, joints without <limit>."""
    text = _edit("</robot>", '<link name="tool"/><joint name="jt" type="fixed"><parent link="flange"/>'
                 '<child link="tool"/></joint><link name="f1"><inertial><mass value="0.1"/></inertial></link>'
                 '<joint name="jf" type="prismatic"><parent link="l3"/><child link="f1"/><axis xyz="0 1 0"/>'
                 '<mimic joint="j3"/></joint></robot>')
    text = text.replace('<limit lower="-2" upper="2" velocity="2" effort="50"/>', "", 1)
    chain = chain_from_string(text, file="arm.urdf", tip="flange")
    assert chain.n == 3 and chain.bodies[2].mass == 0.6
    assert (chain.joints[0].lower, chain.joints[0].upper, chain.joints[0].effort) == (-math.inf, math.inf, math.inf)


# -- (c) model ids ------------------------------------------------------------------

def test_model_id_is_the_kinematic_structure():
    text = random_chain_urdf(np.random.default_rng(11), 6)
    chain = chain_from_string(text, tip="tip")
    renamed = re.sub(r"\b(link|joint)(\d)", r"part_\1_\2", text).replace('name="random6"', 'name="other"')
    heavier = re.sub(r'(mass|ixx|ixy|ixz|iyy|iyz|izz)(="| value=")([^"]+)',
                     lambda m: f"{m[1]}{m[2]}{float(m[3]) * 1.5!r}", renamed)
    other = chain_from_string(heavier, tip="tip")
    assert other.bodies != chain.bodies and other.joint_names != chain.joint_names
    assert re.fullmatch(rf"urdf{chain.n}_[0-9a-f]{{12}}", chain.model_id()) and other.model_id() == chain.model_id()
    structure = chain.structure()
    assert set(structure) == {"joints", "tip_offset"}
    assert all(set(j) == {"kind", "origin", "axis"} for j in structure["joints"])

    m = re.search(r'<joint name="joint3" type="\w+"><origin xyz="(\S+)', text)
    moved = text[:m.start(1)] + repr(float(m[1]) + 1e-9) + text[m.end(1):]
    assert chain_from_string(moved, tip="tip").model_id() != chain.model_id()


def test_panda_model_id_equals_the_sources():
    """The shipped file and the example-robot-data original differ only in geometry and comments."""
    source = PANDA.read_text(encoding="utf-8")
    stripped = re.sub(r"<!--.*?-->", "", source, flags=re.S)
    a, b = chain_from_string(source, tip="panda_link8"), chain_from_string(stripped, tip="panda_link8")
    assert a.model_id() == b.model_id() and a.source_sha256 != b.source_sha256
    assert a.source_sha256 == load_chain(PANDA, tip="panda_link8").source_sha256


# -- (d) meshes ---------------------------------------------------------------------

def test_package_meshes_are_never_opened(capfd):
    mesh = ('<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="package://no_such_pkg/meshes/'
            '{0}.dae" scale="1 1 1"/></geometry></visual><collision><geometry><mesh filename="package://'
            'no_such_pkg/meshes/{0}.stl"/></geometry></collision>')
    text = ARM
    for link in ("l0", "l1", "l2", "l3"):
        text = text.replace(f'<link name="{link}">', f'<link name="{link}">' + mesh.format(link))
    text = text.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 1"/><dynamics damping="0.1" D="1" K="7000"/>')
    with_meshes, plain = chain_from_string(text, tip="flange"), chain_from_string(ARM, tip="flange")
    assert (with_meshes.joints, with_meshes.bodies) == (plain.joints, plain.bodies)
    assert capfd.readouterr() == ("", ""), "the parser's notes on unknown attributes are not printed"
