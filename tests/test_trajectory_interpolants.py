"""The interpolants of moving commands (nsctrl/trajectory/): continuity at waypoints, the
geodesic, a sampled CSV of an analytic curve, the generated law's Exp and J_l."""

from __future__ import annotations

import numpy as np
import pytest

from nsctrl.trajectory import so3
from nsctrl.trajectory.sampled import SampledRotation, spline
from nsctrl.trajectory.spec import read_csv
from nsctrl.trajectory.waypoints import WaypointRotation, waypoint_curve

RNG = np.random.default_rng(16)


def _jumps(curve, t, eps=1e-11):
    """Largest change of position, velocity, acceleration across each t_i (+- eps s): what a
    jump would leave, the slopes times 2 eps (< 1e-9 for these curves)."""
    before, after = curve(t - eps), curve(t + eps)
    return [np.abs(a - b).max() for a, b in zip(before, after)]


def test_waypoints_are_c2_everywhere_and_at_rest_at_the_ends():
    t = np.cumsum(RNG.uniform(0.3, 1.5, 8))
    pts = RNG.uniform(-0.5, 0.5, (8, 3))
    curve = waypoint_curve(t, pts)
    p, v, a = curve(t)
    assert np.abs(p - pts).max() < 1e-12                      # through every waypoint
    assert max(_jumps(curve, t[1:-1])) < 1e-9                  # p, v, a continuous at each
    assert np.abs(v[[0, -1]]).max() < 1e-12 and np.abs(a[[0, -1]]).max() < 1e-12  # rounding of the quintic at u = 1
    # held before and after, continuously
    assert max(_jumps(curve, t[[0, -1]])) < 1e-9
    # the derivatives are those of the position: central differences agree to O(h^2)
    tm = np.linspace(t[0] + 0.01, t[-1] - 0.01, 400)
    h = 1e-5
    pm, vm, am = curve(tm)
    assert np.abs((curve(tm + h)[0] - curve(tm - h)[0]) / (2 * h) - vm).max() < 1e-6
    assert np.abs((curve(tm + h)[1] - curve(tm - h)[1]) / (2 * h) - am).max() < 1e-4


def test_two_waypoints_are_the_chapters_quintic_blend():
    curve = waypoint_curve([0.0, 5.0], [[0.2], [1.0]])
    tq = np.linspace(0, 5, 101)
    u = tq / 5
    expected = 0.2 + 0.8 * (10 * u**3 - 15 * u**4 + 6 * u**5)
    assert np.abs(curve(tq)[0][:, 0] - expected).max() < 1e-14


def test_orientation_waypoints_continuous_and_along_segment_geodesics():
    t = np.array([0.0, 1.0, 2.5, 3.0])
    R = so3.exp(RNG.uniform(-1.5, 1.5, (4, 3)))
    rot = WaypointRotation(t, R)
    phi, dphi, ddphi, R_a = rot(t)
    Rt = so3.exp(phi) @ R_a.reshape(-1, 3, 3).transpose(0, 2, 1)
    assert np.abs(Rt - R).max() < 1e-12
    for k in (1, 2):  # at rest at every waypoint: angular velocity and acceleration 0
        for eps in (-1e-11, 1e-11):
            _, w, dw, _ = rot(np.array([t[k] + eps]))
            assert np.abs(w).max() < 1e-9 and np.abs(dw).max() < 1e-7


def test_geodesic_at_179_degrees_takes_the_short_way():
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    angle = np.radians(179.0)
    R0 = so3.exp(np.array([0.3, -0.2, 0.1]))
    R1 = so3.exp(angle * axis) @ R0
    rot = WaypointRotation([0.0, 2.0], np.stack([R0, R1]))
    tq = np.linspace(0, 2, 201)
    phi, _, _, R_a = rot(tq)
    rel = so3.log(so3.exp(phi) @ R_a.reshape(-1, 3, 3).transpose(0, 2, 1) @ R0.T)
    ang = np.linalg.norm(rel, axis=1)
    assert ang.max() < angle + 1e-9                     # never beyond 179 degrees
    assert np.all(np.diff(ang) >= -1e-12)                # monotone: one way round
    on_axis = rel[ang > 1e-6] / ang[ang > 1e-6, None]
    assert np.abs(on_axis - axis).max() < 1e-9           # about the shortest rotation's axis
    assert abs(ang[100] - angle / 2) < 1e-12             # halfway at half time


