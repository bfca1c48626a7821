"""Online targets (Controller.set_target, set_null_target; nsctrl/trajectory/online.py): a new
random target every 10 ms (seeded) never breaks the motion limits of the command, and the arm
follows it on nsctrl's plant."""

from __future__ import annotations

from dataclasses import replace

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


def _orientations(ctrl, r):
    """R_cmd = Exp(phi) R_a (rows of r) and the angular velocity w = J_l(phi) dphi, rad/s."""
    o = ctrl.command.offsets
    phi, dphi = r[:, o["phi_cmd"]], r[:, o["xd_cmd"]][:, 3:]
    R = so3.exp(phi) @ r[:, o["R_a"]].reshape(-1, 3, 3).transpose(0, 2, 1)
    return R, np.einsum("kij,kj->ki", so3.left_jacobian(phi), dphi)


def test_orientation_targets_re_anchor_continuously_across_the_wrap_and_a_long_rotation():
    """set_target with orientations that re-anchor R_a (online.REANCHOR, pi/2): a target whose
    roll crosses +-pi (roll +3.0 to -3.0, with a yaw of 1.7 rad, beyond REANCHOR: re-anchored
    at the first target), then a rotation of 7.25 rad about the base z axis given as 29
    targets of 0.25 rad every 0.3 s (re-anchored each time the target is more than pi/2 from
    the anchor). The command rotation R_cmd = Exp(phi) R_a and its angular velocity are
    continuous through every re-anchoring, it takes the short way round, turns the whole
    7.25 rad and ends on the last target.

    The command does not depend on the measurements, so the controller steps at a fixed state,
    at Ts = 1 ms (Ruckig's period; the bounds scale with it). Measured: 1.01 rad/s at most, the
    angular velocity changing by at most 5.66 rad/s^2 times Ts per period, 7 re-anchorings, the
    wrap's path 0.3 % longer than its geodesic, the end 3e-17 rad from the target. Tolerances: |dphi| <= sqrt(3) rad/s (three axes at 1 rad/s) and ||J_l|| = 1 bound the
    rotation per period by sqrt(3) Ts; the angular acceleration (4 rad/s^2 per axis, with the
    chart's rate d/dt J_l at most |dphi|^2 more) bounds the change of w per period by
    2 sqrt(3) 4 Ts; both with 1e-6 for rounding. The path length of Ruckig's straight line in
    phi is within 2 % of the geodesic (measured 0.3 %). The end: Ruckig's target exactly, so
    1e-9 rad (Exp and Log to rounding).
    """
    from nsctrl.spec import matrix_rpy
    from nsctrl.trajectory.online import REANCHOR

    sc = replace(load_scenario("panda-circle", controller="pid"), Ts=1e-3)
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0, float), np.zeros(sc.n)
    x0 = robot.fk(q)
    R0 = robot.pose(q)[:3, :3]
    rpy0 = np.array(matrix_rpy(R0.tolist()))
    rows = []

    def steps(seconds):
        for _ in range(int(round(seconds / sc.Ts))):
            ctrl.step(q, dq)
            rows.append(ctrl.r.copy())

    # across the wrap of roll
    ctrl.set_target(x0, [3.0, *rpy0[1:]])
    steps(4.0)
    k_wrap = len(rows)
    rpy_wrap = np.array([-3.0, rpy0[1], rpy0[2] + 1.7])
    ctrl.set_target(x0, rpy_wrap)
    steps(4.0)
    k_long = len(rows)
    R_start = so3.rpy_matrix(rpy_wrap)
    targets = [so3.exp(np.array([0.0, 0.0, 0.25 * (j + 1)])) @ R_start for j in range(29)]
    for R_t in targets:
        ctrl.set_target(x0, matrix_rpy(R_t.tolist()))
        steps(0.3)
    steps(3.0)
    r = np.array(rows)
    R, w = _orientations(ctrl, r)
    step = np.linalg.norm(so3.log(R[1:] @ np.swapaxes(R[:-1], 1, 2)), axis=1)   # rad per period
    assert step.max() <= np.sqrt(3) * sc.Ts * (1 + 1e-6), step.max()
    dw = np.linalg.norm(np.diff(w, axis=0), axis=1)
    assert dw.max() <= 2 * np.sqrt(3) * 4.0 * sc.Ts * (1 + 1e-6), dw.max()
    o = ctrl.command.offsets
    anchors = np.flatnonzero(np.any(np.diff(r[:, o["R_a"]], axis=0) != 0, axis=1))
    # one re-anchoring at the wrap, one each time the long rotation passes pi/2 from its anchor
    assert np.sum((anchors >= k_wrap - 1) & (anchors < k_long - 1)) == 1
    assert np.sum(anchors >= k_long - 1) >= int(7.25 / REANCHOR) - 1
    assert np.linalg.norm(r[:, o["phi_cmd"]], axis=1).max() <= REANCHOR + 0.25
    # the wrap the short way (the geodesic, 1.72 rad; the long way would be 4.56 rad), the
    # long rotation all of its 7.25 rad
    R_first = so3.rpy_matrix(np.array([3.0, *rpy0[1:]]))
    short = np.linalg.norm(so3.log(R_start @ R_first.T))
    assert short < np.pi / 2 + 0.2
    assert short <= step[k_wrap - 1:k_long].sum() <= 1.02 * short
    assert 7.25 <= step[k_long - 1:].sum() <= 1.02 * 7.25
    assert np.linalg.norm(so3.log(targets[-1] @ R[-1].T)) < 1e-9
    assert np.abs(r[-1, o["x_cmd"]] - x0).max() < 1e-12 and np.abs(w[-1]).max() < 1e-12
