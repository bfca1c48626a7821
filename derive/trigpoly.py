"""Exact polynomial arithmetic for the planar arm's proofs (:mod:`derive.identities`).

Every entry of the planar model (R, S, Rdot, g, T, U, h; docs/interpretation.md
section 2) is a polynomial in the joint rates, the parameters and the sines and
cosines of integer combinations of the joint angles q. With the absolute angles
theta_k = q_1 + ... + q_k and C_k = cos(theta_k), S_k = sin(theta_k), each such
sine or cosine is a polynomial in (C_k, S_k) by the angle-addition formulas, so the
model maps into the polynomial ring QQ[q, C, S, ...]. Two functions of q are equal
for every q exactly when their images are equal modulo the relations
C_k^2 + S_k^2 = 1: these polynomials (one per k, in disjoint variables) form a
Groebner basis, so the remainder of dividing by them (S_k^2 -> 1 - C_k^2, what
:meth:`TrigRing.normal` computes) is zero exactly when the function is.

d/dq_i is the derivation d/dq_i (on the raw q_i, which appears polynomially in
(27)) + sum over k >= i of (C_k d/dS_k - S_k d/dC_k): theta_k depends on q_i for
k >= i. It maps the relations into themselves, so it is well defined on the
quotient. No SymPy expression is expanded: sums and products are those of
:class:`sympy.polys.rings.PolyElement` (dicts of exponent tuples).
"""

from __future__ import annotations

import sympy as sp
from sympy.core.function import AppliedUndef
from sympy.polys.domains import QQ
from sympy.polys.rings import ring as poly_ring


