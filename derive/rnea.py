"""Recursions of the planar chain (SymPy, unexpanded): Newton-Euler and composite bodies.

tau = R(q) qdd + h(q, dq) computed link by link in O(n) operations: velocities
and accelerations outwards from the base, forces and moments inwards from the
tip. The generated C uses this h (the function h and the forward dynamics) because it
costs a fraction of the expanded Lagrangian one; :mod:`derive.identities` proves that the
two are the same function (``(1) by recursion equals (1) by the Lagrangian``). The inertia
matrix R(q) of (1) by composite rigid bodies (:func:`inertia_matrix`) is the generated R
and what the forward dynamics solves with, in O(n^2) operations against the expanded
Lagrangian R's many trigonometric terms; it is proven equal to that R the same way
(``R by composite rigid bodies equals R by the Lagrangian``). The swap is
:func:`derive.pipeline.generated_form`, after the proofs.

Gravity enters as an upward acceleration g0 of the base. Vectors are 2-D in
the world frame; the planar cross product is a x b = a_x b_y - a_y b_x.
"""

from __future__ import annotations

import sympy as sp
from sympy.core.parameters import distribute

from .products import plus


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
        w.append(plus(chain.dq[i], w[-1] if w else 0))
        dw.append(plus(ddq[i], dw[-1] if dw else 0))
        ex, ey = e[i]
        # a point at distance r along the link: a + dw r e_perp - w^2 r e, with e_perp = (-ey, ex)
        def at(r):
            return (plus(-dw[i] * r * ey - w[i] ** 2 * r * ex, a[0]),
                    plus(dw[i] * r * ex - w[i] ** 2 * r * ey, a[1]))
        a_c.append(at(chain.lc[i]))
        a = at(chain.l[i])
    tau = [None] * n
    f = (sp.Integer(0), sp.Integer(0))  # force of link i+1 on link i, seen from link i+1
    moment = sp.Integer(0)
    for i in reversed(range(n)):
        ex, ey = e[i]
        fi = (plus(chain.m[i] * a_c[i][0], f[0]), plus(chain.m[i] * a_c[i][1], f[1]))
        moment = plus(chain.I[i] * dw[i]
                       + _cross((chain.lc[i] * ex, chain.lc[i] * ey), (chain.m[i] * a_c[i][0], chain.m[i] * a_c[i][1]))
                       + _cross((chain.l[i] * ex, chain.l[i] * ey), f), moment)
        tau[i] = moment
        f = fi
    return sp.Matrix(tau)


def bias_torque(chain) -> sp.Matrix:
    """h(q, dq) = C dq + g by recursion (inverse dynamics at qdd = 0), N m."""
    return inverse_dynamics(chain, [sp.Integer(0)] * chain.n)


def inertia_matrix(chain) -> sp.Matrix:
    """R(q) of (1) by composite rigid bodies, kg m^2.

    For the composite of links j..n (0-based j): mass M_j, first moment H_j about joint
    j's origin (world frame) and inertia D_j about that origin. From the tip inwards,
    with e_j the direction of link j::

        M_j = m_j + M_{j+1},   H_j = (m_j lc_j + M_{j+1} l_j) e_j + H_{j+1},
        D_j = I_j + m_j lc_j^2 + D_{j+1} + M_{j+1} l_j^2 + 2 l_j e_j . H_{j+1}

    and R_jj = D_j, R_ij = R_{i+1,j} + l_i e_i . H_j for i < j (the composite j..n
    turning about joint i: its points are l_i e_i + ... + l_{j-1} e_{j-1} further out).
    """
    with distribute(False):
        n = chain.n
        e = [(sp.cos(chain.theta(i)), sp.sin(chain.theta(i))) for i in range(n)]
        R = sp.zeros(n, n)
        M, H, D = sp.Integer(0), (sp.Integer(0), sp.Integer(0)), sp.Integer(0)
        for j in reversed(range(n)):
            ex, ey = e[j]
            l, lc, m = chain.l[j], chain.lc[j], chain.m[j]
            D = plus(chain.I[j] + m * lc ** 2 + M * l ** 2 + 2 * l * (ex * H[0] + ey * H[1]), D)
            k = m * lc + M * l
            H = (plus(k * ex, H[0]), plus(k * ey, H[1]))
            M = plus(m, M)
            R[j, j] = D
            for i in reversed(range(j)):
                R[i, j] = R[j, i] = plus(chain.l[i] * (e[i][0] * H[0] + e[i][1] * H[1]), R[i + 1, j])
        return R

