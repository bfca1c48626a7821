"""Online targets closed around MuJoCo's Panda (tests/test_mujoco_loop.py builds it): the
circle of panda-circle streamed to Controller.set_target at 100 Hz gives the same tracking on
MuJoCo as on nsctrl's own plant."""

from __future__ import annotations

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario
from nsctrl.trajectory.command import resolve

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is in the test extra (pip install -e '.[test]')")
from test_mujoco_loop import mujoco_panda  # noqa: E402

SECONDS = 4.0     # the smooth start and the first turn of the circle
EVERY = 100       # periods between targets: 10 ms at Ts = 0.1 ms


def stream(sc, plant_step, q, dq):
    """Run the Controller against plant_step(q, dq, tau) -> (q, dq), a new target from the
    circle every 10 ms; the tip positions and the commands at every period."""
    robot = Robot(sc.robot)
    path = resolve(sc, robot).work.path
    t_path, pts = np.asarray(path.t), np.asarray(path.points)
    ctrl = Controller(sc, robot)
    o = ctrl.command.offsets["x_cmd"]
    X, C = [], []
    for k in range(int(round(SECONDS / sc.Ts))):
        t = k * sc.Ts
        if k % EVERY == 0:
            ctrl.set_target(pts[min(np.searchsorted(t_path, t), len(pts) - 1)])
        tau = ctrl.step(q, dq)
        X.append(robot.fk(q))
        C.append(ctrl.r[o].copy())
        q, dq = plant_step(q, dq, tau)
    return np.array(X), np.array(C)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_streamed_targets_track_the_same_on_mujoco(kind):
    sc = load_scenario("panda-circle", controller=kind)
    robot = Robot(sc.robot)
    m = mujoco_panda(sc.Ts)
    d = mujoco.MjData(m)

    def mujoco_step(q, dq, tau):
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, dq, tau
        mujoco.mj_step(m, d)
        return d.qpos.copy(), d.qvel.copy()

    def own_step(q, dq, tau):
        return robot.rk4_step(q, dq, tau, sc.Ts)

    q0, dq0 = np.array(sc.q0, float), np.array(sc.dq0, float)
    X_mj, C_mj = stream(sc, mujoco_step, q0.copy(), dq0.copy())
    X_ns, C_ns = stream(sc, own_step, q0.copy(), dq0.copy())
    assert np.array_equal(C_mj[0], C_ns[0])
    e_mj = np.linalg.norm(X_mj - C_mj, axis=1)
    e_ns = np.linalg.norm(X_ns - C_ns, axis=1)
    # Both plants are RK4 of the same dynamics at the same step (M and the bias forces equal
    # to 1e-12, test_mujoco_loop.py): the paths agree to far below the tracking error.
    assert np.abs(X_mj - X_ns).max() < 1e-9                       # m (measured: 3e-16)
    rms_mj, rms_ns = np.sqrt(np.mean(e_mj**2)), np.sqrt(np.mean(e_ns**2))
    assert abs(rms_mj - rms_ns) < 1e-3 * rms_ns and rms_ns < 2e-3  # the arm follows (m)
