"""Online targets (Controller.set_target, set_null_target; nsctrl/trajectory/online.py): a new
random target every 10 ms (seeded) never breaks the motion limits of the command, and the arm
follows it on nsctrl's plant."""

from __future__ import annotations

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario
from nsctrl.trajectory import so3

# Ruckig's limits hold to rounding; the jerk is the acceleration's difference over one period
# (the mean jerk over it), so it is bounded by the limit too.
REL = 1e-9


def run(sc, targets, seconds, every=100):
    """Closed loop on nsctrl's own plant (RK4 per period) with targets(k) called every
    ``every`` periods (10 ms at Ts = 0.1 ms); returns the recorded r and q."""
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0, float), np.array(sc.dq0, float)
    R, Q = [], []
    for k in range(int(round(seconds / sc.Ts))):
        if k % every == 0:
            targets(ctrl, k)
        tau = ctrl.step(q, dq)
        R.append(ctrl.r.copy())
        Q.append(q.copy())
        q, dq = robot.rk4_step(q, dq, tau, sc.Ts)
    return ctrl, robot, np.array(R), np.array(Q), q


def check_limits(r, o, lim, Ts, pos, vel, acc):
    v, a = r[:, vel], r[:, acc]
    assert np.all(np.abs(v) <= np.asarray(lim.velocity) * (1 + REL)), np.abs(v).max(0)
    assert np.all(np.abs(a) <= np.asarray(lim.acceleration) * (1 + REL)), np.abs(a).max(0)
    jerk = np.abs(np.diff(a, axis=0)) / Ts
    assert np.all(jerk <= np.asarray(lim.jerk) * (1 + 1e-6)), jerk.max(0)
    # and the command is the integral of its rates (a consistent state, no jumps)
    x = r[:, pos]
    assert np.abs(np.diff(x, axis=0) - Ts * (v[1:] + v[:-1]) / 2).max() < 1e-6


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_planar_targets_every_10_ms_keep_the_limits_and_the_arm_follows(kind):
    sc = load_scenario("paper-circle", controller=kind)
    rng = np.random.default_rng(7)
    centre = np.array(sc.work.x_cmd)
    last = {}

    def targets(ctrl, k):
        if k == 0:  # settle first: the arm starts away from the circle (the chapter's step)
            return
        if k < 15000:
            last["x"] = centre + rng.uniform(-0.05, 0.05, 2)
            ctrl.set_target(last["x"])

    wait = {"k": 10000}

    def delayed(ctrl, k):
        if k >= wait["k"]:
            targets(ctrl, k)

    ctrl, robot, r, Q, q = run(sc, delayed, 7.0)
    o = ctrl.command.offsets
    moving = slice(10000, None)
    check_limits(r[moving], o, sc.work.motion_limits, sc.Ts, o["x_cmd"], o["xd_cmd"], o["xdd_cmd"])
    # 5.5 s after the last target (the null-space blend ends at 5 s): the command is there and
    # the arm within 1 mm of it
    assert np.abs(r[-1, o["x_cmd"]] - last["x"]).max() < 1e-12
    assert np.linalg.norm(robot.fk(q) - last["x"]) < 1e-3


def test_null_targets_every_10_ms_keep_the_joint_limits():
    sc = load_scenario("paper-circle", controller="nso")
    rng = np.random.default_rng(11)
    q_last = {}

    def targets(ctrl, k):
        if 10000 <= k < 15000:
            q = np.array(sc.null.q_cmd) + rng.uniform(-0.1, 0.1, 4)
            q_last["q"] = q
            ctrl.set_null_target(q)

    ctrl, robot, r, Q, q = run(sc, targets, 8.0)
    o = ctrl.command.offsets
    check_limits(r[10000:], o, sc.null.motion_limits, sc.Ts, o["q_cmd"], o["qd_cmd"], o["qdd_cmd"])
    assert np.abs(r[-1, o["q_cmd"]] - q_last["q"]).max() < 1e-12
    tracked = list(sc.tracked)
    # rad: 6.5 s after the last target; the observer's joints settle in about 5 s (paper)
    assert np.abs(q[tracked] - q_last["q"][tracked]).max() < 5e-3


@pytest.mark.slow
def test_pose_targets_every_10_ms_keep_the_limits_and_the_panda_follows():
    sc = load_scenario("panda-circle", controller="pid")
    robot = Robot(sc.robot)
    T0 = robot.pose(np.array(sc.q0))
    rng = np.random.default_rng(5)
    last = {}

    def targets(ctrl, k):
        if k < 10000:
            x = T0[:3, 3] + rng.uniform(-0.05, 0.05, 3)
            R = so3.exp(rng.uniform(-0.2, 0.2, 3)) @ T0[:3, :3]
            from nsctrl.spec import matrix_rpy

            rpy = matrix_rpy(R.tolist())
            last.update(x=x, R=R)
            ctrl.set_target(x, rpy)

    ctrl, robot, r, Q, q = run(sc, targets, 2.0)
    o = ctrl.command.offsets
    m = slice(o["x_cmd"].start, o["phi_cmd"].stop)
    check_limits(r, o, sc.work.motion_limits, sc.Ts, m, o["xd_cmd"], o["xdd_cmd"])
    T = robot.pose(q)
    assert np.linalg.norm(T[:3, 3] - last["x"]) < 1e-3                       # m
    assert np.linalg.norm(so3.log(last["R"] @ T[:3, :3].T)) < 2e-3           # rad
