"""The compiled controllers closed around an independent plant: MuJoCo's Panda.

MuJoCo compiles the same URDF (no geometry in it; the finger joints made fixed, so
its 7 joints are nsctrl's chain with the hand carried by link 7), integrates with
RK4 at the sampling period, zero armature and damping, joint limits and contacts
off, the torque held over each step (qfrc_applied). nsctrl.Controller runs one
sampling period per MuJoCo step. The closed loop must follow nsctrl's own closed loop
sample by sample: q(t), tau(t) and the joint disturbance observer's estimate
tau_dis_hat(t) over the whole run to 1e-9 of their scale (the two plants agree to 1e-12
per evaluation and the loop is stable; measured ~1e-14). The disturbance observer
cancels plant errors in the settled state, so comparing only the end could not tell
a wrong plant: the trajectories can, and a test shows that a 1 % heavier arm or one
link's inertia 10 % off breaks the comparison (by 1e-3 in tau: six orders above it).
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


#: Relative tolerance of the trajectory comparison: the plants agree to 1e-12 per
#: evaluation (test_mujoco_panda_is_nsctrl_panda) and the stable loop does not amplify it
#: (measured ~1e-14 in tau over 10 s); a 1 % plant error shows as ~5e-3.
TOL_TRAJ = 1e-9


def closed_loop_mujoco(sc, model=None) -> dict:
    """q, tau and tau_dis_hat on MuJoCo at the samples nsctrl.simulate records (every
    ``record_every``-th period and the last); ``model``: a MuJoCo model to use instead."""
    m = mujoco_panda(sc.Ts) if model is None else model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = sc.q0, sc.dq0
    ctrl = Controller(sc)
    every, last = sc.record_every, sc.n_periods
    out = {"q": [], "tau": [], "tau_dis_hat": []}
    for k in range(last + 1):
        tau = ctrl.step(d.qpos, d.qvel)  # at k = last: the final instant, as simulate records it
        if k % every == 0 or k == last:
            for key, v in (("q", d.qpos), ("tau", tau), ("tau_dis_hat", ctrl.diagnostics["tau_dis_hat"])):
                out[key].append(np.array(v))
        if k < last:
            d.qfrc_applied[:] = tau
            mujoco.mj_step(m, d)
    return {key: np.array(v) for key, v in out.items()} | {"e_x": ctrl.diagnostics["e_x"]}


def trajectory_differences(ours, theirs) -> dict:
    """max |difference| / max |nsctrl's signal| of q, tau and tau_dis_hat over the run."""
    return {key: float(np.abs(theirs[key] - getattr(ours, key)).max() / np.abs(getattr(ours, key)).max())
            for key in ("q", "tau", "tau_dis_hat")}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
@pytest.mark.parametrize("name", ["panda-pose", "panda-position"])
def test_mujoco_closed_loop_follows_nsctrl_trajectory(name, kind):
    import dataclasses

    sc = load_scenario(name, controller=kind)
    # panda-position: its first 10 of 30 s (the reach, the disturbance observer's work and the
    # self-motion under way; sample by sample equality there is what a wrong plant breaks),
    # 100,000 periods as panda-pose, to keep the Python loop around MuJoCo short
    sc = dataclasses.replace(sc, duration=min(sc.duration, 10.0))
    ours = simulate(sc)
    theirs = closed_loop_mujoco(sc)
    assert theirs["q"].shape == ours.q.shape
    diff = trajectory_differences(ours, theirs)
    assert max(diff.values()) <= TOL_TRAJ, diff
    # and it reached its task: position error below 1e-4 m after the 10 s (the README's final
    # errors, after 10 and 30 s: 9.4e-14 - 7.8e-6 m)
    assert np.linalg.norm(theirs["e_x"][:3]) < 1e-4


@pytest.mark.parametrize("wrong", ["mass +1 %", "inertia of link 4 +10 %"])
def test_a_wrong_plant_breaks_the_trajectory_comparison(wrong):
    """The same comparison on 0.5 s of panda-pose: the correct plant passes, a wrong one fails
    by orders of magnitude (measured: tau 3e-3 to 6e-3 relative)."""
    import dataclasses

    sc = dataclasses.replace(load_scenario("panda-pose", controller="pid"), duration=0.5)
    ours = simulate(sc)
    assert max(trajectory_differences(ours, closed_loop_mujoco(sc)).values()) <= TOL_TRAJ
    m = mujoco_panda(sc.Ts)
    if wrong.startswith("mass"):
        m.body_mass[:] *= 1.01
    else:
        m.body_inertia[4] *= 1.1
    diff = trajectory_differences(ours, closed_loop_mujoco(sc, model=m))
    assert diff["tau"] > 1e3 * TOL_TRAJ and diff["tau_dis_hat"] > 1e3 * TOL_TRAJ, diff
