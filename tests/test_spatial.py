"""nsctrl.Robot for URDF arms against Pinocchio: the shipped Panda and seeded random chains.

The arms:

* the shipped Panda (``Robot.panda()``: tip ``panda_link8``, the hand and both fingers
  carried by link 7), also with g0 = 3.71 m/s^2 and with a payload at the flange;
* one seeded random chain per n = 2..7 (:func:`urdf_gen.random_chain_urdf`, seed 100 n:
  revolute, continuous and prismatic joints, massless fixed frames, fixed side links, a
  hand and two prismatic fingers, one a mimic), written to a file and loaded with
  ``Robot.from_urdf(path, tip="tip")``. Each is derived and compiled at its first use,
  once per cache: the session fixture does that in two subprocesses at a time, the
  largest first. These libraries exist only for this module, so they are compiled at
  ``-O0`` (:func:`conftest.unoptimised_build`: 2.5 times faster to compile than the shipped
  levels, the same floating-point results); the checks and their tolerances are the same
  at either level, and the Panda cases run a library built at the shipped levels. These
  cases are marked ``slow`` (CI runs them).

The oracle is Pinocchio's own URDF parser, reduced to the chain from base to tip with
every other joint locked at zero (:func:`urdf_gen.pinocchio_reference`), with
``model.gravity`` set to (0, 0, -g0) of the robot compared. Every state comes from a
seeded ``numpy.random.default_rng``.

Tolerances, each relative to a stated scale and chosen from the error of the method,
not from the error observed:

* Pinocchio (an independent implementation of the same rigid-body model): 1e-10,
  relative to the largest entry of Pinocchio's value (R, g, h, qdd, J, Jdot dq, the
  tip position, the joint positions), to the largest entry of the 4 x 4 pose (>= 1, the
  homogeneous corner: rotation entries are of size 1, so this is an absolute error in m
  for the position of an arm under 1 m), and for U to sum_i m_i g0 |c_i|, the largest
  each body's term of U can be (c_i its centre of mass in the base frame);
* rounding of the generated C: 1e-12 (S + S^T = 0, E = dq^T R dq / 2 + U);
* central differences with h = 1e-6: truncation ~h^2, cancellation ~eps/h = 2e-10;
  tolerance 1e-6 of the sum of the magnitudes of the terms compared;
* the energy balance of an RK4 run with the torque held over each step: the change
  of energy equals the exact work sum_k tau_k . (q_k+1 - q_k) up to the RK4 error
  (O(dt^4)); tolerance 1e-9 of max kinetic + max |U - U(0)| + sum |work of a step|.

The worst error of every check is kept in ``WORST`` and printed at the end of the
module (``pytest -s``); with ``NSCTRL_TEST_WORST=file.json`` it is also written there.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import nsctrl
from nsctrl.spec.urdf import load_chain
from nsctrl import build
from conftest import unoptimised_build, unoptimised_env
from urdf_gen import pinocchio_q, pinocchio_reference, random_chain_urdf

PANDA = Path(str(resources.files("nsctrl") / "robots" / "panda.urdf"))
RANDOM_NS = tuple(range(2, 8))
SEED = {n: 100 * n for n in RANDOM_NS}  # n = 3..7 mix at least two joint kinds
N_STATES = 6
TOL_PIN = 1e-10
TOL_ROUND = 1e-12
TOL_FD = 1e-6
H = 1e-6
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

WORST: dict[str, float] = {}


def check(name: str, err: float, tol: float) -> None:
    """Assert err <= tol (both relative to the stated scale) and keep the worst error."""
    WORST[name] = max(WORST.get(name, 0.0), float(err))
    assert err <= tol, f"{name}: relative error {err:.3e} > tolerance {tol:.0e}"


def rel(a, b, scale=None) -> float:
    """max |a - b| / scale, scale = max |b| by default."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = float(np.max(np.abs(b))) if scale is None else float(scale)
    assert s > 0, "zero scale: the comparison would be meaningless"
    return float(np.max(np.abs(a - b)) / s)


