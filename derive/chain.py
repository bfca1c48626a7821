"""Kinematics of a serial chain, symbolic (SymPy).

A chain supplies what the Lagrangian machinery (:mod:`derive.lagrangian`) needs
and nothing about dynamics: joint symbols, physical parameter symbols, each
link's centre-of-mass position and angular-velocity Jacobian in the world
frame, its world-frame inertia, the gravity vector and the forward kinematics
f(q) of the end effector (6). A spatial chain (DH or URDF) is a second class
with the same attributes; the Lagrangian code does not change.

Units: lengths m, masses kg, inertias kg m^2, angles rad, gravity m/s^2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp
from sympy.simplify.fu import TR8

from nsctrl.spec.ident import planar_structure
from nsctrl.spec.planar import MAX_JOINTS as N_MAX, MIN_JOINTS as N_MIN

from .rnea import inertia_matrix, inverse_dynamics



@dataclass(frozen=True)
class PlanarChain:
    """Planar n-link revolute arm, all axes parallel to z (docs/interpretation.md section 1).

    ``q_i`` is the angle of link i relative to link i-1 (``q_1`` from the x
    axis); ``theta_i = q_1 + ... + q_i`` is the absolute angle of link i.
    Gravity acts along -y with magnitude ``g0``.

    Parameter vector layout (the order of :attr:`params`):
    ``l_1..l_n, lc_1..lc_n, m_1..m_n, I_1..I_n, g0``.
    """

    n: int
    q: sp.Matrix = field(init=False, repr=False)
    dq: sp.Matrix = field(init=False, repr=False)
    l: tuple = field(init=False, repr=False)
    lc: tuple = field(init=False, repr=False)
    m: tuple = field(init=False, repr=False)
    I: tuple = field(init=False, repr=False)
    g0: sp.Symbol = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (N_MIN <= self.n <= N_MAX):
            raise ValueError(f"n must be in {N_MIN}..{N_MAX}, got {self.n}")
        n = self.n
        put = object.__setattr__
        put(self, "q", sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True)))
        put(self, "dq", sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True)))
        for name in ("l", "lc", "m", "I"):
            put(self, name, sp.symbols(f"{name}1:{n + 1}", positive=True))
        put(self, "g0", sp.Symbol("g0", real=True))

    # -- layout -----------------------------------------------------------
    @property
    def params(self) -> list[sp.Symbol]:
        """Physical parameters in the order of the generated parameter vector p."""
        return [*self.l, *self.lc, *self.m, *self.I, self.g0]

    @property
    def param_layout(self) -> list[tuple[str, int]]:
        """(name, length) blocks of p, as recorded in the manifest."""
        return [("l", self.n), ("lc", self.n), ("m", self.n), ("I", self.n), ("g0", 1)]

    @property
    def m_task(self) -> int:
        """Dimension m of the work space x (planar position: 2)."""
        return 2

    @property
    def n_bodies(self) -> int:
        """Rigid bodies of the Lagrangian sum: the n links."""
        return self.n

    def describe(self) -> str:
        return f"{self.n}-link planar arm"

    def inverse_dynamics(self, ddq) -> sp.Matrix:
        """tau of (1) by recursive Newton-Euler (:mod:`derive.rnea`), N m."""
        return inverse_dynamics(self, ddq)

    def bias_torque(self) -> sp.Matrix:
        """h(q, dq) = C dq + g by recursion (inverse dynamics at qdd = 0), N m."""
        return inverse_dynamics(self, [sp.Integer(0)] * self.n)

    def inertia_matrix_crba(self) -> sp.Matrix:
        """R(q) of (1) by composite rigid bodies (:func:`derive.rnea.inertia_matrix`), kg m^2."""
        return inertia_matrix(self)

    def sample_params(self, rng) -> list[float]:
        """Physically valid random parameters (for the numeric checks of ``make derive``)."""
        n = self.n
        l = rng.uniform(0.1, 0.5, n)
        return [*l, *(l * rng.uniform(0.1, 0.9, n)), *rng.uniform(0.3, 3, n),
                *rng.uniform(0.001, 0.1, n), 9.81]

    def structure(self) -> dict:
        """The kinematic structure (what the generated C is a function of): n links in a plane;
        lengths, centres and inertias are parameters."""
        return planar_structure(self.n)

    # -- kinematics -------------------------------------------------------
    def theta(self, i: int) -> sp.Expr:
        """Absolute angle of link i (0-based), rad."""
        return sum(self.q[: i + 1], sp.Integer(0))

    def _point(self, i: int, along: sp.Expr) -> sp.Matrix:
        """World position of the point at distance ``along`` on link i (0-based)."""
        x = sum((self.l[k] * sp.cos(self.theta(k)) for k in range(i)), sp.Integer(0))
        y = sum((self.l[k] * sp.sin(self.theta(k)) for k in range(i)), sp.Integer(0))
        return sp.Matrix([x + along * sp.cos(self.theta(i)), y + along * sp.sin(self.theta(i))])

    def com_position(self, i: int) -> sp.Matrix:
        """Centre of mass of link i (0-based) in the world frame, m."""
        return self._point(i, self.lc[i])

    def angular_velocity_jacobian(self, i: int) -> sp.Matrix:
        """J_w,i with omega_i = J_w,i dq (1 x n: the z component), rad/s per rad/s."""
        return sp.Matrix([[1 if k <= i else 0 for k in range(self.n)]])

    def inertia(self, i: int) -> sp.Matrix:
        """World-frame inertia of link i about its centre of mass (1 x 1, z), kg m^2."""
        return sp.Matrix([[self.I[i]]])

    def mass(self, i: int) -> sp.Symbol:
        return self.m[i]

    @property
    def gravity(self) -> sp.Matrix:
        """Gravitational acceleration vector in the world frame, m/s^2 (along -y)."""
        return sp.Matrix([0, -self.g0])

    def fk(self) -> sp.Matrix:
        """End-effector position x = f(q), m (the tip of link n; docs/interpretation.md section 1)."""
        return self._point(self.n - 1, self.l[-1])

    def jacobian(self) -> sp.Matrix:
        """J = df/dq of (6), m/rad (2 x n)."""
        return self.fk().applyfunc(sp.expand).jacobian(self.q)

    def kinetic_energy(self) -> sp.Expr:
        """T of the arm, J, expanded and reduced: what :func:`derive.lagrangian.kinetic_energy`'s
        sum gives after :meth:`reduce`, written in closed form.

        With w_a = dq_1 + ... + dq_a the rate of link a and L_a = l_a (a < i), lc_i (a = i),
        the centre of mass of link i moves with |v_i|^2 = sum_ab L_a L_b cos(theta_a -
        theta_b) w_a w_b (the product-to-sum step of :meth:`reduce` done by hand), so
        T = sum_i m_i |v_i|^2 / 2 + I_i w_i^2 / 2. Expanded, this is the same expression
        (tests/test_identities.py), without expanding and reducing the unreduced sum.
        """
        w = [sum(self.dq[: a + 1], sp.Integer(0)) for a in range(self.n)]
        T = sp.Integer(0)
        for i in range(self.n):
            L = [*self.l[:i], self.lc[i]]
            v2 = sp.Integer(0)
            for a in range(i + 1):
                v2 += L[a] ** 2 * w[a] ** 2
                for b in range(a):
                    v2 += 2 * L[a] * L[b] * sp.cos(self.theta(a) - self.theta(b)) * w[a] * w[b]
            T += self.m[i] * v2 / 2 + self.I[i] * w[i] ** 2 / 2
        return sp.expand(T)

    def joint_positions(self) -> list[sp.Matrix]:
        """Positions of the joints 1..n and of the tip, m (for drawing the arm)."""
        return [self._point(i, 0) for i in range(self.n)] + [self.fk()]

    # -- simplification ---------------------------------------------------
    def reduce(self, expr: sp.Expr) -> sp.Expr:
        """Planar trig reduction: products of sin/cos of absolute angles to sums.

        ``cos a cos b + sin a sin b -> cos(a - b)``: applied term by term after
        expansion (``fu.TR8``), so cost grows with the number of terms, unlike
        whole-matrix ``trigsimp``. The result depends only on relative angles.
        """
        expr = sp.expand(expr)
        if not isinstance(expr, sp.Add):
            return sp.expand(TR8(expr))
        return sp.expand(sp.Add(*(TR8(t) for t in expr.args)))

    @staticmethod
    def simplify(expr: sp.Expr) -> sp.Expr:
        """Every entry of the model is kept expanded (the form the generated C is written from)."""
        return sp.expand(expr)
