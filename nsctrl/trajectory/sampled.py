"""The interpolant of a sampled trajectory (a CSV file, read by nsctrl.trajectory.spec).

File: a header row naming the columns, then one row per sample; ``#`` starts a comment.
Columns: ``t`` (s, strictly increasing), the task position (``x,y`` planar, ``x,y,z``
spatial, m) and for the pose task the orientation, either ``rx,ry,rz`` (rotation vector,
rad, base frame) or ``roll,pitch,yaw`` (rad, R = Rz(yaw) Ry(pitch) Rx(roll)).

Interpolation rule (docs/controller.md, "Trajectories"): each coordinate by the C2 cubic
spline through the samples, its end velocities the second-order one-sided differences
of the first and last three samples; velocity and acceleration are the spline's first
and second derivatives (continuous). The orientation by the same spline of the rotation
vector phi_k = Log(R_k R_0^T) relative to the first sample (unwrapped so it is
continuous), R_cmd = Exp(phi) R_0; the angular velocity J_l(phi) dphi/dt follows in the
generated law (derive/command.py).
"""

from __future__ import annotations

import numpy as np

from . import so3
from .spline import Hermite5, clamped_slopes, cubic_accelerations

def end_slopes(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Second-order one-sided differences at both ends (first-order with two samples)."""
    if len(t) < 3:
        s = (y[1] - y[0]) / (t[1] - t[0])
        return s, s

    def one_sided(t0, t1, t2, y0, y1, y2):
        h1, h2 = t1 - t0, t2 - t0
        return (-(h1 + h2) / (h1 * h2) * y0 + h2 / (h1 * (h2 - h1)) * y1 - h1 / (h2 * (h2 - h1)) * y2)

    return (one_sided(t[0], t[1], t[2], y[0], y[1], y[2]),
            one_sided(t[-1], t[-2], t[-3], y[-1], y[-2], y[-3]))


def spline(t, y) -> Hermite5:
    """The C2 cubic spline of the rule above, as a :class:`Hermite5` (exactly the cubic)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    v0, vN = end_slopes(t, y)
    v = clamped_slopes(t, y, v0, vN)
    return Hermite5(t, y, v, cubic_accelerations(t, y, v))


class SampledRotation:
    """Orientation of a sampled path: R_cmd = Exp(phi(t)) R_0, phi the spline of the
    unwrapped Log(R_k R_0^T). Call: (phi, dphi, ddphi, R_a) at the times."""

    def __init__(self, t, R: np.ndarray):
        self.R0 = R[0]
        phi = so3.unwrap(so3.log(R @ self.R0.T))
        self.curve = spline(t, phi)

    def __call__(self, tq):
        phi, dphi, ddphi = self.curve(tq)
        return phi, dphi, ddphi, np.broadcast_to(self.R0.flatten(order="F"), (len(phi), 9))
