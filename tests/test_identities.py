"""The symbolic proofs of ``make derive`` (derive/identities.py, derive/trigpoly.py).

The proofs are exact (polynomials over the rationals, no tolerance): a correct model
must pass every identity, and a model broken in one place must fail the identity
that speaks about that place, with IdentityError naming it.
"""

from __future__ import annotations

import dataclasses

import pytest
import sympy as sp

from nsctrl.derive import identities as I
from nsctrl.derive.chain import PlanarChain
from nsctrl.derive.lagrangian import derive, kinetic_energy_sum
from nsctrl.derive.trigpoly import TrigRing


@pytest.fixture(scope="module")
def planar3():
    return derive(PlanarChain(3))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_every_identity_is_proven_for_the_planar_arm(n):
    proven = I.check_all(derive(PlanarChain(n)))
    assert proven == [*I.CHECKS, "(22) dS_c/dt = e^T tau - e^T K_P e"]


def test_every_generic_identity_is_proven():
    assert len(I.check_all_generic(3)) == len(I.GENERIC_CHECKS)


def _broken(M, name, delta):
    """M with ``delta(M)`` added to its attribute ``name`` (a matrix)."""
    A = getattr(M, name).copy()
    for (i, j), d in delta(M).items():
        A[i, j] += d
    return dataclasses.replace(M, **{name: A})


# each perturbation and the first identity (in the order of CHECKS) that must fail for it
BROKEN = [
    ("S", lambda M: {(0, 0): sp.sin(M.chain.q[1]) * M.chain.dq[0]}, "skew-symmetry"),
    # skew, so S + S^T still vanishes, but S dq changes: the Euler-Lagrange equations fail
    ("S", lambda M: {(0, 1): M.chain.dq[2], (1, 0): -M.chain.dq[2]}, "Euler-Lagrange"),
    ("Rdot", lambda M: {(0, 1): M.chain.dq[2], (1, 0): M.chain.dq[2]}, "Euler-Lagrange"),
    ("R", lambda M: {(0, 0): M.chain.m[0] * sp.cos(M.chain.q[2])}, r"\(2\)"),
    ("g", lambda M: {(2, 0): sp.cos(sum(M.chain.q)) / 10**9}, r"\(28\)"),
    # a change of 1e-30 g0 in one entry of h: exact arithmetic sees it
    ("h", lambda M: {(1, 0): M.chain.g0 / 10**30}, "recursive Newton-Euler"),
]


@pytest.mark.parametrize("name, delta, fails", BROKEN)
def test_a_broken_planar_model_is_caught(planar3, name, delta, fails):
    with pytest.raises(I.IdentityError, match=rf"^n=3: identity .*{fails}.* does not hold$"):
        I.check_all(_broken(planar3, name, delta))


class _BrokenCRBA(PlanarChain):
    """The planar chain with its recursive R off by 1e-30 m_3 l_1 l_2 cos(q_3) in R_12 = R_21."""

    def inertia_matrix_crba(self):
        R = super().inertia_matrix_crba().copy()
        d = self.m[2] * self.l[0] * self.l[1] * sp.cos(self.q[2]) / 10**30
        R[0, 1] += d
        R[1, 0] += d
        return R


def test_a_broken_recursive_inertia_matrix_is_caught(planar3):
    """The R of the generated forward dynamics (composite rigid bodies, derive/rnea.py) must
    be the Lagrangian R: a change of 1e-30 in one entry pair fails that identity alone."""
    M = dataclasses.replace(planar3, chain=_BrokenCRBA(3))
    with pytest.raises(I.IdentityError, match=r"^n=3: identity R by composite rigid bodies .* does not hold$"):
        I.check_all(M)


def test_a_perturbation_that_is_zero_as_a_function_is_not_a_failure(planar3):
    """sin^2 + cos^2 - 1 of a joint angle added to S: the same function, every proof holds."""
    q, dq = planar3.chain.q, planar3.chain.dq
    zero = (sp.sin(q[1] + q[2]) ** 2 + sp.cos(q[1] + q[2]) ** 2 - 1) * dq[0]
    M = _broken(planar3, "S", lambda M: {(0, 1): zero, (1, 0): -zero})
    assert len(I.check_all(M)) == len(I.CHECKS) + 1


def test_a_broken_generic_model_is_caught():
    M = I.generic_model(3)
    q, dq = M.chain.q, M.chain.dq
    bad = _broken(M, "S", lambda M: {(0, 0): sp.Derivative(M.R[0, 1], q[2]) * dq[1]})
    with pytest.raises(I.IdentityError, match=r"^g: identity S \+ S\^T = 0 \(skew-symmetry\) does not hold$"):
        I.prove(I.generic_view(bad), I.GENERIC_CHECKS, "g")


def test_the_ring_zero_test_and_derivative_are_exact():
    q = list(sp.symbols("q1:4", real=True))
    x = sp.Symbol("x")
    ring = TrigRing(q, [x])
    z = lambda e: ring.is_zero(ring.convert(e))  # noqa: E731
    a = q[0] + 2 * q[1] - q[2]
    assert z(sp.sin(a) ** 2 + sp.cos(a) ** 2 - 1)
    assert z(sp.cos(2 * q[0]) - sp.cos(q[0]) ** 2 + sp.sin(q[0]) ** 2)
    assert z(sp.sin(q[0] - q[1]) - sp.sin(q[0]) * sp.cos(q[1]) + sp.cos(q[0]) * sp.sin(q[1]))
    assert not z(sp.cos(q[0] + q[1]) - sp.cos(q[0]) * sp.cos(q[1]))
    assert not z(sp.sin(q[0]) ** 2 - 1)
    assert not z(sp.Rational(1, 10**40) * x)
    e = q[0] ** 2 * sp.cos(a) * sp.sin(q[1]) ** 3 * x + sp.sin(q[2] - q[0]) * q[1]
    for s in (*q, x):
        assert ring.is_zero(ring.d(ring.convert(e), s) - ring.convert(sp.diff(e, s)))


@pytest.mark.parametrize("expr", ["cos(q1/2)", "exp(q1)", "sqrt(x)", "1/x", "y", "sin(q1 + x)"])
def test_the_ring_refuses_what_it_cannot_represent_exactly(expr):
    q = list(sp.symbols("q1:3", real=True))
    x = sp.Symbol("x")
    ring = TrigRing(q, [x])
    with pytest.raises(ValueError):
        ring.convert(sp.sympify(expr, locals={"q1": q[0], "x": x}))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_closed_form_kinetic_energy_is_the_reduced_sum(n):
    """PlanarChain.kinetic_energy gives the very expression the generic sum gives after
    expansion and reduction (generated/ depends on its form, not only on its value)."""
    chain = PlanarChain(n)
    T = chain.kinetic_energy()
    assert sp.srepr(T) == sp.srepr(kinetic_energy_sum(chain))
    R = derive(chain).R
    assert R == sp.hessian(T, chain.dq).applyfunc(sp.expand)
