"""Waypoints with times: the interpolants of ``[[work.waypoints]]`` and ``[[null.waypoints]]``.

Rule (docs/controller.md, "Trajectories"):

* positions and joint angles: the piecewise quintic through every waypoint whose
  velocity and acceleration at the interior waypoints are those of the C2 cubic spline
  with zero end velocities, and zero velocity and acceleration at the first and last
  waypoint. Position, velocity and acceleration are continuous at every waypoint; the
  command is at rest at both ends (two waypoints: the chapter's quintic blend
  10u^3 - 15u^4 + 6u^5).
* orientation: segment by segment along the geodesic R(t) = Exp(s(u) d_i) R_i,
  d_i = Log(R_{i+1} R_i^T) (|d_i| <= pi: never the long way round), timed by
  s(u) = 10u^3 - 15u^4 + 6u^5, so the angular velocity s'(u) d_i / h_i and acceleration
  are continuous (zero) at every waypoint: the orientation comes to rest at each.
"""

from __future__ import annotations

import numpy as np

from . import so3
from .spline import Hermite5, clamped_slopes, cubic_accelerations


def waypoint_curve(t, points) -> Hermite5:
    """The position (or joint) interpolant of the rule above."""
    t, p = np.asarray(t, float), np.asarray(points, float)
    v = clamped_slopes(t, p, 0.0, 0.0)
    a = cubic_accelerations(t, p, v)
    a[0] = a[-1] = 0.0
    return Hermite5(t, p, v, a)


def quintic_timing(u):
    """s(u) = 10u^3 - 15u^4 + 6u^5 and its first and second derivatives in u."""
    return (u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2,
            60 * u * (1 - u) * (1 - 2 * u))


class WaypointRotation:
    """Orientation through rotation matrices R (N+1, 3, 3) at times t, along the segment
    geodesics. Call: (phi, dphi, ddphi, R_a) at the times, R_cmd = Exp(phi) R_a."""

    def __init__(self, t, R: np.ndarray):
        self.t = np.asarray(t, float)
        self.R = np.asarray(R, float)
        self.d = so3.log(self.R[1:] @ np.swapaxes(self.R[:-1], -1, -2))  # (N, 3)

    def __call__(self, tq):
        tq = np.atleast_1d(np.asarray(tq, float))
        N = len(self.d)
        i = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, N - 1)
        h = (self.t[i + 1] - self.t[i])[:, None]
        u = np.clip((tq - self.t[i])[:, None] / h, 0.0, 1.0)
        s, ds, dds = quintic_timing(u)
        after = tq >= self.t[-1]
        # past the last waypoint: anchored at it with phi = 0 (the same rotation as s = 1)
        i_a = np.where(after, N, i)
        s = np.where(after[:, None], 0.0, s)
        d = self.d[i]
        R_a = self.R[i_a].transpose(0, 2, 1).reshape(-1, 9)  # column-major
        return s * d, ds / h * d, dds / h**2 * d, R_a
