"""Small numerical building blocks on CasADi SX, shared by the model and the controllers.

Polynomials by Horner's rule, a symbolic LDL^T solve (no square roots), and the
named-block layouts of the generated vectors.
"""

from __future__ import annotations

import casadi as ca


def horner(z, coeffs):
    """coeffs[0] + z coeffs[1] + z^2 coeffs[2] + ..., by Horner's rule."""
    out = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        out = c + z * out
    return out


def reciprocal(d):
    """1/d as a node whose products stay products.

    CasADi rewrites ``x * (1/d)`` into ``x / d``, one division per use, and a division
    costs several multiplications. ``0.5 / (0.5 d)`` is the same number (scaling by a
    power of two is exact, barring underflow), which CasADi leaves as it is.
    """
    return 0.5 / (0.5 * d)


def ldl_factor(A, products: bool = False):
    """Symbolic LDL^T factorisation of a symmetric positive definite A: (L, 1/D).

    No square roots (unlike Cholesky); the divisions are by the n pivots D only. With
    ``products``, 1/D is a :func:`reciprocal`: n divisions in all, every other use of 1/D
    (here and in :func:`ldl_apply`, :func:`ldl_inverse`) a multiplication; without it,
    CasADi divides by D at each use.
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    d, inv_d = [None] * n, [None] * n
    for j in range(n):
        d[j] = A[j, j] - sum((L[j][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
        inv_d[j] = reciprocal(d[j]) if products else 1 / d[j]
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))) * inv_d[j]
    return L, inv_d


def ldl_apply(factor, b):
    """x = A^-1 b from :func:`ldl_factor` of A (b a column)."""
    L, inv_d = factor
    n = len(inv_d)
    y = [None] * n
    for i in range(n):
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = y[i] * inv_d[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
    return ca.vertcat(*x)


def ldl_inverse(factor):
    """A^-1 = L^-T D^-1 L^-1 from :func:`ldl_factor` of A, as nested lists (symmetric).

    W = L^-1 (unit lower triangular) column by column, W[i][j] = -(L[i][j] + sum_k L[i][k]
    W[k][j]), then (A^-1)[i][j] = sum_{k >= max(i, j)} W[k][i] (1/D[k]) W[k][j]: each
    entry a short sum of independent products, no chain of dependent divisions.
    """
    L, inv_d = factor
    n = len(inv_d)
    W = [[ca.SX(1) if i == j else None for j in range(n)] for i in range(n)]
    for j in range(n):
        for i in range(j + 1, n):
            W[i][j] = -(L[i][j] + sum((L[i][k] * W[k][j] for k in range(j + 1, i)), ca.SX(0)))
    inv = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            inv[i][j] = inv[j][i] = sum((W[k][i] * inv_d[k] * W[k][j] for k in range(j, n)),
                                        ca.SX(0))
    return inv


def ldl_solve(A, b):
    """Solve A x = b for symmetric positive definite A by a symbolic LDL^T factorisation.

    Shaped for a short dependency chain (the forward dynamics, solved four times an RK4
    step): the n pivots are the only divisions (:func:`reciprocal`), the products
    L_ik d_k are kept (u_ik, the entries before the division by the pivot) so that a
    term of the update costs one multiplication, and every sum adds its most recently
    computed term last, so the work that does not wait for it is done before it.
    """
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    u = [[None] * n for _ in range(n)]  # u[i][k] = L[i][k] d[k]
    inv_d = [None] * n
    for j in range(n):
        d = A[j, j] - sum((L[j][k] * u[j][k] for k in range(j)), ca.SX(0))
        inv_d[j] = reciprocal(d)
        for i in range(j + 1, n):
            u[i][j] = A[i, j] - sum((L[i][k] * u[j][k] for k in range(j)), ca.SX(0))
            L[i][j] = u[i][j] * inv_d[j]
    y = [None] * n
    for i in range(n):
        y[i] = b[i] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = y[i] * inv_d[i] - sum((L[k][i] * x[k] for k in reversed(range(i + 1, n))), ca.SX(0))
    return ca.vertcat(*x)


def parametric_split(name: str, p, inputs, expr):
    """(k(p), stage(*inputs, k)): the subexpressions of ``expr`` in the parameters p alone
    (for the forward dynamics: composite inertias, first moments, ...) as a vector k, and
    the rest of ``expr`` taking k as a further input (:func:`casadi.extract_parametric`).
    Composed, they are the same operations as ``expr``, so a step that computes k once
    and calls the stage four times gives the result of four whole evaluations bit for bit.
    """
    ex, syms, par = ca.extract_parametric(expr, p)
    k = ca.vertcat(*syms)
    pre = ca.Function(f"{name}_param", [p], ca.cse([ca.vertcat(*par)]))
    return pre, ca.Function(f"{name}_stage", [*inputs, k], ca.cse([ex]))


def split(v, layout):
    """Split an SX vector into named blocks by a layout."""
    out, k = {}, 0
    for name, size in layout:
        out[name] = v[k:k + size]
        k += size
    return out


def layout_size(layout) -> int:
    return sum(size for _, size in layout)
