"""Products of SymPy matrices whose entries are finite: SymPy's result, without its
infinity checks.

SymPy 1.14 multiplies matrices of general expressions (its ``EXRAW`` domain,
``sympy.polys.matrices.sdm.sdm_matmul_exraw``) term by term like any sparse product,
but first asks of every entry whether ``0 * entry`` is 0, i.e. whether the entry may
be infinite, so that ``0 * oo`` gives ``nan``. For the chains' expressions (sums and
products of parameters, joint positions and velocities, their sines and cosines:
finite everywhere) the answer is always yes, and asking it runs SymPy's assumption
system over every new node of the DAG: measured on a random 7-joint URDF chain, 26 of
the 32 s of the first use's derivation (docs/performance.md).

:func:`matmul` forms the same sums in the same order (for each row i and column j, the
products ``A[i, k] * B[k, j]`` of the nonzero entries, k ascending, added by one
``Add``), so its result is the very expression SymPy's ``A * B`` gives for finite
entries; it does not decide finiteness and must not be used where an entry may be
infinite. :func:`times` does the same for one product of two expressions.

:func:`plus` adds the next term of a recursion to its running sum as one addition:
SymPy's ``a + b`` merges the terms of the sum b into a new, longer sum, so a recursion
over n bodies would add its first terms again at every step (O(n^2) additions where
it needs n); the value is the same.
"""

from __future__ import annotations

import sympy as sp


def _product(A: sp.MatrixBase, B: sp.MatrixBase) -> sp.Matrix:
    if A.cols != B.rows:
        raise sp.ShapeError(f"matrix size mismatch: {A.shape} * {B.shape}")
    o, inner = B.cols, A.cols
    a, b = list(A), list(B)  # row-major entries
    rows_b = [[(j, b[k * o + j]) for j in range(o) if b[k * o + j]] for k in range(inner)]
    out = []
    for i in range(A.rows):
        terms: list[list] = [[] for _ in range(o)]
        for k in range(inner):
            aik = a[i * inner + k]
            if aik:
                for j, bkj in rows_b[k]:
                    terms[j].append(aik * bkj)
        out.append([sp.Add(*t) if t else sp.S.Zero for t in terms])
    return sp.Matrix(A.rows, o, [e for row in out for e in row])


def times(x: sp.Expr, y: sp.Expr) -> sp.Expr:
    """``x * y`` of finite expressions, without SymPy's question whether the other factor may
    be infinite when one is the exact 0 (the result is then 0, as SymPy's)."""
    return sp.S.Zero if x is sp.S.Zero or y is sp.S.Zero else x * y


def plus(a: sp.Expr, b: sp.Expr) -> sp.Expr:
    """``a + b`` as one addition of the two, b's sum kept as it is (an unevaluated Add);
    a alone if b is the exact 0, b alone if a is."""
    if b is sp.S.Zero or b == 0:
        return a
    if a is sp.S.Zero or a == 0:
        return b
    return sp.Add(a, b, evaluate=False)


def mplus(A: sp.MatrixBase, B: sp.MatrixBase) -> sp.Matrix:
    """A + B entrywise by :func:`plus` (B the running sum)."""
    if A.shape != B.shape:
        raise sp.ShapeError(f"matrix size mismatch: {A.shape} + {B.shape}")
    return sp.Matrix(A.rows, A.cols, [plus(a, b) for a, b in zip(A, B)])


def matmul(*factors: sp.MatrixBase) -> sp.Matrix:
    """The product ``factors[0] * factors[1] * ...`` (left to right) of matrices with finite
    entries, the same expression as SymPy's (module docstring).

    Raises sympy.ShapeError if two consecutive factors do not conform.
    """
    out = factors[0]
    for f in factors[1:]:
        out = _product(out, f)
    return out


__all__ = ["matmul", "mplus", "plus", "times"]