# The seeded random chains (the session fixture random_arms) are derived and compiled once:
# under pytest-xdist (`make test`) this module runs on one worker, so that a second worker
# does not wait for (or repeat) the same derivation.
pytestmark = pytest.mark.xdist_group("random-arms")


@pytest.fixture(scope="module", autouse=True)
def report_worst():
    yield
    if WORST:
        width = max(map(len, WORST))
        print("\nworst relative errors (test_spatial):")
        for name, err in sorted(WORST.items()):
            print(f"  {name:<{width}}  {err:.2e}")
        out = os.environ.get("NSCTRL_TEST_WORST")
        if out:
            Path(out).write_text(json.dumps(WORST, indent=1, sort_keys=True) + "\n")


# --------------------------------------------------------------------------
# the arms and their Pinocchio references
# --------------------------------------------------------------------------


@dataclass
class Arm:
    name: str
    robot: nsctrl.Robot
    urdf: Path
    model: object      # pinocchio.Model, reduced to the chain, gravity (0, 0, -g0)
    data: object
    tip: int           # Pinocchio frame id of the tip link

    def states(self, seed: int, k: int = N_STATES):
        """k seeded states (q, dq, tau): revolute joints in their limits (or [-pi, pi] when
        there are none: continuous), prismatic in [-0.5, 0.5] m; dq in [-3, 3]; tau in [-10, 10]."""
        rng = np.random.default_rng([seed, zlib.crc32(self.name.encode())])
        out = []
        for _ in range(k):
            q = []
            for j in self.robot.spec.chain.joints:
                lo, hi = (j.lower, j.upper) if math.isfinite(j.lower) else \
                    ((-0.5, 0.5) if j.kind == "prismatic" else (-math.pi, math.pi))
                q.append(rng.uniform(lo, hi))
            n = self.robot.n
            out.append((np.array(q), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)))
        return out

    def pq(self, q) -> np.ndarray:
        """Pinocchio's configuration of q (a continuous joint has cos, sin)."""
        return pinocchio_q(self.model, q)


def reference(name: str, robot: nsctrl.Robot, urdf: Path, base: str, tip: str, payload=None) -> Arm:
    model, _, tip_id = pinocchio_reference(urdf, base, tip)
    assert tuple(model.names)[1:] == robot.joint_names and model.nv == robot.n
    if payload is not None:  # the payload as a body rigidly attached to the tip frame
        frame = model.frames[tip_id]
        Y = pin.Inertia(payload["mass"], np.array(payload["com"], float), _inertia3(payload["inertia"]))
        model.appendBodyToJoint(frame.parentJoint, Y, frame.placement)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -robot.spec.gravity]), np.zeros(3))
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -robot.spec.gravity])
    return Arm(name, robot, urdf, model, model.createData(), tip_id)


def _inertia3(six) -> np.ndarray:
    xx, xy, xz, yy, yz, zz = six
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], float)


@pytest.fixture(scope="module")
def panda_arms() -> dict:
    robot = nsctrl.Robot.panda()
    assert (robot.spec.base, robot.spec.tip) == ("panda_link0", "panda_link8")
    return {name: reference(name, r, PANDA, "panda_link0", "panda_link8")
            for name, r in (("panda", robot), ("panda-g3.71", robot.with_gravity(3.71)))}


def _random_paths(root: Path) -> dict[int, Path]:
    paths = {}
    for n in RANDOM_NS:
        path = root / f"random{n}.urdf"
        path.write_text(random_chain_urdf(np.random.default_rng(SEED[n]), n))
        paths[n] = path
    return paths


def _derive_in_subprocesses(paths, jobs: int = 2) -> None:
    """Derive and compile, two subprocesses at a time, the chains whose model is not cached."""
    todo = []
    for path in paths:
        try:
            build.model_dir(load_chain(path, tip="tip").model_id())
        except build.BuildError:
            todo.append(path)
    running = []
    code = "import sys, nsctrl; nsctrl.Robot.from_urdf(sys.argv[1], tip='tip')"
    while todo or running:
        while todo and len(running) < jobs:
            path = todo.pop(0)
            running.append((path, subprocess.Popen([sys.executable, "-c", code, str(path)],
                                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                                   text=True)))
        path, proc = running.pop(0)
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"deriving {path} failed:\n{err}"


