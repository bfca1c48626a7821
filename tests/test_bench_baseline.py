"""The benchmark baselines model the same system as nsctrl.

* ``benchmarks/baseline.py`` (plain NumPy controller, Pinocchio's ABA plant) is the same
  discrete law and the same RK4 plant as ``nsctrl.simulate``, so it reproduces nsctrl's
  trajectory to rounding (tolerance 1e-8 relative to each signal's scale over 0.2 s;
  the observed difference is ~1e-13).
* ``benchmarks/mujoco_arm.py`` (MJCF of the planar arm, MuJoCo's import of the Panda URDF
  with the fingers locked; MuJoCo and Pinocchio are in the test extra; without them these tests skip, and fail in CI):
  their inertia matrix and bias forces equal nsctrl's R and h (tolerance 1e-10, as the
  Pinocchio oracle in test_model.py), and their RK4 steps equal nsctrl's.

No timing is asserted here.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ci_policy import require
from nsctrl import Robot
from nsctrl.spec import load_scenario
from nsctrl.simulation import simulate

TOL_TRAJ = 1e-8
TOL_MODEL = 1e-10


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def states(n: int, seed: int, k: int = 6):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, n), rng.uniform(-3.0, 3.0, n)) for _ in range(k)]


@pytest.mark.parametrize("name", ["paper", "paper-realistic"])
@pytest.mark.parametrize("controller", ["pid", "nso"])
def test_baseline_reproduces_nsctrl_trajectory(name, controller):
    require("pinocchio", part="Pinocchio (pip package `pin`)")
    from benchmarks.baseline import BaselineLoop

    sc = dataclasses.replace(load_scenario(name, controller=controller), duration=0.2,
                             record_every=1)
    ref = simulate(sc, progress=False)
    got = BaselineLoop(sc).run()
    assert got["q"].shape == ref.q.shape == (sc.n_periods + 1, sc.n)
    np.testing.assert_array_equal(got["t"], ref.t)
    for signal in ("q", "dq", "tau"):
        err = rel(got[signal], getattr(ref, signal))
        assert err <= TOL_TRAJ, f"{name}/{controller}: {signal} differs by {err:.3e} (relative)"
    # the run did something: the arm moved and the torque changed
    assert np.ptp(ref.dq) > 1e-3 and np.ptp(ref.tau) > 1e-2


def test_baseline_decimated_recording_matches():
    require("pinocchio", part="Pinocchio (pip package `pin`)")
    from benchmarks.baseline import BaselineLoop

    sc = dataclasses.replace(load_scenario("paper"), duration=0.0503, record_every=10)
    ref = simulate(sc, progress=False)
    got = BaselineLoop(sc).run()
    np.testing.assert_array_equal(got["t"], ref.t)
    assert rel(got["q"], ref.q) <= TOL_TRAJ


def test_baseline_plant_is_nsctrl_dynamics():
    pin = require("pinocchio", part="Pinocchio (pip package `pin`)")
    from benchmarks.baseline import pinocchio_arm

    robot = Robot.paper()
    model, data = pinocchio_arm(robot.spec)
    for q, dq in states(robot.n, 1):
        tau = np.linspace(-2.0, 3.0, robot.n)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert rel(M, robot.R(q)) <= TOL_MODEL
        assert rel(pin.nonLinearEffects(model, data, q, dq), robot.h(q, dq)) <= TOL_MODEL
        assert rel(pin.aba(model, data, q, dq, tau), robot.forward_dynamics(q, dq, tau)) <= TOL_MODEL


def test_mujoco_arm_inertia_and_bias_equal_nsctrl():
    require("mujoco", part="MuJoCo")
    from benchmarks import mujoco_arm

    robot = Robot.paper()
    m = mujoco_arm.model(robot.spec)
    assert (m.nq, m.nv, m.nu) == (robot.n, robot.n, robot.n)
    for q, dq in states(robot.n, 2):
        M, bias = mujoco_arm.inertia_and_bias(m, q, dq)
        assert rel(M, robot.R(q)) <= TOL_MODEL
        assert rel(bias, robot.h(q, dq)) <= TOL_MODEL
        _, g_only = mujoco_arm.inertia_and_bias(m, q, np.zeros(robot.n))
        assert rel(g_only, robot.g(q)) <= TOL_MODEL


def test_mujoco_arm_options_and_rk4_step():
    mujoco = require("mujoco", part="MuJoCo")
    from benchmarks import mujoco_arm

    robot = Robot.paper()
    m = mujoco_arm.model(robot.spec)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert m.opt.timestep == 1e-4
    np.testing.assert_array_equal(m.opt.gravity, [0.0, -robot.spec.gravity, 0.0])
    assert np.all(m.dof_damping == 0) and np.all(m.dof_armature == 0)
    d = mujoco.MjData(m)
    q, dq = np.array([np.pi / 3, -np.pi / 6, np.pi / 6, np.pi / 6]), np.zeros(robot.n)
    tau = np.array([10.0, 3.0, 1.0, 0.2])
    d.qpos[:], d.ctrl[:] = q, tau
    for _ in range(200):
        mujoco.mj_step(m, d)
        q, dq = robot.rk4_step(q, dq, tau, 1e-4)
    assert rel(d.qpos, q) <= 1e-12 and rel(d.qvel, dq) <= 1e-10


def test_mujoco_panda_equals_nsctrl():
    """MuJoCo's import of the Panda URDF (fingers locked: benchmarks/mujoco_arm.panda_model)
    is nsctrl's Robot.panda(): same joints and options, mj_fullM = R, qfrc_bias = h (and
    = g at dq = 0) to 1e-10, and 2000 RK4 steps with a held torque agree to rounding."""
    mujoco = require("mujoco", part="MuJoCo")
    from benchmarks import mujoco_arm

    robot = Robot.panda()
    m = mujoco_arm.panda_model(robot.spec.gravity)
    assert (m.nq, m.nv, m.nu) == (robot.n, robot.n, robot.n)
    assert tuple(m.joint(i).name for i in range(m.njnt)) == robot.joint_names
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and m.opt.timestep == 1e-4
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -robot.spec.gravity])
    assert np.all(m.dof_damping == 0) and np.all(m.dof_armature == 0) and np.all(m.dof_frictionloss == 0)
    off = mujoco.mjtDisableBit
    assert m.opt.disableflags & off.mjDSBL_LIMIT and m.opt.disableflags & off.mjDSBL_CONSTRAINT
    for q, dq in states(robot.n, 3):
        M, bias = mujoco_arm.inertia_and_bias(m, q, dq)
        assert rel(M, robot.R(q)) <= TOL_MODEL
        assert rel(bias, robot.h(q, dq)) <= TOL_MODEL
        _, g_only = mujoco_arm.inertia_and_bias(m, q, np.zeros(robot.n))
        assert rel(g_only, robot.g(q)) <= TOL_MODEL
    d = mujoco.MjData(m)
    q, dq = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4]), np.zeros(robot.n)
    tau = np.array([5.0, -8.0, 3.0, 6.0, -1.0, 0.5, 0.2])
    d.qpos[:], d.ctrl[:] = q, tau
    for _ in range(2000):
        mujoco.mj_step(m, d)
        q, dq = robot.rk4_step(q, dq, tau, 1e-4)
    assert np.max(np.abs(dq)) > 1.0, "the arm hardly moved: the comparison would be vacuous"
    assert rel(d.qpos, q) <= 1e-12 and rel(d.qvel, dq) <= 1e-10
