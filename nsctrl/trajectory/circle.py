"""The circle of the ``panda-circle`` and ``paper-circle`` scenarios, as CSV samples.

The angle theta(t) runs up smoothly: over the ramp time T_r its rate grows as
omega s(u), s(u) = 10u^3 - 15u^4 + 6u^5 (u = (t - t_0)/T_r), so theta, its rate and
its acceleration are continuous from rest; then ``turns`` turns at the constant rate
omega = 2 pi frequency, then the mirror-image ramp down to rest. With T_r = 1 /
frequency the ramps add one full turn, so the path ends where it began. The point is
``center + radius (cos theta e1 + sin theta e2)``.
"""

from __future__ import annotations

import numpy as np


def circle_angle(t, t0: float, frequency: float, turns: float, ramp: float) -> np.ndarray:
    """theta(t), rad: rest until t0, the ramp up, ``turns`` turns at 2 pi frequency, the ramp
    down, rest."""
    t = np.asarray(t, float)
    w = 2 * np.pi * frequency
    T_c = turns / frequency
    S = lambda u: u**4 * (2.5 - 3 * u + u**2)  # noqa: E731  integral of s from 0 to u
    u1 = np.clip((t - t0) / ramp, 0, 1)
    th = w * ramp * S(u1)
    tc = np.clip(t - t0 - ramp, 0, T_c)
    th = th + w * tc
    u2 = np.clip((t - t0 - ramp - T_c) / ramp, 0, 1)
    return th + w * ramp * (S(1.0) - S(1 - u2))


def circle_csv(t0: float, frequency: float, turns: float, ramp: float, radius: float,
               center, e1, e2, dt: float, t_end: float, rotation_columns: bool = False) -> str:
    """The CSV text of the circle sampled every dt from t0 to t_end (header ``t,x,y[,z]``, with
    ``rx,ry,rz`` when ``rotation_columns``: the rotation vector zero, the orientation held)."""
    t = t0 + np.arange(0.0, t_end - t0 + dt / 2, dt)
    th = circle_angle(t, t0, frequency, turns, ramp)
    pts = (np.asarray(center, float) + radius * (np.cos(th)[:, None] * np.asarray(e1, float)
                                                 + np.sin(th)[:, None] * np.asarray(e2, float)))
    cols = ["t", "x", "y", "z"][:1 + pts.shape[1]] + (["rx", "ry", "rz"] if rotation_columns else [])
    lines = [",".join(cols)]
    for k in range(len(t)):
        vals = [t[k], *pts[k]] + ([0.0, 0.0, 0.0] if rotation_columns else [])
        lines.append(",".join(f"{v:.12g}" for v in vals))
    return "\n".join(lines) + "\n"
