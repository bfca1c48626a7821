"""Lagrangian dynamics of a serial chain (chapter section 2.1), symbolic.

Works on any chain object with the attributes of :class:`derive.chain.PlanarChain`
or :class:`derive.spatial.SpatialChain` (``n, n_bodies, q, dq, com_position,
angular_velocity_jacobian, inertia, mass, gravity, fk, jacobian, reduce,
simplify``); nothing here is planar. A chain's ``simplify`` is applied to every
entry: the planar chain expands (its identities are proven by expansion to zero),
the spatial chain keeps DAGs (docs/spatial.md).

Units: R kg m^2, S and Rdot kg m^2/s, g and tau N m, U J, f m, J m/rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class SymbolicModel:
    """The objects of (1)-(8) for one chain, as SymPy matrices.

    Attributes
    ----------
    R : inertia matrix, the Hessian of the kinetic energy in dq (1).
    U : potential energy; g = dU/dq.
    C : Christoffel matrix, C dq = Rdot dq - 1/2 d/dq(dq^T R dq)^T.
    Rdot : dR/dt = sum_i dR/dq_i dq_i.
    S : C - Rdot/2, the skew-symmetric matrix of (1)-(3).
    f, J, Jdot : forward kinematics, J (6), its time derivative (5).
    h : C dq + g, so that (1) reads R qdd + h = tau.
    """

    chain: object
    T: sp.Expr
    R: sp.Matrix
    U: sp.Expr
    g: sp.Matrix
    C: sp.Matrix
    Rdot: sp.Matrix
    S: sp.Matrix
    f: sp.Matrix
    J: sp.Matrix
    Jdot: sp.Matrix
    h: sp.Matrix


def time_derivative(M: sp.Matrix, q: sp.Matrix, dq: sp.Matrix, simplify=sp.expand) -> sp.Matrix:
    """d/dt of a matrix function of q alone: sum_i dM/dq_i dq_i."""
    out = sp.zeros(*M.shape)
    for qi, dqi in zip(q, dq):
        out += M.diff(qi) * dqi
    return out.applyfunc(simplify)


def kinetic_energy(chain) -> sp.Expr:
    """T = sum_i 1/2 m_i |Jv_i dq|^2 + 1/2 (Jw_i dq)^T I_i (Jw_i dq), J."""
    q, dq = chain.q, chain.dq
    T = sp.Integer(0)
    for i in range(chain.n_bodies):
        v = chain.com_position(i).jacobian(q) * dq
        w = chain.angular_velocity_jacobian(i) * dq
        T += chain.mass(i) * (v.T * v)[0] / 2 + (w.T * chain.inertia(i) * w)[0] / 2
    return chain.reduce(T)


def potential_energy(chain) -> sp.Expr:
    """U = -sum_i m_i gravity . p_c,i, J (zero when every centre of mass is at height 0)."""
    U = sp.Integer(0)
    for i in range(chain.n_bodies):
        U -= chain.mass(i) * (chain.gravity.T * chain.com_position(i))[0]
    return chain.simplify(U)


def christoffel(dR: list, dq: sp.Matrix, simplify=sp.expand) -> sp.Matrix:
    """C with C_kj = sum_i 1/2 (dR_kj/dq_i + dR_ki/dq_j - dR_ij/dq_k) dq_i (Christoffel
    symbols), from the partial derivatives dR[i] = dR/dq_i."""
    n = dR[0].shape[0]
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = simplify(sum(
                (dR[i][k, j] + dR[j][k, i] - dR[k][i, j]) * dq[i] / 2 for i in range(n)))
    return C


def model_from(chain, T, R, U, h=None) -> SymbolicModel:
    """The model of (1)-(8) from a kinetic energy T, its R and the potential U.

    g = dU/dq, C from the Christoffel symbols of R, S = C - Rdot/2; h defaults to
    C dq + g (a recursion may supply its own, proven equal in ``make derive``).
    """
    q, dq, s = chain.q, chain.dq, chain.simplify
    g = sp.Matrix([U]).jacobian(q).T.applyfunc(s)
    dR = [R.diff(qi) for qi in q]  # dR/dq_i, shared by C and Rdot
    C = christoffel(dR, dq, s)
    Rdot = sum((d * dqi for d, dqi in zip(dR, dq)), sp.zeros(*R.shape)).applyfunc(s)
    S = (C - Rdot / 2).applyfunc(s)
    f = chain.fk().applyfunc(s)
    J = chain.jacobian().applyfunc(s)
    Jdot = time_derivative(J, q, dq, s)
    if h is None:
        h = (C * dq + g).applyfunc(s)
    return SymbolicModel(chain, T, R, U, g, C, Rdot, S, f, J, Jdot, h)


def derive(chain) -> SymbolicModel:
    """Derive R, U, g, C, Rdot, S, f, J, Jdot of a chain from its Lagrangian:
    R is the Hessian of the kinetic energy in dq."""
    T = kinetic_energy(chain)
    R = sp.hessian(T, chain.dq).applyfunc(chain.simplify)
    return model_from(chain, T, R, potential_energy(chain))
