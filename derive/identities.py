"""Symbolic proofs of the chapter's identities, by expansion to zero.

Each function returns the residual (a SymPy matrix or expression) whose
expansion must vanish identically; :func:`check_all` expands them and raises
:class:`IdentityError` naming the first one that does not. No ``simplify`` or
``trigsimp`` is used: with R reduced by the chain, every residual cancels term
by term, so the cost grows with the size of the expressions, not exponentially.
"""

from __future__ import annotations

import sympy as sp

from types import SimpleNamespace

from .lagrangian import SymbolicModel, model_from


class IdentityError(AssertionError):
    """An identity of the chapter does not hold for the derived model."""


def skew_residual(M: SymbolicModel) -> sp.Matrix:
    """S + S^T, which is zero: S is skew-symmetric as a matrix (docs/interpretation.md section 2)."""
    return M.S + M.S.T


def eq2_residual(M: SymbolicModel) -> sp.Matrix:
    """(2): S dq - 1/2 [Rdot dq - d/dq(dq^T R dq)^T]."""
    dq, q = M.chain.dq, M.chain.q
    quad = (dq.T * M.R * dq)[0]
    grad = sp.Matrix([quad]).jacobian(q).T
    return M.S * dq - (M.Rdot * dq - grad) / 2


def eq3_residual(M: SymbolicModel) -> sp.Expr:
    """(3): dq^T S dq."""
    dq = M.chain.dq
    return (dq.T * M.S * dq)[0]


def eq_lagrange_residual(M: SymbolicModel) -> sp.Matrix:
    """(1) against the Euler-Lagrange equations: with R qdd left out,

    d/dt(dT/ddq) - dT/dq + dU/dq - R qdd = Rdot dq - dT/dq + g must equal
    1/2 Rdot dq + S dq + g.
    """
    q, dq = M.chain.q, M.chain.dq
    dTdq = sp.Matrix([M.T]).jacobian(q).T
    lhs = M.Rdot * dq - dTdq + M.g
    return lhs - (M.Rdot * dq / 2 + M.S * dq + M.g)


def pid_symbols(n: int):
    """Symbols of the PID analysis: z, q_cmd, diagonal gains, alpha."""
    z = sp.Matrix(sp.symbols(f"z1:{n + 1}", real=True))
    q_cmd = sp.Matrix(sp.symbols(f"qc1:{n + 1}", real=True))
    K_P = sp.diag(*sp.symbols(f"KP1:{n + 1}", positive=True))
    K_I = sp.diag(*sp.symbols(f"KI1:{n + 1}", positive=True))
    K_D = sp.diag(*sp.symbols(f"KD1:{n + 1}", positive=True))
    alpha = sp.Symbol("alpha", positive=True)
    return z, q_cmd, K_P, K_I, K_D, alpha


def eq22_residual(n: int) -> sp.Expr:
    """(22): dS_c/dt - [e^T tau - e^T K_P e] for the PID (20), storage (21).

    With e = q_cmd - q (q_cmd constant), zd = e (19) and edot = -dq.
    """
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    dq = sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True))
    z, q_cmd, K_P, K_I, K_D, _ = pid_symbols(n)
    e = q_cmd - q
    tau = K_P * e + K_I * z - K_D * dq  # (20)
    Sc = (z.T * K_I * z)[0] / 2 + (e.T * K_D * e)[0] / 2  # (21)
    state, rate = list(z) + list(q), list(e) + list(dq)
    dSc = sum(sp.diff(Sc, s) * r for s, r in zip(state, rate))
    return dSc - ((e.T * tau)[0] - (e.T * K_P * e)[0])


def lyapunov_S27(M: SymbolicModel, z, q_cmd, K_P, K_I, K_D, alpha) -> sp.Expr:
    """The Lyapunov candidate (27)."""
    q, dq = M.chain.q, M.chain.dq
    e = q_cmd - q
    return (
        alpha * (z.T * K_I * z)[0] / 2
        + alpha * (e.T * K_D * e)[0] / 2
        + (z.T * K_I * e)[0]
        + (dq.T * M.R * dq)[0] / 2
        + M.U
        + (e.T * K_P * e)[0] / 2
        - alpha * (e.T * M.R * dq)[0]
    )


def lyapunov_dS28(M: SymbolicModel, z, q_cmd, K_P, K_I, K_D, alpha) -> sp.Expr:
    """The right-hand side of (28)."""
    q, dq = M.chain.q, M.chain.dq
    e = q_cmd - q
    return (
        -(e.T * (alpha * K_P - K_I) * e)[0]
        - (dq.T * (K_D - alpha * M.R) * dq)[0]
        + alpha * (e.T * (-M.Rdot / 2 + M.S) * dq)[0]
        + alpha * (e.T * M.g)[0]
    )