@pytest.fixture(scope="session")
def random_arms(tmp_path_factory) -> dict:
    """The random chains n = 2..7 as Robots with their references (derived once per cache)."""
    paths = _random_paths(tmp_path_factory.mktemp("urdf"))
    arms = {}
    with unoptimised_build():
        _derive_in_subprocesses([paths[n] for n in sorted(paths, reverse=True)])  # longest first
        for n, path in paths.items():
            robot = nsctrl.Robot.from_urdf(path, tip="tip")
            arms[f"random{n}"] = reference(f"random{n}", robot, path, "base", "tip")
    return arms


ARMS = ["panda", "panda-g3.71",
        *(pytest.param(f"random{n}", marks=pytest.mark.slow) for n in RANDOM_NS)]


@pytest.fixture(params=ARMS)
def arm(request) -> Arm:
    if request.param.startswith("panda"):
        return request.getfixturevalue("panda_arms")[request.param]
    return request.getfixturevalue("random_arms")[request.param]


# --------------------------------------------------------------------------
# against Pinocchio
# --------------------------------------------------------------------------


def potential_scale(arm: Arm) -> float:
    """sum_i m_i g0 |c_i|: c_i body i's centre of mass in the base frame (after forwardKinematics)."""
    g0, m = arm.robot.spec.gravity, arm.model
    return sum(m.inertias[i].mass * g0 * np.linalg.norm(arm.data.oMi[i].act(m.inertias[i].lever))
               for i in range(1, m.njoints))


def test_dynamics_against_pinocchio(arm):
    """R = crba, g = computeGeneralizedGravity, h = nonLinearEffects, forward dynamics = aba,
    U = computePotentialEnergy; Rdot = C + C^T and S dq = C dq - Rdot dq / 2 with Pinocchio's
    Coriolis matrix C (computeCoriolisMatrix: C dq are the Coriolis and centrifugal torques)."""
    r, model, data = arm.robot, arm.model, arm.data
    for q, dq, tau in arm.states(1):
        x = arm.pq(q)
        M = pin.crba(model, data, x)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        check("R = crba", rel(r.R(q), M), TOL_PIN)
        check("g = computeGeneralizedGravity", rel(r.g(q), pin.computeGeneralizedGravity(model, data, x)),
              TOL_PIN)
        check("h = nonLinearEffects", rel(r.h(q, dq), pin.nonLinearEffects(model, data, x, dq)), TOL_PIN)
        check("forward_dynamics = aba", rel(r.forward_dynamics(q, dq, tau), pin.aba(model, data, x, dq, tau)),
              TOL_PIN)
        U = pin.computePotentialEnergy(model, data, x)  # runs forwardKinematics
        check("U = computePotentialEnergy", rel(r.U(q), U, potential_scale(arm)), TOL_PIN)
        C = pin.computeCoriolisMatrix(model, data, x, dq)
        check("Rdot = C + C^T (computeCoriolisMatrix)", rel(r.Rdot(q, dq), C + C.T), TOL_PIN)
        check("S dq = C dq - Rdot dq / 2", rel(r.S(q, dq) @ dq, C @ dq - (C + C.T) @ dq / 2,
                                               np.max(np.abs(C @ dq))), TOL_PIN)


