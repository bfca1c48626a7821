"""Piecewise polynomials through knots: the C2 cubic spline and the quintic Hermite.

One evaluator, :class:`Hermite5`, the quintic through position, velocity and
acceleration given at every knot, serves both interpolants
(docs/controller.md, "Trajectories"): the waypoints (rates from the C2 cubic spline
with zero end velocity, zero end acceleration) and the sampled files (rates of the C2
cubic spline itself, which the quintic then reproduces exactly).
"""

from __future__ import annotations

import numpy as np


def clamped_slopes(t: np.ndarray, p: np.ndarray, v0, vN) -> np.ndarray:
    """Knot velocities of the C2 cubic spline through (t_i, p_i) with end velocities v0, vN.

    C2 at the interior knots (Hermite form, h_i = t_{i+1} - t_i, D_i = p_{i+1} - p_i):
    ``v_{i-1}/h_{i-1} + 2 v_i (1/h_{i-1} + 1/h_i) + v_{i+1}/h_i = 3 (D_{i-1}/h_{i-1}^2 + D_i/h_i^2)``,
    solved by the Thomas algorithm (diagonally dominant). p has shape (N+1, d).
    """
    t, p = np.asarray(t, float), np.asarray(p, float)
    h, D = np.diff(t), np.diff(p, axis=0)
    N = len(h)
    v = np.zeros_like(p)
    v[0], v[-1] = v0, vN
    if N < 2:
        return v
    lo, up = 1 / h[:-1], 1 / h[1:]
    diag = 2 * (lo + up)
    rhs = 3 * (D[:-1] * (lo**2)[:, None] + D[1:] * (up**2)[:, None])
    rhs[0] -= lo[0] * v[0]
    rhs[-1] -= up[-1] * v[-1]
    m = len(diag)
    c, d = np.zeros(m), np.zeros_like(rhs)
    c[0], d[0] = up[0] / diag[0], rhs[0] / diag[0]
    for i in range(1, m):
        den = diag[i] - lo[i] * c[i - 1]
        c[i] = up[i] / den
        d[i] = (rhs[i] - lo[i] * d[i - 1]) / den
    for i in range(m - 2, -1, -1):
        d[i] -= c[i] * d[i + 1]
    v[1:-1] = d
    return v


def cubic_accelerations(t: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Knot accelerations of the cubic Hermite pieces with knot velocities v: at the left end
    of each piece ``6 D/h^2 - (4 v_i + 2 v_{i+1})/h``, at the last knot ``-6 D/h^2 + (2 v_{N-1} +
    4 v_N)/h`` (equal from both sides at interior knots when v are the C2 slopes)."""
    h = np.diff(t)[:, None]
    D = np.diff(p, axis=0)
    a = np.zeros_like(p)
    a[:-1] = 6 * D / h**2 - (4 * v[:-1] + 2 * v[1:]) / h
    a[-1] = -6 * D[-1] / h[-1] ** 2 + (2 * v[-2] + 4 * v[-1]) / h[-1]
    return a


class Hermite5:
    """The piecewise quintic through p, v, a at the knots t (each of shape (N+1, d)).

    Before t_0 and after t_N it holds the end position with zero velocity and acceleration.
    Position, velocity and acceleration are continuous at every knot by construction.
    """

    def __init__(self, t, p, v, a):
        self.t = np.asarray(t, float)
        p, v, a = (np.asarray(x, float) for x in (p, v, a))
        h = np.diff(self.t)[:, None]
        D = np.diff(p, axis=0)
        v0, v1, a0, a1 = v[:-1] * h, v[1:] * h, a[:-1] * h**2 / 2, a[1:] * h**2 / 2
        self.coef = np.stack([p[:-1], v0, a0,
                              10 * D - 6 * v0 - 4 * v1 - 3 * a0 + a1,
                              -15 * D + 8 * v0 + 7 * v1 + 3 * a0 - 2 * a1,
                              6 * D - 3 * v0 - 3 * v1 - a0 + a1])  # (6, N, d), in u
        self.h = h
        self.p_end = p[-1]

    def __call__(self, tq) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) at the times tq, each of shape (len(tq), d)."""
        tq = np.atleast_1d(np.asarray(tq, float))
        i = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, len(self.h) - 1)
        h = self.h[i]
        u = np.clip((tq - self.t[i])[:, None] / h, 0.0, 1.0)
        c0, c1, c2, c3, c4, c5 = np.take(self.coef, i, axis=1)  # each (len(tq), d), contiguous
        pos = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
        vel = (c1 + u * (2 * c2 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))) / h
        acc = (2 * c2 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5))) / h**2
        outside = ((tq < self.t[0]) | (tq > self.t[-1]))[:, None]
        return pos, np.where(outside, 0.0, vel), np.where(outside, 0.0, acc)