def eq28_residual(M: SymbolicModel) -> sp.Expr:
    """(28): dS/dt along the closed loop (23), minus the right-hand side of (28).

    dS/dt = dS/dz zd + dS/dq dq + dS/ddq qdd. Since dS/ddq = R (dq - alpha e)
    with R symmetric, dS/ddq qdd = (dq - alpha e)^T (R qdd), and (23) gives R qdd
    exactly: R qdd = K_P e + K_I z - K_D dq - 1/2 Rdot dq - S dq - g. No inverse
    of R is formed, so the identity is proven for the symbolic R.
    """
    n, q, dq = M.chain.n, M.chain.q, M.chain.dq
    z, q_cmd, K_P, K_I, K_D, alpha = pid_symbols(n)
    e = q_cmd - q
    S = lyapunov_S27(M, z, q_cmd, K_P, K_I, K_D, alpha)
    R_qdd = K_P * e + K_I * z - K_D * dq - M.Rdot * dq / 2 - M.S * dq - M.g  # (23)
    dS = sum(sp.diff(S, zi) * ei for zi, ei in zip(z, e))
    dS += sum(sp.diff(S, qi) * dqi for qi, dqi in zip(q, dq))
    dS += ((dq - alpha * e).T * R_qdd)[0]
    return dS - lyapunov_dS28(M, z, q_cmd, K_P, K_I, K_D, alpha)


def _is_zero(expr) -> bool:
    if isinstance(expr, sp.MatrixBase):
        return all(sp.expand(x) == 0 for x in expr)
    return sp.expand(expr) == 0


def rnea_residual(M: SymbolicModel) -> sp.Matrix:
    """(1) by recursive Newton-Euler (derive.rnea) minus (1) by the Lagrangian, for symbolic qdd.

    The recursion works with absolute link angles, so the residual is reduced by
    the chain (products of sin/cos to sums) before it is expanded.
    """
    chain = M.chain
    qdd = sp.Matrix(sp.symbols(f"qdd1:{chain.n + 1}", real=True))
    return (chain.inverse_dynamics(qdd) - M.R * qdd - M.h).applyfunc(chain.reduce)


CHECKS = {
    "S + S^T = 0 (skew-symmetry)": skew_residual,
    "(1) equals the Euler-Lagrange equations": eq_lagrange_residual,
    "(2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T]": eq2_residual,
    "(3) dq^T S dq = 0": eq3_residual,
    "(28) dS/dt along (23)": eq28_residual,
    "(1) by recursive Newton-Euler equals (1) by the Lagrangian": rnea_residual,
}


GENERIC_CHECKS = ("S + S^T = 0 (skew-symmetry)", "(1) equals the Euler-Lagrange equations",
                  "(2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T]", "(3) dq^T S dq = 0",
                  "(28) dS/dt along (23)")


def generic_model(n: int) -> SymbolicModel:
    """The model of (1)-(3) for an arbitrary symmetric R(q) and U(q) of n joints.

    R_ij = R_ji(q) and U(q) are undefined SymPy functions: what is proven for this
    model holds for every robot with n joints, planar or spatial.
    """
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    dq = sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True))
    R = sp.Matrix(n, n, lambda i, j: sp.Function(f"R{min(i, j) + 1}{max(i, j) + 1}")(*q))
    U = sp.Function("U")(*q)
    chain = SimpleNamespace(n=n, q=q, dq=dq, simplify=sp.expand, fk=lambda: sp.zeros(1, 1),
                            jacobian=lambda: sp.zeros(1, n))
    return model_from(chain, (dq.T * R * dq)[0] / 2, R, U)


def check_all_generic(n_max: int = 7) -> list[str]:
    """Prove skew-symmetry, Euler-Lagrange, (2), (3) and (28) for a symbolic symmetric
    R(q) and U(q) (:func:`generic_model`) of every n from 2 to n_max."""
    for n in range(2, n_max + 1):
        M = generic_model(n)
        for name in GENERIC_CHECKS:
            if not _is_zero(CHECKS[name](M)):
                raise IdentityError(f"generic n={n}: identity {name} does not hold")
    return [f"{name} (generic R(q), n = 2..{n_max})" for name in GENERIC_CHECKS]


def check_all(M: SymbolicModel) -> list[str]:
    """Prove every identity for model M; return their names, raise IdentityError if one fails."""
    proven = []
    for name, residual in CHECKS.items():
        if not _is_zero(residual(M)):
            raise IdentityError(f"n={M.chain.n}: identity {name} does not hold")
        proven.append(name)
    if not _is_zero(eq22_residual(M.chain.n)):
        raise IdentityError(f"n={M.chain.n}: identity (22) dS_c/dt does not hold")
    proven.append("(22) dS_c/dt = e^T tau - e^T K_P e")
    return proven