def test_kinematics_against_pinocchio(arm):
    """pose and fk = the tip frame's placement (updateFramePlacements), points = the joint
    placements and the tip, J = computeFrameJacobian(LOCAL_WORLD_ALIGNED), and Jdot dq = the
    classical acceleration of the tip frame at ddq = 0 (LOCAL_WORLD_ALIGNED).

    Why the classical acceleration: J is the geometric Jacobian at the tip origin, so J dq =
    (v, omega) with v the time derivative of the tip's position in the base frame, and
    d/dt (J dq) = J ddq + Jdot dq = (dv/dt, domega/dt). Pinocchio's getFrameClassicalAcceleration
    is exactly (dv/dt, domega/dt) of the frame origin (its "spatial" acceleration differs by
    omega x v in the linear part), and its documentation states that, after second-order
    forwardKinematics with zero acceleration, it equals Jdot(q, v) v. getFrameJacobianTimeVariation
    is not used: in LOCAL_WORLD_ALIGNED it was for a long time the derivative of the spatial
    Jacobian, not of this one (Pinocchio issue 2141), so what it returns depends on the version.
    The whole matrix Jdot is checked against differences of J in test_identities_by_differences.
    """
    r, model, data, tip = arm.robot, arm.model, arm.data, arm.tip
    n = r.n
    for q, dq, _ in arm.states(2):
        x = arm.pq(q)
        pin.forwardKinematics(model, data, x, dq, np.zeros(n))
        pin.updateFramePlacements(model, data)
        T = data.oMf[tip].homogeneous
        check("pose = tip frame placement", rel(r.pose(q), T), TOL_PIN)
        check("fk = tip frame translation", rel(r.fk(q), T[:3, 3]), TOL_PIN)
        pts = np.array([data.oMi[j].translation for j in range(1, n + 1)] + [T[:3, 3]])
        check("points = joint placements + tip", rel(r.points(q), pts), TOL_PIN)
        a = pin.getFrameClassicalAcceleration(model, data, tip, LWA).vector  # (linear, angular)
        check("Jdot dq = classical acceleration (ddq = 0)", rel(r.Jdot(q, dq) @ dq, a), TOL_PIN)
        J = pin.computeFrameJacobian(model, data, x, tip, LWA)
        check("J = computeFrameJacobian LWA", rel(r.J(q), J), TOL_PIN)


# --------------------------------------------------------------------------
# identities: S skew, (2), Rdot and Jdot by differences, passivity
# --------------------------------------------------------------------------


def ddir(f, x, v, h=H):
    return (np.asarray(f(x + h * v)) - np.asarray(f(x - h * v))) / (2 * h)


def test_identities_by_differences(arm):
    """S + S^T = 0 (rounding); (2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T] with the gradient
    by central differences; Rdot = dR/dt and Jdot = dJ/dt along dq by central differences."""
    r = arm.robot
    for q, dq, _ in arm.states(3):
        S, Rdot = r.S(q, dq), r.Rdot(q, dq)
        check("S + S^T = 0", rel(S + S.T, 0, np.max(np.abs(S)) + np.max(np.abs(Rdot))), TOL_ROUND)
        grad = np.array([ddir(lambda x: dq @ r.R(x) @ dq, q, e) for e in np.eye(r.n)])
        rdq = Rdot @ dq
        check("(2) S dq, FD gradient", rel(S @ dq, (rdq - grad) / 2, np.max(np.abs(rdq)) + np.max(np.abs(grad))),
              TOL_FD)
        dR = ddir(r.R, q, dq)
        check("Rdot = dR/dt, FD", rel(Rdot, dR, np.max(np.abs(Rdot)) + np.max(np.abs(dR))), TOL_FD)
        Jd, dJ = r.Jdot(q, dq), ddir(r.J, q, dq)
        check("Jdot = dJ/dt, FD", rel(Jd, dJ, np.max(np.abs(Jd)) + np.max(np.abs(dJ))), TOL_FD)


def test_passivity_along_rk4(arm):
    """E(T) - E(0) = sum_k tau_k . (q_k+1 - q_k) along 2000 RK4 steps of 1e-4 s (rk4_step), the
    torque tau_k = a sin(w t_k+1/2 + phi) held over step k: the exact work of a held torque,
    so only the RK4 error O(dt^4) remains. E = energy() = dq^T R dq / 2 + U (rounding)."""
    r, n = arm.robot, arm.robot.n
    rng = np.random.default_rng([9, zlib.crc32(arm.name.encode())])
    amp, w, phi = rng.uniform(0.5, 2.0, n), rng.uniform(5.0, 30.0, n), rng.uniform(0, 2 * np.pi, n)
    dt, steps = 1e-4, 2000
    q, dq, _ = arm.states(4, 1)[0]
    dq = dq / 3
    E0, U0 = r.energy(q, dq), r.U(q)
    check("energy = dq^T R dq / 2 + U", abs(E0 - (dq @ r.R(q) @ dq / 2 + U0)) / (abs(E0) + abs(U0)), TOL_ROUND)
    work = work_abs = ke_max = du_max = 0.0
    for k in range(steps):
        tau = amp * np.sin(w * (k + 0.5) * dt + phi)
        q1, dq1 = r.rk4_step(q, dq, tau, dt)
        step = tau @ (q1 - q)
        work += step
        work_abs += abs(step)
        q, dq = q1, dq1
        ke_max = max(ke_max, 0.5 * dq @ r.R(q) @ dq)
        du_max = max(du_max, abs(r.U(q) - U0))
    assert np.max(np.abs(dq)) > 0.3, "the arm hardly moved: the test would be vacuous"
    check("passivity: energy change = held-torque work", abs(r.energy(q, dq) - E0 - work)
          / (ke_max + du_max + work_abs), 1e-9)


