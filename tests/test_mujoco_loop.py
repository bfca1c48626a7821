"""The compiled controllers closed around an independent plant: MuJoCo's Panda.

MuJoCo compiles the same URDF (no geometry in it; the finger joints made fixed, so
its 7 joints are nsctrl's chain with the hand carried by link 7), integrates with
RK4 at the sampling period, zero armature and damping, joint limits and contacts
off, the torque held over each step (qfrc_applied). nsctrl.Controller runs one
sampling period per MuJoCo step. The closed loop must settle where nsctrl's own
plant settles: tip position within 1e-4 m, orientation within 1e-3 rad, the
commanded joints within 1e-3 rad.
"""

from __future__ import annotations

import re
from importlib.resources import files

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario, simulate

from ci_policy import require  # noqa: E402

mujoco = require("mujoco", part="MuJoCo")


def mujoco_panda(timestep: float):
    text = (files("nsctrl") / "robots" / "panda.urdf").read_text()
    text = re.sub(r'type="prismatic"', 'type="fixed"', text)  # lock the fingers, as nsctrl does
    m = mujoco.MjModel.from_xml_string(text)
    m.opt.timestep = timestep
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_LIMIT | mujoco.mjtDisableBit.mjDSBL_CONTACT
                           | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    assert m.nv == 7 and not m.dof_armature.any() and not m.dof_damping.any()
    return m


def test_mujoco_panda_is_nsctrl_panda():
    """Before closing a loop around it: MuJoCo's M(q) and bias forces equal R(q), h(q, dq)."""
    m, panda = mujoco_panda(1e-4), Robot.panda()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, dq = rng.uniform(-1.5, 1.5, 7), rng.uniform(-2, 2, 7)
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        M = np.zeros((7, 7))
        if hasattr(d, "qM"):
            mujoco.mj_fullM(m, M, d.qM)
        else:
            mujoco.mj_fullM(m, d, M)
        assert np.abs(M - panda.R(q)).max() <= 1e-12 * np.abs(M).max()
        assert np.abs(d.qfrc_bias - panda.h(q, dq)).max() <= 1e-12 * np.abs(d.qfrc_bias).max()


def closed_loop_mujoco(sc):
    """q and the controller's last diagnostics after the scenario's duration on MuJoCo."""
    m = mujoco_panda(sc.Ts)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = sc.q0, sc.dq0
    ctrl = Controller(sc)
    for _ in range(sc.n_periods):
        d.qfrc_applied[:] = ctrl.step(d.qpos, d.qvel)
        mujoco.mj_step(m, d)
    ctrl.step(d.qpos, d.qvel)  # the final instant, as simulate records it
    return d.qpos.copy(), ctrl.diagnostics


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
@pytest.mark.parametrize("name", ["panda-pose", "panda-position"])
def test_mujoco_plant_settles_at_the_same_equilibrium(name, kind):
    sc = load_scenario(name, controller=kind)
    ours = simulate(sc)
    q, y = closed_loop_mujoco(sc)
    e = y["e_x"]
    assert np.linalg.norm(e[:3]) < 1e-4 and np.linalg.norm(ours.e_x[-1, :3]) < 1e-4
    if sc.work.task == "pose":
        assert np.linalg.norm(e[3:]) < 1e-3
    tracked = list(sc.tracked)
    assert np.abs(q[tracked] - ours.q[-1, tracked]).max() < 1e-3
    assert np.abs(q - ours.q[-1]).max() < 1e-3, (q, ours.q[-1])
