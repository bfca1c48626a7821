"""A spatial serial chain from a URDF, symbolic (SymPy): kinematics and recursions.

The chain (:class:`nsctrl.spec.urdf.Chain`) fixes the kinematics: each moving joint's
origin (a numeric 4 x 4 transform in the previous moving body's frame), its axis
and kind (revolute or prismatic), and the tip frame in the last body's frame.
The inertial data stay symbolic parameters: for every moving body i its mass m_i
(kg), centre of mass c_i (m, body frame) and inertia about the centre of mass
(kg m^2, body-frame axes, entries xx, xy, xz, yy, yz, zz), and the same ten numbers
for a payload rigidly attached at the tip (tip frame), then g0 (m/s^2, along -z of
the base frame). A model error or a payload is another parameter vector, never a
new derivation (docs/spatial.md).

Two formulations are built here, both from the same kinematics:

* what the Lagrangian machinery of :mod:`derive.lagrangian` needs (each body's
  centre of mass in the base frame, its angular-velocity Jacobian, its inertia in
  the base frame, the gravity vector), so R is the Hessian of the kinetic energy,
  g = dU/dq and C comes from the Christoffel symbols;
* recursions in body frames, written in SymPy: R by the composite-rigid-body
  algorithm, tau = R qdd + h by recursive Newton-Euler. These are what the
  generated C uses (a few thousand operations instead of tens of thousands);
  ``make derive`` checks that the two formulations agree (:mod:`derive.checks`).

No ``expand``/``simplify``: with SymPy's automatic distribution of numeric factors
turned off (:func:`sympy.core.parameters.distribute`), every expression stays a DAG
whose size grows linearly with the chain. File values within 1e-14 of 0 or +-1
(the cos(pi/2) = 6.1e-17 of an rpy of pi/2) are taken as exact.

Units: m, kg, kg m^2, rad (revolute) or m (prismatic), s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from sympy.core.parameters import distribute

from nsctrl.spec.ident import urdf_structure

from .products import matmul, mplus, plus, times

SNAP = 1e-14
INERTIA_KEYS = ("xx", "xy", "xz", "yy", "yz", "zz")


def _num(v: float) -> sp.Expr:
    """A file value as a SymPy number; exact 0 and +-1 within SNAP."""
    for exact in (0, 1, -1):
        if abs(v - exact) <= SNAP:
            return sp.Integer(exact)
    return sp.Float(repr(float(v)), 17)


def _mat(rows) -> sp.Matrix:
    return sp.Matrix([[_num(v) for v in row] for row in rows])


def skew(v) -> sp.Matrix:
    """[v]x, the cross-product matrix: [v]x w = v x w."""
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def cross(a, b) -> sp.Matrix:
    """a x b (entries by :func:`derive.products.times`: an exact 0 factor skipped)."""
    return sp.Matrix([times(a[1], b[2]) - times(a[2], b[1]), times(a[2], b[0]) - times(a[0], b[2]),
                      times(a[0], b[1]) - times(a[1], b[0])])


def dot(a, b) -> sp.Expr:
    """a . b (products by :func:`derive.products.times`)."""
    return sp.Add(*[times(x, y) for x, y in zip(a, b)])


def inertia_matrix(I6) -> sp.Matrix:
    """3 x 3 symmetric matrix from (xx, xy, xz, yy, yz, zz)."""
    xx, xy, xz, yy, yz, zz = I6
    return sp.Matrix([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def about_origin(m, c, Ic) -> sp.Matrix:
    """Inertia about the frame origin of a body with mass m, centre c, inertia Ic about c:
    Ic + m ([c]x^T [c]x) (parallel axes), kg m^2."""
    return Ic + m * matmul(skew(c).T, skew(c))


@dataclass(frozen=True)
class SpatialChain:
    """The serial chain of a URDF with symbolic q, dq and inertial parameters.

    Parameter vector layout (the order of :attr:`params`), recorded in the
    manifest: ``m (n), c (3n), I (6n), payload_m, payload_c (3), payload_I (6), g0``.
    Body i's entries of ``c`` are ``c[3i:3i+3]``, of ``I`` ``I[6i:6i+6]``.
    """

    urdf: object  # nsctrl.spec.urdf.Chain
    n: int = field(init=False)
    q: sp.Matrix = field(init=False, repr=False)
    dq: sp.Matrix = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.urdf.joints)
        put = object.__setattr__
        put(self, "n", n)
        put(self, "q", sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True)))
        put(self, "dq", sp.Matrix(sp.symbols(f"dq1:{n + 1}", real=True)))
        put(self, "m", sp.symbols(f"m1:{n + 1}", real=True))
        put(self, "c", [sp.Matrix(sp.symbols(f"c{i}x c{i}y c{i}z", real=True)) for i in range(1, n + 1)])
        put(self, "I", [sp.symbols(" ".join(f"I{i}{k}" for k in INERTIA_KEYS), real=True)
                        for i in range(1, n + 1)])
        put(self, "mP", sp.Symbol("mP", real=True))
        put(self, "cP", sp.Matrix(sp.symbols("cPx cPy cPz", real=True)))
        put(self, "IP", sp.symbols(" ".join(f"IP{k}" for k in INERTIA_KEYS), real=True))
        put(self, "g0", sp.Symbol("g0", real=True))
        with distribute(False):
            self._kinematics()

    # -- layout ---------------------------------------------------------------
    @property
    def params(self) -> list[sp.Symbol]:
        """Physical parameters in the order of the generated parameter vector p."""
        return [*self.m, *(x for c in self.c for x in c), *(x for I in self.I for x in I),
                self.mP, *self.cP, *self.IP, self.g0]

    @property
    def param_layout(self) -> list[tuple[str, int]]:
        n = self.n
        return [("m", n), ("c", 3 * n), ("I", 6 * n), ("payload_m", 1), ("payload_c", 3),
                ("payload_I", 6), ("g0", 1)]

    @property
    def m_task(self) -> int:
        """Rows of f(q): the tip position in the base frame (3)."""
        return 3

    @property
    def n_bodies(self) -> int:
        """Rigid bodies of the Lagrangian sum: the n moving bodies and the payload."""
        return self.n + 1

    def describe(self) -> str:
        return f"{self.n}-joint spatial serial chain from a URDF"

    def structure(self) -> dict:
        """The kinematic structure (:func:`nsctrl.spec.ident.urdf_structure`): nothing inertial."""
        return urdf_structure(self.urdf)

    def sample_params(self, rng) -> list[float]:
        """Physically valid random parameters (for the numeric checks of ``make derive``):
        masses, centres, inertias with the triangle inequality, a payload, g0 = 9.81."""
        n = self.n

        def inertia():
            Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            I = Q @ np.diag(rng.uniform(0.01, 0.1, 3)) @ Q.T
            return [I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]]

        return [*rng.uniform(0.5, 3, n), *rng.uniform(-0.1, 0.1, 3 * n),
                *(v for _ in range(n) for v in inertia()),
                rng.uniform(0.1, 1), *rng.uniform(-0.05, 0.05, 3), *inertia(), 9.81]

    # -- kinematics -----------------------------------------------------------
    def _joint_motion(self, i: int):
        """(rotation, translation) of joint i's motion in its own frame at q_i."""
        j = self.urdf.joints[i]
        a = sp.Matrix([_num(v) for v in j.axis])
        qi = self.q[i]
        if j.kind == "prismatic":
            return sp.eye(3), a * qi
        s, c = sp.sin(qi), sp.cos(qi)
        return c * sp.eye(3) + s * skew(a) + (1 - c) * matmul(a, a.T), sp.zeros(3, 1)

    def _kinematics(self) -> None:
        """World rotations R0_i, joint origins p0_i, axes z_i; body-frame transforms."""
        put = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        axes, rel_R, rel_p, R0, p0, z = [], [], [], [], [], []
        Rw, pw = sp.eye(3), sp.zeros(3, 1)
        for i, j in enumerate(self.urdf.joints):
            T = _mat(j.origin)
            Ro, po = T[:3, :3], T[:3, 3]
            Rm, pm = self._joint_motion(i)
            a = sp.Matrix([_num(v) for v in j.axis])
            R_rel = matmul(Ro, Rm)                     # frame i in frame i-1
            p_rel = po + matmul(Ro, pm)                # origin of frame i in frame i-1
            pw = pw + matmul(Rw, p_rel)
            Rw = matmul(Rw, R_rel)
            axes.append(a)
            rel_R.append(R_rel)
            rel_p.append(p_rel)
            R0.append(Rw)
            p0.append(pw)
            z.append(matmul(Rw, a))
        Tt = _mat(self.urdf.tip_offset)
        put("axes", axes)
        put("rel_R", rel_R)
        put("rel_p", rel_p)
        put("R0", R0)
        put("p0", p0)
        put("z", z)
        put("R_tip_local", Tt[:3, :3])
        put("p_tip_local", Tt[:3, 3])
        put("R_tip", matmul(R0[-1], Tt[:3, :3]))
        put("p_tip", p0[-1] + matmul(R0[-1], Tt[:3, 3]))

    def is_prismatic(self, i: int) -> bool:
        return self.urdf.joints[i].kind == "prismatic"

    def fk(self) -> sp.Matrix:
        """Tip position in the base frame, m (3)."""
        return self.p_tip

    def pose(self) -> sp.Matrix:
        """4 x 4 homogeneous transform of the tip frame in the base frame."""
        return sp.Matrix.vstack(sp.Matrix.hstack(self.R_tip, self.p_tip), sp.Matrix([[0, 0, 0, 1]]))

    def jacobian(self) -> sp.Matrix:
        """Geometric Jacobian at the tip origin in the base frame, linear rows first (6 x n):
        column i = (z_i x (p_tip - p_i), z_i) for a revolute joint, (z_i, 0) for a prismatic one."""
        cols = []
        for i in range(self.n):
            zi = self.z[i]
            if self.is_prismatic(i):
                cols.append(sp.Matrix([*zi, 0, 0, 0]))
            else:
                cols.append(sp.Matrix([*cross(zi, self.p_tip - self.p0[i]), *zi]))
        return sp.Matrix.hstack(*cols)

    def joint_positions(self) -> list[sp.Matrix]:
        """Origins of the joints 1..n and the tip, base frame, m (for drawing the arm)."""
        return [*self.p0, self.p_tip]

    # -- what the Lagrangian needs (bodies 0..n-1, then the payload) ------------
    def _body(self, i: int):
        """(carrier joint, mass, com in the carrier frame, inertia about com in carrier axes)."""
        if i < self.n:
            return i, self.m[i], self.c[i], inertia_matrix(self.I[i])
        Rt = self.R_tip_local
        return (self.n - 1, self.mP, self.p_tip_local + matmul(Rt, self.cP),
                matmul(Rt, inertia_matrix(self.IP), Rt.T))

    def com_position(self, i: int) -> sp.Matrix:
        """Centre of mass of body i in the base frame, m."""
        k, _, c, _ = self._body(i)
        with distribute(False):
            return self.p0[k] + matmul(self.R0[k], c)

    def angular_velocity_jacobian(self, i: int) -> sp.Matrix:
        """J_w,i (3 x n) with omega_i = J_w,i dq: the world axes of the revolute joints up to i."""
        k = self._body(i)[0]
        cols = [self.z[j] if j <= k and not self.is_prismatic(j) else sp.zeros(3, 1)
                for j in range(self.n)]
        return sp.Matrix.hstack(*cols)

    def inertia(self, i: int) -> sp.Matrix:
        """Inertia of body i about its centre of mass in base-frame axes, kg m^2 (3 x 3)."""
        k, _, _, Ic = self._body(i)
        with distribute(False):
            return matmul(self.R0[k], Ic, self.R0[k].T)

    def mass(self, i: int) -> sp.Symbol:
        return self._body(i)[1]

    @property
    def gravity(self) -> sp.Matrix:
        """Gravitational acceleration in the base frame, m/s^2 (along -z)."""
        return sp.Matrix([0, 0, -self.g0])

    def reduce(self, expr):
        """No reduction: expressions stay DAGs (see the module docstring)."""
        return expr

    simplify = reduce

    # -- recursions (body frames) -------------------------------------------------
    def composite_body(self, i: int):
        """(m, h = m c, I about the origin) of body i in its own frame, payload merged into body n."""
        k, m, c, Ic = self._body(i)
        m_, h, I = m, m * c, about_origin(m, c, Ic)
        if i == self.n - 1:
            kP, mP, cP, IcP = self._body(self.n)
            m_, h, I = m_ + mP, h + mP * cP, I + about_origin(mP, cP, IcP)
        return m_, h, I

    def inverse_dynamics(self, ddq) -> sp.Matrix:
        """tau of (1) for accelerations ddq by recursive Newton-Euler in body frames, N m (or N).

        Gravity enters as an upward acceleration g0 of the base. Moments are about each
        body's frame origin: n_i = I_o dw + w x I_o w + h x a + children, f_i = m a +
        dw x h + w x (w x h) + children (h = m c, the first moment).
        """
        with distribute(False):
            return self._rnea(ddq)

    def _rnea(self, ddq) -> sp.Matrix:
        n = self.n
        w, dw, a = sp.zeros(3, 1), sp.zeros(3, 1), sp.Matrix([0, 0, self.g0])
        ws, dws, acc = [], [], []
        for i in range(n):
            Rt = self.rel_R[i].T               # frame i-1 -> frame i
            r = self.rel_p[i]
            ax = self.axes[i]
            a = matmul(Rt, mplus(cross(dw, r) + cross(w, cross(w, r)), a))
            w_in, dw_in = matmul(Rt, w), matmul(Rt, dw)
            if self.is_prismatic(i):
                w, dw = w_in, dw_in
                a = mplus(2 * cross(w, ax * self.dq[i]) + ax * ddq[i], a)
            else:
                w = mplus(ax * self.dq[i], w_in)
                dw = mplus(ax * ddq[i] + cross(w_in, ax * self.dq[i]), dw_in)
            ws.append(w)
            dws.append(dw)
            acc.append(a)
        tau = [None] * n
        f_child, n_child = sp.zeros(3, 1), sp.zeros(3, 1)
        for i in reversed(range(n)):
            m, h, I = self.composite_body(i)
            w, dw, a = ws[i], dws[i], acc[i]
            f = mplus(m * a + cross(dw, h) + cross(w, cross(w, h)), f_child)
            mom = mplus(matmul(I, dw) + cross(w, matmul(I, w)) + cross(h, a), n_child)
            ax = self.axes[i]
            tau[i] = dot(ax, f) if self.is_prismatic(i) else dot(ax, mom)
            Rr, r = self.rel_R[i], self.rel_p[i]   # to the parent's frame
            f_child = matmul(Rr, f)
            n_child = mplus(cross(r, f_child), matmul(Rr, mom))
        return sp.Matrix(tau)

    def bias_torque(self) -> sp.Matrix:
        """h(q, dq) = C dq + g by recursion (inverse dynamics at qdd = 0), N m."""
        return self.inverse_dynamics([sp.Integer(0)] * self.n)

    def inertia_matrix_crba(self) -> sp.Matrix:
        """R(q) by the composite-rigid-body algorithm (body frames), kg m^2."""
        with distribute(False):
            return self._crba()

    def _crba(self) -> sp.Matrix:
        n = self.n
        comp = [list(self.composite_body(i)) for i in range(n)]
        for i in reversed(range(1, n)):        # add body i's composite into its parent's
            m, h, I = comp[i]
            Q, r = self.rel_R[i], self.rel_p[i]
            Qh = matmul(Q, h)
            mp, hp, Ip = comp[i - 1]
            comp[i - 1] = [plus(mp, m), mplus(hp, mplus(m * r, Qh)),
                           mplus(Ip, mplus(-matmul(skew(r), skew(Qh)) - matmul(skew(Qh), skew(r))
                                           - matmul(m * skew(r), skew(r)), matmul(Q, I, Q.T)))]
        R = sp.zeros(n, n)
        for i in range(n):
            m, h, I = comp[i]
            ax = self.axes[i]
            if self.is_prismatic(i):           # unit linear acceleration along the axis
                f, mom = m * ax, cross(h, ax)
            else:                              # unit angular acceleration about the axis
                f, mom = cross(ax, h), matmul(I, ax)
            for j in range(i, -1, -1):
                aj = self.axes[j]
                R[i, j] = R[j, i] = dot(aj, f) if self.is_prismatic(j) else dot(aj, mom)
                if j:
                    Q, r = self.rel_R[j], self.rel_p[j]
                    f = matmul(Q, f)
                    mom = mplus(cross(r, f), matmul(Q, mom))
        return R