# --------------------------------------------------------------------------
# the random set, the payload, the limits, the API errors
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_random_chains_cover_the_urdf_features(random_arms):
    """The seeded set has every joint kind, massless fixed frames, fixed side links, a hand and
    mimic fingers (so the comparisons above exercise them), each its own generated model."""
    kinds, texts = set(), []
    for n in RANDOM_NS:
        arm = random_arms[f"random{n}"]
        text = arm.urdf.read_text()
        texts.append(text)
        root = ET.fromstring(text)
        chain = [j for j in root.findall("joint") if j.get("name").startswith("joint")]
        kinds |= {j.get("type") for j in chain}
        assert arm.robot.n == n and arm.robot.model_id.startswith(f"urdf{n}_")
    assert kinds == {"revolute", "continuous", "prismatic"}
    for feature in ('<link name="frame', '<link name="housing', '<link name="hand"', "<mimic "):
        assert any(feature in t for t in texts), feature
    assert len({random_arms[f"random{n}"].robot.model_id for n in RANDOM_NS}) == len(RANDOM_NS)


PAYLOAD = {"mass": 0.8, "com": [0.0, 0.0, 0.05],
           "inertia": [2.0e-3, 1.0e-4, -2.0e-4, 3.0e-3, 5.0e-5, 1.5e-3]}  # xx xy xz yy yz zz


def test_panda_payload_equals_pinocchio_with_the_body_appended():
    """A payload at the flange (com and inertia in the flange frame) = Pinocchio's Panda with
    that body appended to the tip frame's parent joint at the frame's placement
    (appendBodyToJoint); the same generated model (a payload is a parameter vector)."""
    plain = nsctrl.Robot.panda()
    robot = nsctrl.Robot.from_urdf(PANDA, tip="panda_link8", payload=PAYLOAD)
    assert robot.model_id == plain.model_id
    arm = reference("panda+payload", robot, PANDA, "panda_link0", "panda_link8", payload=PAYLOAD)
    model, data = arm.model, arm.data
    for q, dq, tau in arm.states(5):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert rel(plain.R(q), M) > 1e-3, "the payload changes R: the test is not vacuous"
        check("payload: R = crba", rel(robot.R(q), M), TOL_PIN)
        check("payload: g = computeGeneralizedGravity",
              rel(robot.g(q), pin.computeGeneralizedGravity(model, data, q)), TOL_PIN)
        check("payload: h = nonLinearEffects", rel(robot.h(q, dq), pin.nonLinearEffects(model, data, q, dq)),
              TOL_PIN)
        check("payload: forward_dynamics = aba",
              rel(robot.forward_dynamics(q, dq, tau), pin.aba(model, data, q, dq, tau)), TOL_PIN)
        U = pin.computePotentialEnergy(model, data, q)
        check("payload: U = computePotentialEnergy", rel(robot.U(q), U, potential_scale(arm)), TOL_PIN)


def urdf_limits(path: Path, names) -> dict:
    """(lower, upper, velocity, effort) per joint read from the file with ElementTree;
    continuous joints have no position limits (-inf, inf)."""
    joints = {j.get("name"): j for j in ET.parse(path).getroot().findall("joint")}
    out = {}
    for name in names:
        j = joints[name]
        lim = j.find("limit")
        lo, hi = ((-math.inf, math.inf) if j.get("type") == "continuous"
                  else (float(lim.get("lower", 0)), float(lim.get("upper", 0))))
        out[name] = (lo, hi, float(lim.get("velocity")), float(lim.get("effort")))
    return out


