"""Lagrangian dynamics of a serial chain (chapter section 2.1), symbolic.

Works on any chain object with the attributes of :class:`derive.chain.PlanarChain`
or :class:`derive.spatial.SpatialChain` (``n, n_bodies, q, dq, com_position,
angular_velocity_jacobian, inertia, mass, gravity, fk, jacobian, reduce,
simplify``); nothing here is planar. A chain's ``simplify`` is applied to every
entry: the planar chain expands (the generated C is written from the expanded entries),
the spatial chain keeps DAGs (docs/spatial.md).

Units: R kg m^2, S and Rdot kg m^2/s, g and tau N m, U J, f m, J m/rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .products import matmul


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


def dag_diff(e: sp.Expr, x: sp.Symbol, memo: dict) -> sp.Expr:
    """de/dx with every shared subexpression differentiated once (``memo``: subexpression ->
    its derivative, one dict per x).

    The same expression as ``e.diff(x)`` (SymPy's sum, product and power rules, its own
    ``diff`` for everything else), but in time linear in the size of the DAG: ``diff``
    walks an expression as a tree (``free_symbols`` and ``replace`` at every level), which
    for the recursions of a chain with general rotations grows exponentially with n.
    """
    d = memo.get(e)
    if d is not None:
        return d
    if isinstance(e, sp.Add):
        d = sp.Add(*[dag_diff(a, x, memo) for a in e.args])
    elif isinstance(e, sp.Mul):
        terms = []
        for i, a in enumerate(e.args):
            da = dag_diff(a, x, memo)
            if da != 0:
                terms.append(sp.Mul(*e.args[:i], da, *e.args[i + 1:]))
        d = sp.Add(*terms)
    elif isinstance(e, sp.Pow):
        db, de = dag_diff(e.base, x, memo), dag_diff(e.exp, x, memo)
        d = e * (de * sp.log(e.base) + db * e.exp / e.base)
    else:
        d = e.diff(x)
    memo[e] = d
    return d


def diff_matrix(M: sp.Matrix, x: sp.Symbol) -> sp.Matrix:
    """dM/dx entry by entry with :func:`dag_diff` (one memo for the whole matrix)."""
    memo: dict = {}
    return M.applyfunc(lambda e: dag_diff(e, x, memo))


def jacobian(f: sp.Matrix, q: sp.Matrix) -> sp.Matrix:
    """``f.jacobian(q)`` (entries df_i/dq_j) with :func:`dag_diff` (one memo per q_j)."""
    memos = [{} for _ in q]
    return sp.Matrix(len(f), len(q), lambda i, j: dag_diff(f[i], q[j], memos[j]))


def time_derivative(M: sp.Matrix, q: sp.Matrix, dq: sp.Matrix, simplify=sp.expand) -> sp.Matrix:
    """d/dt of a matrix function of q alone: sum_i dM/dq_i dq_i."""
    out = sp.zeros(*M.shape)
    for qi, dqi in zip(q, dq):
        out += diff_matrix(M, qi) * dqi
    return out.applyfunc(simplify)


def kinetic_energy(chain) -> sp.Expr:
    """T = sum_i 1/2 m_i |Jv_i dq|^2 + 1/2 (Jw_i dq)^T I_i (Jw_i dq), J.

    A chain that has this sum in closed form (``chain.kinetic_energy()``, the planar arm)
    supplies it; otherwise it is summed here and reduced by the chain.
    """
    if hasattr(chain, "kinetic_energy"):
        return chain.kinetic_energy()
    return kinetic_energy_sum(chain)


def kinetic_energy_sum(chain) -> sp.Expr:
    """The sum of :func:`kinetic_energy` over the bodies of any chain, reduced by the chain, J."""
    q, dq = chain.q, chain.dq
    T = sp.Integer(0)
    for i in range(chain.n_bodies):
        v = matmul(jacobian(chain.com_position(i), q), dq)
        w = matmul(chain.angular_velocity_jacobian(i), dq)
        T += chain.mass(i) * matmul(v.T, v)[0] / 2 + matmul(w.T, chain.inertia(i), w)[0] / 2
    return chain.reduce(T)


def potential_energy(chain) -> sp.Expr:
    """U = -sum_i m_i gravity . p_c,i, J (zero when every centre of mass is at height 0)."""
    U = sp.Integer(0)
    for i in range(chain.n_bodies):
        U -= chain.mass(i) * matmul(chain.gravity.T, chain.com_position(i))[0]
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


def model_from(chain, T, R, U, h=None, velocity_terms=True) -> SymbolicModel:
    """The model of (1)-(8) from a kinetic energy T, its R and the potential U.

    g = dU/dq, C from the Christoffel symbols of R, S = C - Rdot/2; h defaults to
    C dq + g (a recursion may supply its own, proven equal in ``make derive``).
    ``velocity_terms=False`` (a URDF chain with its recursive h): C, Rdot, S and Jdot are
    left None, formed by CasADi's derivatives instead (:meth:`derive.codegen.Generator.velocity_terms`).
    """
    q, dq, s = chain.q, chain.dq, chain.simplify
    g = sp.Matrix([[dag_diff(U, qi, {}) for qi in q]]).T.applyfunc(s)  # = (dU/dq)^T
    f = chain.fk().applyfunc(s)
    J = chain.jacobian().applyfunc(s)
    if not velocity_terms:
        return SymbolicModel(chain, T, R, U, g, None, None, None, f, J, None, h)
    dR = [diff_matrix(R, qi) for qi in q]  # dR/dq_i, shared by C and Rdot
    C = christoffel(dR, dq, s)
    Rdot = sum((d * dqi for d, dqi in zip(dR, dq)), sp.zeros(*R.shape)).applyfunc(s)
    S = (C - Rdot / 2).applyfunc(s)
    Jdot = time_derivative(J, q, dq, s)
    if h is None:
        h = (C * dq + g).applyfunc(s)
    return SymbolicModel(chain, T, R, U, g, C, Rdot, S, f, J, Jdot, h)


def derive(chain) -> SymbolicModel:
    """Derive R, U, g, C, Rdot, S, f, J, Jdot of a chain from its Lagrangian:
    R is the Hessian of the kinetic energy in dq."""
    T = kinetic_energy(chain)
    grad = jacobian(sp.Matrix([T]), chain.dq)  # dT/ddq (1 x n), then its Jacobian: the Hessian
    R = jacobian(grad.T, chain.dq).applyfunc(chain.simplify)
    return model_from(chain, T, R, potential_energy(chain))