class TrigRing:
    """QQ[q, C, S, other symbols, jets] for a chain of n joints q (a list of SymPy symbols).

    ``others`` are the further symbols (rates, parameters, gains) as they appear in the
    SymPy expressions given to :meth:`convert`; each becomes a generator. ``functions``
    are undefined functions of q (the generic R_ij(q), U(q)): each f(q) and each first
    partial derivative df/dq_k is a generator (its jet), and d/dq_k maps f to df/dq_k.
    Distinct jets are algebraically independent for arbitrary functions, so a polynomial
    in them is zero for every f exactly when it is zero in the ring.
    """

    def __init__(self, q: list, others: list, functions: tuple = ()) -> None:
        self.n = n = len(q)
        cs = sp.symbols(f"C_1:{n + 1}"), sp.symbols(f"S_1:{n + 1}")
        jets = [f.diff(qk) for f in functions for qk in q]
        keys = [*q, *cs[0], *cs[1], *others, *functions, *jets]
        if len(set(keys)) != len(keys):
            raise ValueError("the symbols of a TrigRing must be distinct")
        self.ring, *elems = poly_ring([sp.Dummy(f"x{i}") for i in range(len(keys))], QQ)
        self.index = {s: i for i, s in enumerate(keys)}
        self.elem = dict(zip(keys, elems))
        self.q_idx = list(range(n))
        self.c_idx = list(range(n, 2 * n))
        self.s_idx = list(range(2 * n, 3 * n))
        first = 3 * n + len(others)  # f_a at first + a, df_a/dq_k at first + F + a n + k
        F = len(functions)
        self.f_idx = list(range(first, first + F))
        self.jet_idx = {(a, k): first + F + a * n + k for a in range(F) for k in range(n)}
        self.q = list(q)
        self._memo: dict = {}
        self._trig: dict = {}
        self._one_minus_c2: dict = {}

    # -- from SymPy -------------------------------------------------------------
    def convert(self, expr):
        """The ring element of a SymPy expression built from the ring's symbols, rationals,
        +, *, non-negative integer powers and sin/cos of integer combinations of q (any other
        form raises ValueError: nothing is approximated)."""
        memo = self._memo
        hit = memo.get(expr)
        if hit is not None:
            return hit
        if expr in self.elem:
            out = self.elem[expr]
        elif isinstance(expr, (sp.Symbol, AppliedUndef, sp.Derivative)):
            raise ValueError(f"{expr} is not a generator of the ring")
        elif isinstance(expr, sp.Rational):
            out = self.ring(QQ(int(expr.p), int(expr.q)))
        elif isinstance(expr, sp.Add):
            out = self.ring.zero
            for a in expr.args:
                out = out + self.convert(a)
        elif isinstance(expr, sp.Mul):
            out = self.ring.one
            for a in expr.args:
                out = out * self.convert(a)
        elif isinstance(expr, sp.Pow) and expr.exp.is_Integer and expr.exp >= 0:
            out = self.convert(expr.base) ** int(expr.exp)
        elif isinstance(expr, (sp.cos, sp.sin)):
            c, s = self.trig(self.angle(expr.args[0]))
            out = c if isinstance(expr, sp.cos) else s
        else:
            raise ValueError(f"cannot represent {type(expr).__name__} {expr} exactly in the ring")
        memo[expr] = out
        return out

    def angle(self, arg) -> tuple:
        """The integer coefficients b_k of arg = sum_k b_k theta_k (arg: integer combination of q)."""
        coeffs = sp.expand(arg).as_coefficients_dict()
        a = [0] * (self.n + 1)
        for sym, c in coeffs.items():
            if sym not in self.q or not c.is_Integer:
                raise ValueError(f"the angle {arg} is not an integer combination of q")
            a[self.q.index(sym)] = int(c)
        return tuple(a[k] - a[k + 1] for k in range(self.n))  # q_j = theta_j - theta_(j-1)

    def trig(self, b: tuple):
        """(cos, sin) of sum_k b_k theta_k as ring elements (angle addition, memoised)."""
        hit = self._trig.get(b)
        if hit is not None:
            return hit
        R = self.ring
        c, s = R.one, R.zero
        for k, bk in enumerate(b):
            ck, sk = R.gens[self.c_idx[k]], R.gens[self.s_idx[k]]
            if bk < 0:
                sk = -sk
            for _ in range(abs(bk)):
                c, s = c * ck - s * sk, s * ck + c * sk
        self._trig[b] = (c, s)
        return c, s

    # -- calculus and the zero test -----------------------------------------------
    def d(self, p, x: sp.Symbol):
        """dp/dx for x a generator; for x = q_i the chain rule through every theta_k, k >= i,
        and every function f(q) (to its jet df/dq_i)."""
        i = self.index[x]
        if i not in self.q_idx:
            return p.diff(self.ring.gens[i])
        pairs = [(self.c_idx[k], self.s_idx[k]) for k in range(i, self.n)]
        jets = [(fi, self.jet_idx[a, i]) for a, fi in enumerate(self.f_idx)]
        second = set(self.jet_idx.values())
        out: dict = {}
        for monom, coeff in p.items():
            if monom[i]:
                self._add(out, monom, ((i, -1),), coeff * monom[i])
            for fi, ji in jets:
                if monom[fi]:  # d f^a / dq_i = a f^(a-1) df/dq_i
                    self._add(out, monom, ((fi, -1), (ji, 1)), coeff * monom[fi])
            if second and any(monom[j] for j in second):
                raise ValueError("second derivatives of the functions are not in the ring")
            for ci, si in pairs:
                if monom[ci]:  # d C^a / dq = -a C^(a-1) S
                    self._add(out, monom, ((ci, -1), (si, 1)), -coeff * monom[ci])
                if monom[si]:  # d S^b / dq = b S^(b-1) C
                    self._add(out, monom, ((si, -1), (ci, 1)), coeff * monom[si])
        return self.ring.from_dict({m: c for m, c in out.items() if c})

    @staticmethod
    def _add(out: dict, monom: tuple, shifts, coeff) -> None:
        m = list(monom)
        for j, by in shifts:
            m[j] += by
        key = tuple(m)
        out[key] = out.get(key, 0) + coeff

    def normal(self, p):
        """The remainder of p modulo C_k^2 + S_k^2 - 1 (every S_k^2 -> 1 - C_k^2): unique, and
        zero exactly when p is zero as a function of q."""
        R = self.ring
        out = R.zero
        plain: dict = {}
        for monom, coeff in p.items():
            high = [(k, monom[si] // 2) for k, si in enumerate(self.s_idx) if monom[si] >= 2]
            if not high:
                plain[monom] = plain.get(monom, 0) + coeff
                continue
            m = list(monom)
            term = R.one
            for k, half in high:
                m[self.s_idx[k]] -= 2 * half
                term = term * self.one_minus_c2(k, half)
            out = out + term * R.from_dict({tuple(m): coeff})
        return out + R.from_dict({m: c for m, c in plain.items() if c})

    def one_minus_c2(self, k: int, power: int):
        """(1 - C_k^2)^power, memoised."""
        key = (k, power)
        if key not in self._one_minus_c2:
            ck = self.ring.gens[self.c_idx[k]]
            self._one_minus_c2[key] = (1 - ck ** 2) ** power
        return self._one_minus_c2[key]

    def is_zero(self, p) -> bool:
        """p = 0 for every q (and every value of the other symbols)."""
        return not self.normal(p)


__all__ = ["TrigRing"]