def _assert_limits(robot, path: Path) -> None:
    expect = urdf_limits(path, robot.joint_names)
    lim = robot.limits
    for k, field in enumerate(("lower", "upper", "velocity", "effort")):
        np.testing.assert_array_equal(getattr(lim, field), [expect[j][k] for j in robot.joint_names],
                                      err_msg=field)


def test_panda_limits_and_joint_names_are_the_urdf_s():
    robot = nsctrl.Robot.panda()
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    _assert_limits(robot, PANDA)
    assert robot.limits.effort.tolist() == [87.0] * 4 + [12.0] * 3


@pytest.mark.slow
def test_random_chain_limits_are_the_urdf_s(random_arms):
    for n in RANDOM_NS:
        arm = random_arms[f"random{n}"]
        _assert_limits(arm.robot, arm.urdf)


def test_pose_of_a_planar_arm_raises():
    with pytest.raises(ValueError, match=r"pose\(\): 'paper' is a planar arm \(use fk\)"):
        nsctrl.Robot.paper().pose(np.zeros(4))


@pytest.mark.parametrize("payload, message", [
    ({"mass": -1.0}, r"payload\.mass = -1\.0: must be >= 0"),
    (-0.5, r"payload\.mass = -0\.5: must be >= 0"),
    ({"mass": float("nan")}, r"payload\.mass = nan: must be finite"),
    ({"mass": 1.0, "com": [0.0, 0.0]}, r"payload\.com = .*expected 3 entries"),
    ({"mass": 1.0, "inertia": [1e-3, 0, 0, -1e-3, 0, 1e-3]}, r"payload\.inertia = .*not positive semidefinite"),
    ({"mass": 1.0, "colour": "red"}, r"payload\.colour = 'red': unknown key"),
    ("heavy", r"payload = 'heavy': expected a table"),
    (True, r"payload = True: expected a table"),
    ({"mass": 1.0, "inertia": [1e-3, 0, 0, 1e-3, 0, 5e-3]}, r"payload\.inertia = .*triangle"),
], ids=["negative", "negative-number", "nan", "com-length", "not-psd", "unknown-key", "text", "bool",
        "triangle"])
def test_bad_payload_raises_value_error(payload, message):
    with pytest.raises(ValueError, match=message):
        nsctrl.Robot.from_urdf(PANDA, tip="panda_link8", payload=payload)


# --------------------------------------------------------------------------
# the cache: derived once, then loaded
# --------------------------------------------------------------------------


def test_first_use_derives_with_progress_and_a_fresh_process_loads_the_cache(tmp_path):
    """A new URDF in an empty cache: the first process prints its progress line and derives;
    a second, fresh process loads the same model without a progress line."""
    path = tmp_path / "arm.urdf"
    path.write_text(random_chain_urdf(np.random.default_rng(2024), 2))
    env = {**os.environ, "NSCTRL_CACHE_DIR": str(tmp_path / "cache"), **unoptimised_env()}
    code = ("import sys, nsctrl; r = nsctrl.Robot.from_urdf(sys.argv[1], tip='tip'); "
            "print(r.model_id, r.n)")

    def run():
        res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                             env=env, timeout=600)
        assert res.returncode == 0, res.stderr
        return res

    first, second = run(), run()
    mid = load_chain(path, tip="tip").model_id()
    assert first.stdout.split() == second.stdout.split() == [mid, "2"]
    lines = first.stderr.splitlines()
    assert any(line.startswith(f"nsctrl: {path}: new model {mid} (2 joints, base -> tip)") for line in lines), \
        first.stderr
    assert any("generated in" in line for line in lines) and any("compiled in" in line for line in lines)
    assert not [line for line in second.stderr.splitlines() if line.startswith("nsctrl:")], second.stderr
    assert len([d for d in (tmp_path / "cache" / "models").iterdir() if d.is_dir()]) == 1
