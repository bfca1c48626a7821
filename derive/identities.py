"""Symbolic proofs of the chapter's identities, exact (never sampled).

Each ``*_residual`` function computes, from a :class:`View` of a model, the
residual that must vanish identically; :func:`check_all` and
:func:`check_all_generic` raise :class:`IdentityError` naming the first one that
does not. The residuals are computed in the exact polynomial ring of
:mod:`derive.trigpoly` (rational coefficients, nothing sampled or rounded):

* the planar arm (:func:`planar_view`): the sines and cosines of the absolute link
  angles are variables and the relations C_k^2 + S_k^2 = 1 are reduced by their
  Groebner basis, so a residual is zero there exactly when it is zero for every q
  and every parameter;
* the generic symmetric R(q) (:func:`generic_view`): the undefined functions R_ij(q),
  U(q) and their first partial derivatives are variables, so a residual zero there
  is zero for every robot of n joints.

Only (22), which involves no model, is expanded as a SymPy expression. No
``simplify`` or ``trigsimp`` is used.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Callable

import sympy as sp

from .lagrangian import SymbolicModel, model_from
from .trigpoly import TrigRing


class IdentityError(AssertionError):
    """An identity of the chapter does not hold for the derived model."""


@dataclass(frozen=True)
class View:
    """The objects of a model that the identities speak about, in one exact representation.

    ``R, S, Rdot`` are lists of rows, ``q, dq, g, h`` lists; ``q_sym`` the SymPy symbols
    q_i; ``d(e, x)`` is the partial derivative of e in the SymPy symbol x (a q_i or a z_i),
    the chain rule through every sine and cosine included; ``sym(x)`` represents a further
    SymPy symbol; ``is_zero(e)`` is the exact zero test; ``rnea(qdd)`` is the tau of (1)
    by recursive Newton-Euler for the symbols qdd and ``crba`` the rows of R by composite
    rigid bodies (None where there is none).
    """

    n: int
    q_sym: list
    q: list
    dq: list
    R: list
    S: list
    Rdot: list
    g: list
    T: object
    U: object
    h: list
    d: Callable
    sym: Callable
    is_zero: Callable
    half: object
    rnea: Callable | None = None
    crba: list | None = None


def _mv(A: list, v: list) -> list:
    return [sum((a * x for a, x in zip(row, v)), 0 * v[0]) for row in A]


def _dot(u: list, v: list):
    return sum((a * b for a, b in zip(u, v)), 0 * u[0])


def skew_residual(V: View) -> list:
    """S + S^T, which is zero: S is skew-symmetric as a matrix (docs/interpretation.md section 2)."""
    return [V.S[i][j] + V.S[j][i] for i in range(V.n) for j in range(i, V.n)]


def eq2_residual(V: View) -> list:
    """(2): S dq - 1/2 [Rdot dq - d/dq(dq^T R dq)^T]."""
    quad = _dot(V.dq, _mv(V.R, V.dq))
    grad = [V.d(quad, qs) for qs in V.q_sym]
    return [s - (r - gr) * V.half for s, r, gr in zip(_mv(V.S, V.dq), _mv(V.Rdot, V.dq), grad)]


def eq3_residual(V: View) -> list:
    """(3): dq^T S dq."""
    return [_dot(V.dq, _mv(V.S, V.dq))]


def eq_lagrange_residual(V: View) -> list:
    """(1) against the Euler-Lagrange equations: with R qdd left out,

    d/dt(dT/ddq) - dT/dq + dU/dq - R qdd = Rdot dq - dT/dq + g must equal
    1/2 Rdot dq + S dq + g.
    """
    Rdq, Sdq = _mv(V.Rdot, V.dq), _mv(V.S, V.dq)
    return [(r - V.d(V.T, qs) + gi) - (r * V.half + s + gi)
            for r, s, gi, qs in zip(Rdq, Sdq, V.g, V.q_sym)]


def pid_symbols(n: int):
    """Symbols of the PID analysis: z, q_cmd, the diagonals of K_P, K_I, K_D, alpha."""
    z = list(sp.symbols(f"z1:{n + 1}", real=True))
    q_cmd = list(sp.symbols(f"qc1:{n + 1}", real=True))
    K_P, K_I, K_D = (list(sp.symbols(f"{k}1:{n + 1}", positive=True)) for k in ("KP", "KI", "KD"))
    alpha = sp.Symbol("alpha", positive=True)
    return z, q_cmd, K_P, K_I, K_D, alpha


def _diag_quad(u: list, k: list, v: list):
    """u^T diag(k) v."""
    return sum((a * ki * b for a, ki, b in zip(u, k, v)), 0 * u[0])


def eq22_residual(n: int) -> sp.Expr:
    """(22): dS_c/dt - [e^T tau - e^T K_P e] for the PID (20), storage (21).

    With e = q_cmd - q (q_cmd constant), zd = e (19) and edot = -dq.
    """
    q = list(sp.symbols(f"q1:{n + 1}", real=True))
    dq = list(sp.symbols(f"dq1:{n + 1}", real=True))
    z, q_cmd, K_P, K_I, K_D, _ = pid_symbols(n)
    e = [qc - qi for qc, qi in zip(q_cmd, q)]
    tau = [kp * ei + ki * zi - kd * dqi for kp, ei, ki, zi, kd, dqi in zip(K_P, e, K_I, z, K_D, dq)]  # (20)
    Sc = _diag_quad(z, K_I, z) / 2 + _diag_quad(e, K_D, e) / 2  # (21)
    dSc = sum(sp.diff(Sc, s) * r for s, r in zip(z + q, e + dq))
    return dSc - (_dot(e, tau) - _diag_quad(e, K_P, e))


def lyapunov_S27(V: View, z, q_cmd, K_P, K_I, K_D, alpha):
    """The Lyapunov candidate (27) (gains: the diagonals)."""
    e = [qc - qi for qc, qi in zip(q_cmd, V.q)]
    return (alpha * _diag_quad(z, K_I, z) * V.half + alpha * _diag_quad(e, K_D, e) * V.half
            + _diag_quad(z, K_I, e) + _dot(V.dq, _mv(V.R, V.dq)) * V.half + V.U
            + _diag_quad(e, K_P, e) * V.half - alpha * _dot(e, _mv(V.R, V.dq)))


def lyapunov_dS28(V: View, z, q_cmd, K_P, K_I, K_D, alpha):
    """The right-hand side of (28)."""
    e = [qc - qi for qc, qi in zip(q_cmd, V.q)]
    mid = [[s - r * V.half for s, r in zip(srow, rrow)] for srow, rrow in zip(V.S, V.Rdot)]
    return (-_diag_quad(e, [alpha * kp - ki for kp, ki in zip(K_P, K_I)], e)
            - _diag_quad(V.dq, K_D, V.dq) + alpha * _dot(V.dq, _mv(V.R, V.dq))
            + alpha * _dot(e, _mv(mid, V.dq)) + alpha * _dot(e, V.g))


def eq28_residual(V: View) -> list:
    """(28): dS/dt along the closed loop (23), minus the right-hand side of (28).

    dS/dt = dS/dz zd + dS/dq dq + dS/ddq qdd. Since dS/ddq = R (dq - alpha e)
    with R symmetric, dS/ddq qdd = (dq - alpha e)^T (R qdd), and (23) gives R qdd
    exactly: R qdd = K_P e + K_I z - K_D dq - 1/2 Rdot dq - S dq - g. No inverse
    of R is formed, so the identity is proven for the symbolic R.
    """
    z_s, qc_s, kp_s, ki_s, kd_s, alpha_s = pid_symbols(V.n)
    z, q_cmd, K_P, K_I, K_D = ([V.sym(s) for s in syms] for syms in (z_s, qc_s, kp_s, ki_s, kd_s))
    alpha = V.sym(alpha_s)
    e = [qc - qi for qc, qi in zip(q_cmd, V.q)]
    S = lyapunov_S27(V, z, q_cmd, K_P, K_I, K_D, alpha)
    Rdq, Sdq = _mv(V.Rdot, V.dq), _mv(V.S, V.dq)
    R_qdd = [kp * ei + ki * zi - kd * dqi - r * V.half - s - gi  # (23)
             for kp, ei, ki, zi, kd, dqi, r, s, gi in zip(K_P, e, K_I, z, K_D, V.dq, Rdq, Sdq, V.g)]
    dS = sum((V.d(S, zs) * ei for zs, ei in zip(z_s, e)), 0 * S)
    dS += sum((V.d(S, qs) * dqi for qs, dqi in zip(V.q_sym, V.dq)), 0 * S)
    dS += _dot([dqi - alpha * ei for dqi, ei in zip(V.dq, e)], R_qdd)
    return [dS - lyapunov_dS28(V, z, q_cmd, K_P, K_I, K_D, alpha)]


def rnea_residual(V: View) -> list:
    """(1) by recursive Newton-Euler (derive.rnea) minus (1) by the Lagrangian, for symbolic qdd."""
    qdd_s = list(sp.symbols(f"qdd1:{V.n + 1}", real=True))
    qdd = [V.sym(s) for s in qdd_s]
    return [t - rq - h for t, rq, h in zip(V.rnea(qdd_s), _mv(V.R, qdd), V.h)]


def crba_residual(V: View) -> list:
    """R by composite rigid bodies (derive.rnea.inertia_matrix) minus the Lagrangian R, entrywise."""
    return [a - b for ra, rb in zip(V.crba, V.R) for a, b in zip(ra, rb)]


CHECKS = {
    "S + S^T = 0 (skew-symmetry)": skew_residual,
    "(1) equals the Euler-Lagrange equations": eq_lagrange_residual,
    "(2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T]": eq2_residual,
    "(3) dq^T S dq = 0": eq3_residual,
    "(28) dS/dt along (23)": eq28_residual,
    "(1) by recursive Newton-Euler equals (1) by the Lagrangian": rnea_residual,
    "R by composite rigid bodies equals R by the Lagrangian": crba_residual,
}


GENERIC_CHECKS = ("S + S^T = 0 (skew-symmetry)", "(1) equals the Euler-Lagrange equations",
                  "(2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T]", "(3) dq^T S dq = 0",
                  "(28) dS/dt along (23)")


def _rows(A) -> list:
    return [list(A.row(i)) for i in range(A.rows)]


def ring_view(M: SymbolicModel, params=(), functions=()) -> View:
    """The model M in the exact ring of :class:`derive.trigpoly.TrigRing`: its symbols q, dq,
    ``params``, the symbols of (23)-(28) and of qdd; ``functions`` the undefined functions of q
    (with their first derivatives). Every entry is converted exactly or the conversion fails."""
    chain = M.chain
    z, q_cmd, K_P, K_I, K_D, alpha = pid_symbols(chain.n)
    qdd = list(sp.symbols(f"qdd1:{chain.n + 1}", real=True))
    others = [*chain.dq, *params, *qdd, *z, *q_cmd, *K_P, *K_I, *K_D, alpha]
    ring = TrigRing(list(chain.q), others, tuple(functions))
    conv = ring.convert

    def mat(A):
        return [[conv(x) for x in row] for row in _rows(A)]

    rnea = None
    if hasattr(chain, "inverse_dynamics"):
        def rnea(qdd_s):
            return [conv(t) for t in chain.inverse_dynamics(qdd_s)]

    crba = mat(chain.inertia_matrix_crba()) if hasattr(chain, "inertia_matrix_crba") else None
    return View(chain.n, list(chain.q), [conv(x) for x in chain.q], [conv(x) for x in chain.dq],
                mat(M.R), mat(M.S), mat(M.Rdot), [conv(x) for x in M.g], conv(M.T), conv(M.U),
                [conv(x) for x in M.h], ring.d, conv, ring.is_zero, ring.ring.one / 2, rnea, crba)


def planar_view(M: SymbolicModel) -> View:
    """The planar model M in the ring (sines and cosines of the link angles as variables)."""
    return ring_view(M, M.chain.params)


def generic_view(M: SymbolicModel) -> View:
    """The generic model (:func:`generic_model`) in the ring: its R_ij(q) and U(q) and their
    first partial derivatives as variables."""
    n = M.chain.n
    functions = [M.R[i, j] for i in range(n) for j in range(i, n)] + [M.U]
    return ring_view(M, (), functions)


def generic_model(n: int) -> SymbolicModel:
    """The model of (1)-(3) for an arbitrary symmetric R(q) and U(q) of n joints.

    R_ij = R_ji(q) and U(q) are undefined SymPy functions: what is proven for this
    model holds for every robot with n joints, planar or spatial.
    """
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    dq = sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True))
    R = sp.Matrix(n, n, lambda i, j: sp.Function(f"R{min(i, j) + 1}{max(i, j) + 1}")(*q))
    U = sp.Function("U")(*q)
    chain = SimpleNamespace(n=n, q=q, dq=dq, simplify=lambda e: e, fk=lambda: sp.zeros(1, 1),
                            jacobian=lambda: sp.zeros(1, n))
    return model_from(chain, (dq.T * R * dq)[0] / 2, R, U)


def prove(V: View, names, label: str) -> list[str]:
    """Prove the identities ``names`` (keys of CHECKS) for the view V; raise IdentityError."""
    for name in names:
        if not all(V.is_zero(r) for r in CHECKS[name](V)):
            raise IdentityError(f"{label}: identity {name} does not hold")
    return list(names)


def check_all_generic(n_max: int = 7) -> list[str]:
    """Prove skew-symmetry, Euler-Lagrange, (2), (3) and (28) for a symbolic symmetric
    R(q) and U(q) (:func:`generic_model`) of every n from 2 to n_max."""
    for n in range(2, n_max + 1):
        prove(generic_view(generic_model(n)), GENERIC_CHECKS, f"generic n={n}")
    return [f"{name} (generic R(q), n = 2..{n_max})" for name in GENERIC_CHECKS]


def check_all(M: SymbolicModel) -> list[str]:
    """Prove every identity for the planar model M, and (22); return their names, raise
    IdentityError if one fails."""
    proven = prove(planar_view(M), CHECKS, f"n={M.chain.n}")
    if sp.expand(eq22_residual(M.chain.n)) != 0:
        raise IdentityError(f"n={M.chain.n}: identity (22) dS_c/dt does not hold")
    return proven + ["(22) dS_c/dt = e^T tau - e^T K_P e"]
