"""derive/products.py: SymPy's matrix products without its infinity checks give SymPy's
very expressions (structurally equal, so the generated C is the same)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from nsctrl.derive.products import matmul, times


def random_matrix(rng, rows, cols, symbols):
    """Entries: exact 0 (a third of them), +-1, floats, and sums and products of the symbols,
    their sines and cosines (the shapes of the chains' expressions)."""
    def entry():
        kind = rng.integers(6)
        a, b = (symbols[k] for k in rng.integers(len(symbols), size=2))
        return [sp.Integer(0), sp.Integer(0), sp.Integer(int(rng.choice([-1, 1]))),
                sp.Float(repr(float(rng.normal())), 17), a * sp.cos(b) + sp.Float(0.25) * a,
                sp.sin(a) * b - a][kind]
    return sp.Matrix(rows, cols, lambda i, j: entry())


@pytest.mark.parametrize("seed", range(6))
def test_matmul_is_sympys_product(seed):
    rng = np.random.default_rng(seed)
    x = sp.symbols("x0:4", real=True)
    A, B, C = (random_matrix(rng, *shape, x) for shape in ((3, 4), (4, 3), (3, 1)))
    assert matmul(A, B) == A * B
    assert matmul(A, B, C) == A * B * C
    assert matmul(C.T, B.T, A.T) == C.T * B.T * A.T
    # srepr: the same tree (argument order, coefficients), not only equal values
    assert sp.srepr(matmul(A, B, C)) == sp.srepr(A * B * C)


def test_matmul_rejects_nonconforming_factors():
    with pytest.raises(sp.ShapeError, match=r"matrix size mismatch: \(2, 3\) \* \(2, 3\)"):
        matmul(sp.zeros(2, 3), sp.zeros(2, 3))


def test_times_is_sympys_product():
    a, b = sp.symbols("a b", real=True)
    e = sp.sin(a) * b + a
    assert times(sp.Integer(0), e) is sp.S.Zero and times(e, sp.Integer(0)) is sp.S.Zero
    assert times(e, b) == e * b and times(sp.Float(0.5), e) == sp.Float(0.5) * e