def _analytic(t):
    x = np.stack([0.1 * np.sin(2 * t), 0.05 * np.cos(3 * t) + 0.3 * t], 1)
    v = np.stack([0.2 * np.cos(2 * t), -0.15 * np.sin(3 * t) + 0.3], 1)
    a = np.stack([-0.4 * np.sin(2 * t), -0.45 * np.cos(3 * t)], 1)
    return x, v, a


def test_sampled_csv_reproduces_an_analytic_curve(tmp_path):
    ts = np.round(np.arange(0, 4.0 + 1e-9, 0.01), 10)
    x, _, _ = _analytic(ts)
    f = tmp_path / "curve.csv"
    f.write_text("t,x,y\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n" for a, b, c in zip(ts, *x.T)))
    path = read_csv(f, "curve.csv", 2, False, False)
    curve = spline(path.t, path.points)
    tq = np.linspace(0, 4, 4001)
    p, v, a = curve(tq)
    xe, ve, ae = _analytic(tq)
    inner = (tq > 0.1) & (tq < 3.9)
    # The C2 cubic spline of h = 10 ms: position error h^4 max|x''''| / 384 ~ 1e-10 m inside,
    # the one-sided end slopes (error h^2 |x'''| / 3 ~ 4e-5 m/s) leave ~1e-7 m near the ends;
    # velocity O(h^3) inside, acceleration O(h^2) (h^2 |x''''| / 12 ~ 1.4e-5 m/s^2).
    assert np.abs(p - xe).max() < 2e-7
    assert np.abs(p[inner] - xe[inner]).max() < 1e-9
    assert np.abs(v[inner] - ve[inner]).max() < 1e-6
    assert np.abs(a[inner] - ae[inner]).max() < 5e-4


def test_sampled_rotation_reproduces_an_analytic_rotation():
    ts = np.arange(0, 3.0 + 1e-9, 0.01)
    axis = np.array([0.0, 0.6, 0.8])
    phi = lambda t: (0.8 * np.sin(1.5 * t) + 2.5 * t)[:, None] * axis  # noqa: E731  beyond pi
    rot = SampledRotation(ts, so3.exp(phi(ts)))
    tq = np.linspace(0.05, 2.95, 300)
    p, dp, _, R_a = rot(tq)
    R = so3.exp(p) @ R_a.reshape(-1, 3, 3).transpose(0, 2, 1)
    err = np.linalg.norm(so3.log(R @ so3.exp(phi(tq)).transpose(0, 2, 1)), axis=1)
    assert err.max() < 1e-8       # rad: the spline's O(h^4) through the unwrapped log
    w = (so3.left_jacobian(p) @ dp[:, :, None])[:, :, 0]
    w_true = (1.2 * np.cos(1.5 * tq) + 2.5)[:, None] * axis
    assert np.abs(w - w_true).max() < 1e-5


@pytest.mark.parametrize("phi", [np.zeros(3), [1e-4, -2e-4, 3e-5], [0.3, -1.2, 0.5], [0, 0, 3.1]])
def test_exp_log_and_left_jacobian(phi):
    phi = np.asarray(phi, float)
    R = so3.exp(phi)
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-15 * 10
    assert np.abs(so3.log(R) - phi).max() < 1e-12
    # J_l: the angular velocity of Exp(phi(t)), by a central difference of Exp along dphi
    dphi, h = np.array([0.7, -0.2, 0.4]), 1e-6
    dR = (so3.exp(phi + h * dphi) - so3.exp(phi - h * dphi)) / (2 * h)
    W = dR @ R.T
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    assert np.abs(so3.left_jacobian(phi) @ dphi - w).max() < 1e-8
