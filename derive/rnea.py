"""Recursive Newton-Euler inverse dynamics of the planar chain (SymPy, unexpanded).

tau = R(q) qdd + h(q, dq) computed link by link in O(n) operations: velocities
and accelerations outwards from the base, forces and moments inwards from the
tip. The generated forward dynamics uses this h because it costs a fraction of
the expanded Lagrangian one; :mod:`derive.identities` proves that the two are
the same function (``(1) by recursion equals (1) by the Lagrangian``).

Gravity enters as an upward acceleration g0 of the base. Vectors are 2-D in
the world frame; the planar cross product is a x b = a_x b_y - a_y b_x.
"""

from __future__ import annotations

import sympy as sp


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def inverse_dynamics(chain, ddq) -> sp.Matrix:
    """tau of (1) for accelerations ddq, by recursive Newton-Euler, N m."""
    n = chain.n
    e = [(sp.cos(chain.theta(i)), sp.sin(chain.theta(i))) for i in range(n)]  # link directions
    w, dw = [], []  # absolute angular velocity and acceleration of each link
    a = (sp.Integer(0), chain.g0)  # acceleration of joint i's origin (gravity as base acceleration)
    a_c = []
    for i in range(n):
        w.append((w[-1] if w else 0) + chain.dq[i])
        dw.append((dw[-1] if dw else 0) + ddq[i])
        ex, ey = e[i]
        # a point at distance r along the link: a + dw r e_perp - w^2 r e, with e_perp = (-ey, ex)
        def at(r):
            return (a[0] - dw[i] * r * ey - w[i] ** 2 * r * ex,
                    a[1] + dw[i] * r * ex - w[i] ** 2 * r * ey)
        a_c.append(at(chain.lc[i]))
        a = at(chain.l[i])
    tau = [None] * n
    f = (sp.Integer(0), sp.Integer(0))  # force of link i+1 on link i, seen from link i+1
    moment = sp.Integer(0)
    for i in reversed(range(n)):
        ex, ey = e[i]
        fi = (chain.m[i] * a_c[i][0] + f[0], chain.m[i] * a_c[i][1] + f[1])
        moment = (chain.I[i] * dw[i] + moment
                  + _cross((chain.lc[i] * ex, chain.lc[i] * ey), (chain.m[i] * a_c[i][0], chain.m[i] * a_c[i][1]))
                  + _cross((chain.l[i] * ex, chain.l[i] * ey), f))
        tau[i] = moment
        f = fi
    return sp.Matrix(tau)


def bias_torque(chain) -> sp.Matrix:
    """h(q, dq) = C dq + g by recursion (inverse dynamics at qdd = 0), N m."""
    return inverse_dynamics(chain, [sp.Integer(0)] * chain.n)
