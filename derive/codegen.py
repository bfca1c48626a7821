"""CasADi code generation of the model and the controllers (C, deterministic).

The SymPy model of :mod:`derive.lagrangian` is translated node by node into
CasADi SX (shared subtrees stay shared), wrapped into named functions that take
the physical parameter vector ``p`` as their last input (:class:`Generator`);
:mod:`derive.emit` writes them with ``casadi.CodeGenerator`` to
``generated/nsctrl_<id>.c`` (in parts, :mod:`derive.cparts`) and ``.h``, with the
registry and the manifest ``nsctrl_<id>.json``.

The controllers (:mod:`derive.controllers`) implement ``docs/controller.md``
(docs/interpretation.md sections 3 and 5).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import casadi as ca
import sympy as sp

from .controllers import KINDS, add_controller, tasks
from .lagrangian import SymbolicModel
from .products import matmul
from .sx import horner, ldl_solve, layout_size, parametric_split, split
from .torque_loop import add_torque_pid

ROOT = Path(__file__).resolve().parent.parent
INLINE_MAX = 1000  # operations of a forward dynamics that the torque-level loop inlines (more: called)
# the plant's drive terms per joint, appended to p after the chain's parameters (docs/franka.md)
JOINT_DYNAMICS = ("armature", "damping", "friction")
FRICTION_VELOCITY = 0.01  # rad/s: Coulomb friction F tanh(dq / FRICTION_VELOCITY)


# -- SymPy -> CasADi ------------------------------------------------------------
class SympyToSX:
    """Translate SymPy expressions to CasADi SX, memoising shared subtrees by structure, each
    object's key computed once (:meth:`key`; a dict of SymPy expressions compares equal but
    distinct objects by walking both DAGs as trees: slower than the translation itself)."""

    COMPOUND = (sp.Add, sp.Mul, sp.Pow, sp.sin, sp.cos)  # keyed by their type and arguments' keys

    def __init__(self, table: dict):
        self.ids: dict[int, tuple] = {}    # id(expression) -> (expression, its key)
        self.canon: dict = {}              # structural key -> small int
        self.memo = {self.key(e): v for e, v in table.items()}

    def key(self, e):
        """A small int, equal for two expressions exactly when they are equal (``==``);
        ``("sincos", key)`` for the pair of :meth:`sincos`."""
        if isinstance(e, tuple):
            return (e[0], self.key(e[1]))
        hit = self.ids.get(id(e))
        if hit is not None:
            return hit[1]
        if type(e) in self.COMPOUND:  # Basic.__eq__: the same type, equal arguments, numbers' types
            s = (type(e), tuple((self.key(a), type(a)) if a.is_Number else self.key(a) for a in e.args))
        else:
            s = e  # an atom (symbol, number): compared as itself
        k = self.canon.setdefault(s, len(self.canon))
        self.ids[id(e)] = (e, k)  # the expression kept alive: its id is not reused
        return k

    def __call__(self, e):
        if isinstance(e, sp.MatrixBase):
            return ca.vertcat(*[ca.horzcat(*[self(e[i, j]) for j in range(e.cols)])
                                for i in range(e.rows)])
        k = self.key(e)
        hit = self.memo.get(k)
        if hit is not None:
            return hit
        out = self._convert(e)
        self.memo[k] = out
        return out

    def sincos(self, arg):
        """(sin, cos) of a sum of angles from the sin and cos of each joint angle alone.

        sin(a + b) = sin a cos b + cos a sin b, cos(a + b) = cos a cos b - sin a sin b,
        applied recursively (memoised), so each stage evaluates n sin/cos pairs only.
        """
        key = ("sincos", self.key(arg))
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        if isinstance(arg, sp.Add):  # the last angle split off: q1 + ... + qi shares q1 + ... + q(i-1)
            sa, ca_ = self.sincos(arg.args[-1])
            sb, cb = self.sincos(sp.Add(*arg.args[:-1]))
            out = (sa * cb + ca_ * sb, ca_ * cb - sa * sb)
        elif isinstance(arg, sp.Mul) and arg.args[0] == -1:
            s, c = self.sincos(sp.Mul(*arg.args[1:]))
            out = (-s, c)
        else:
            x = self(arg)
            out = (ca.sin(x), ca.cos(x))
        self.memo[key] = out
        return out

    def _convert(self, e):
        if e.is_Number:
            return ca.SX(float(e))
        if isinstance(e, sp.Add):
            args = [self(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out + a
            return out
        if isinstance(e, sp.Mul):
            args = [self(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if isinstance(e, sp.Pow):
            base, ex = self(e.base), e.exp
            if ex == 2:
                return base * base
            if ex == -1:
                return 1 / base
            if ex.is_Integer:
                return ca.constpow(base, float(ex))
            if ex == sp.Rational(1, 2):
                return ca.sqrt(base)
            return ca.power(base, self(ex))
        if isinstance(e, (sp.sin, sp.cos)):
            sin, cos = self.sincos(e.args[0])
            return sin if isinstance(e, sp.sin) else cos
        raise TypeError(f"cannot translate {type(e).__name__}: {e}")


# -- functions -------------------------------------------------------------------
class Generator:
    """All generated functions of one robot model (planar or spatial chain)."""

    def __init__(self, model: SymbolicModel, model_id: str):
        self.model = model
        chain = model.chain
        self.chain = chain
        n = self.n = chain.n
        self.model_id = model_id
        self.prefix = f"nsctrl_{model_id}"
        self.q = ca.SX.sym("q", n)
        self.dq = ca.SX.sym("dq", n)
        self.tau = ca.SX.sym("tau", n)
        self.p = ca.SX.sym("p", len(chain.params) + len(JOINT_DYNAMICS) * n)
        self.param_layout = [*chain.param_layout, *((k, n) for k in JOINT_DYNAMICS)]
        table = {s: self.q[i] for i, s in enumerate(chain.q)}
        table.update({s: self.dq[i] for i, s in enumerate(chain.dq)})
        table.update({s: self.p[i] for i, s in enumerate(chain.params)})
        self.sx = SympyToSX(table)
        self.functions: list[ca.Function] = []
        self.docs: dict[str, str] = {}
        self.layouts: dict[str, dict] = {}

    def add(self, name, inputs, outputs, doc):
        """Add a function; inputs/outputs are lists of (name, SX); outputs are made dense."""
        f = ca.Function(f"{self.prefix}_{name}", [v for _, v in inputs],
                        ca.cse([ca.densify(v) for _, v in outputs]),  # jointly: shared work once
                        [k for k, _ in inputs], [k for k, _ in outputs])
        self.functions.append(f)
        self.docs[name] = doc
        return f

    # model --------------------------------------------------------------------
    def model_functions(self):
        M, sx, q, dq, tau, p = self.model, self.sx, self.q, self.dq, self.tau, self.p
        self.R, self.g, self.f, self.J = sx(M.R), sx(M.g), sx(M.f), sx(M.J)
        h = sx(M.h)
        self.add("R", [("q", q), ("p", p)], [("R", self.R)], "inertia matrix R(q) of (1), kg m^2")
        self.S, self.Rdot, Jdot = self.velocity_terms()
        self.add("S", [("q", q), ("dq", dq), ("p", p)], [("S", self.S)],
                 "skew-symmetric S(q, dq) of (1)-(3), kg m^2/s")
        self.add("Rdot", [("q", q), ("dq", dq), ("p", p)], [("Rdot", self.Rdot)],
                 "dR/dt, kg m^2/s")
        self.add("g", [("q", q), ("p", p)], [("g", self.g)], "gravity torque g(q) = dU/dq, N m")
        self.add("U", [("q", q), ("p", p)], [("U", sx(M.U))], "potential energy U(q), J")
        E = matmul(M.chain.dq.T, M.R, M.chain.dq)[0] / 2 + M.U
        self.add("energy", [("q", q), ("dq", dq), ("p", p)], [("E", sx(E))],
                 "total energy 1/2 dq^T R dq + U, J")
        self.add("h", [("q", q), ("dq", dq), ("p", p)], [("h", h)],
                 "C(q, dq) dq + g(q) = 1/2 Rdot dq + S dq + g, N m")
        dim = self.f.shape[0]
        self.add("fk", [("q", q), ("p", p)], [("x", self.f)],
                 f"end-effector (tip) position f(q) in the base frame, m ({dim})")
        jdoc = ("Jacobian J = df/dq (6), m/rad" if self.J.shape[0] == dim else
                "geometric Jacobian at the tip origin, base frame, linear rows first (6 x n)")
        self.add("J", [("q", q), ("p", p)], [("J", self.J)], jdoc)
        self.add("Jdot", [("q", q), ("dq", dq), ("p", p)], [("Jdot", Jdot)],
                 "dJ/dt (Jdot dq is the velocity-product acceleration of (5))")
        if hasattr(self.chain, "pose"):
            self.add("pose", [("q", q), ("p", p)], [("T", sx(self.chain.pose()))],
                     "4 x 4 homogeneous transform of the tip frame in the base frame")
        pts = ca.vertcat(*[ca.horzcat(*[sx(c) for c in pt]) for pt in self.chain.joint_positions()])
        self.add("points", [("q", q), ("p", p)], [("points", pts)],
                 f"positions of the joints and the tip, (n+1) x {dim}, m")
        # by CasADi's exact Hessian of U (SymPy's dg/dq: 2.3 times the operations, slow)
        self.add("dgdq", [("q", q), ("p", p)], [("dgdq", ca.hessian(sx(M.U), q)[0])],
                 "dg/dq (the Hessian of U), N m/rad")
        self.add_disturbance()
        self.qdd_sc = self.forward_dynamics_sincos()
        qdd = self.qdd_sc(ca.sin(q), ca.cos(q), q, dq, tau, p)
        self.qdd_fn = self.add("qdd", [("q", q), ("dq", dq), ("tau", tau), ("p", p)], [("qdd", qdd)],
                               "forward dynamics qdd = R^-1 (tau - h) from (1), h by recursive Newton-Euler, rad/s^2")
        self.add_rk4()

    def add_disturbance(self):
        """Joint torque of the external disturbances on the plant (scenario ``[disturbance]``):

        tau_ext(t, q) = J_p(q)^T F w_F(t) + T w_T(t), with J_p the rows of J for the tip
        position (the force acts at the tip origin, base frame) and the time functions
        w(t) = 1 on [start, stop) for a step, sin(2 pi f (t - start)) there for a sine
        (f > 0), 0 elsewhere. N m (N for prismatic joints).
        """
        n, dim = self.n, self.f.shape[0]
        layout = [("F", dim), ("F_on", 2), ("F_freq", 1), ("T", n), ("T_on", 2), ("T_freq", 1)]
        t, d = ca.SX.sym("t"), ca.SX.sym("d", layout_size(layout))
        D = split(d, layout)

        def wave(on, freq):
            window = ca.if_else(ca.logic_and(t >= on[0], t < on[1]), 1, 0)
            return window * ca.if_else(freq > 0, ca.sin(2 * math.pi * freq * (t - on[0])), 1)

        tau_ext = (ca.mtimes(self.J[:dim, :].T, D["F"]) * wave(D["F_on"], D["F_freq"])
                   + D["T"] * wave(D["T_on"], D["T_freq"]))
        self.add("disturbance", [("t", t), ("q", self.q), ("p", self.p), ("d", d)],
                 [("tau_ext", tau_ext)],
                 "joint torque of a tip force (base frame) and joint torques, step or sine, N m")
        self.layouts["disturbance"] = {"d": layout}

    def forward_dynamics_sincos(self) -> ca.Function:
        """qdd(sin q, cos q, q, dq, tau, p) = R^-1 (tau - h) from (1), by LDL^T, with h by
        recursive Newton-Euler (O(n), proven or checked equal to the Lagrangian h).

        The plant's drive terms (p's last blocks, zero for the rigid arm (1), and then
        bitwise the same result): (R + diag(armature)) qdd = tau - h - damping dq -
        friction tanh(dq / FRICTION_VELOCITY).

        Revolute joint angles enter only through their sin and cos (every angle of R and
        of the recursion is a joint angle or a sum of them, expanded by the angle-sum
        identity), so the RK4 stages can supply them without evaluating sin and cos
        again; prismatic joint positions enter as q itself. R is the chain's recursive one
        (composite rigid bodies: the URDF arms' model R, the planar arms' proven equal to
        their Lagrangian R).

        Also made for :meth:`add_rk4`: ``friction_fn`` (tau - friction tanh(dq /
        FRICTION_VELOCITY)) and ``qdd_parts`` (:func:`derive.sx.parametric_split` of the forward
        dynamics of a torque tau_f that already has the friction subtracted).
        """
        n = self.n
        sq, cq = ca.SX.sym("sq", n), ca.SX.sym("cq", n)
        table = {s_: self.dq[i] for i, s_ in enumerate(self.chain.dq)}
        table.update({s_: self.p[i] for i, s_ in enumerate(self.chain.params)})
        for i, s_ in enumerate(self.chain.q):
            table[("sincos", s_)] = (sq[i], cq[i])
            table[s_] = self.q[i]
        sx = SympyToSX(table)
        D = split(self.p[len(self.chain.params):], self.param_layout[-len(JOINT_DYNAMICS):])
        M = self.model  # R and h are the recursions for every chain (derive.pipeline.generated_form)
        R = sx(M.R) + ca.diag(D["armature"])
        h = sx(M.h)
        tau_f = ca.SX.sym("tau_f", n)  # tau less the friction torque
        friction = D["friction"] * ca.tanh(self.dq / FRICTION_VELOCITY)
        inputs = [sq, cq, self.q, self.dq, self.tau, self.p]
        self.qdd_parts = parametric_split(f"{self.prefix}_qdd", self.p, [sq, cq, self.q, self.dq, tau_f, self.p],
                                          ldl_solve(R, tau_f - h - D["damping"] * self.dq))
        self.friction_fn = ca.Function(f"{self.prefix}_friction", [self.dq, self.tau, self.p],
                                       [self.tau - friction])
        qdd = ldl_solve(R, self.tau - h - D["damping"] * self.dq - friction)
        return ca.Function(f"{self.prefix}_qdd_sincos", inputs, ca.cse([qdd]))

    def velocity_terms(self):
        """(S, Rdot, Jdot) as SX: the symbolic model's (planar: SymPy's, proven), or a URDF
        chain's by CasADi's exact derivatives: Rdot, Jdot along dq (``jtimes``), S = C - Rdot/2
        = (N - N^T)/2 with N = d(R dq)/dq, dq held (C_kj = (Rdot_kj + N_kj - N_jk)/2 for a
        symmetric R; fewer operations than SymPy's, docs/performance.md)."""
        M, sx, q, dq = self.model, self.sx, self.q, self.dq
        if M.S is not None:
            return sx(M.S), sx(M.Rdot), sx(M.Jdot)
        N = ca.jacobian(ca.mtimes(self.R, dq), q)
        Rdot = ca.reshape(ca.jtimes(ca.vec(self.R), q, dq), self.n, self.n)
        Jdot = ca.reshape(ca.jtimes(ca.vec(self.J), q, dq), *self.J.shape)
        return (N - N.T) / 2, Rdot, Jdot

    def add_rk4(self):
        """One RK4 step of the plant (1) with tau held: (q, dq) -> (q, dq) after time step dt.

        sin and cos are evaluated once per step, at q: a stage at q + d takes them from
        the angle-sum identity, with sin d and cos d by their Taylor series to d^12
        (truncation below 2e-23 for |d| <= 0.1 rad, i.e. |dq| <= 1000 rad/s at
        dt = 1e-4 s: the result equals four direct evaluations to rounding). The
        forward dynamics of each stage is the same LDL^T / recursive form as ``qdd``.

        The step picks, once, between two forms (:meth:`rk4_step`): all friction
        coefficients 0 (the rigid arm and most plants), the stages without the friction
        term, so without 4 n tanh calls (about 20 ns each: more than the rest of a small
        arm's step); otherwise with it. For a zero friction both give the same numbers.

        Code shape, for every arm: the forward dynamics is one generated function called
        four times (its subexpressions of p alone computed once a step,
        :func:`derive.sx.parametric_split`, and its reads without CasADi's null tests,
        :attr:`internal_calls`), not inlined four times: the Panda's inlined step would be
        larger than the processor's instruction cache (95 KB against 64 KB), and the
        planar arms' inlined step spilled more (planar 7: 0.72x the time called, planar 4
        0.94x, the same numbers bit for bit; docs/performance.md, "Null tests in the
        forward-dynamics stage").
        """
        steps = [self.rk4_step(False), self.rk4_step(True)]
        Q, DQ, TAU, P, dt = self.step_symbols(ca.MX.sym)
        F = split(P[len(self.chain.params):], self.param_layout[-len(JOINT_DYNAMICS):])["friction"]
        pick = ca.Function.conditional(f"{self.prefix}_rk4_pick", [steps[0]], steps[1])
        out = pick(ca.sum1(F != 0), Q, DQ, TAU, dt, P)
        f = ca.Function(f"{self.prefix}_rk4", [Q, DQ, TAU, dt, P], out,
                        ["q", "dq", "tau", "dt", "p"], ["q_next", "dq_next"])
        self.functions.append(f)
        self.docs["rk4"] = ("one RK4 step of (1), tau held (zero-order hold), dt in s; "
                            "sin/cos once per step (angle-sum identity for the stages)")

    @property
    def internal_calls(self) -> list[str]:
        """Functions the generated C calls only from inside, with every argument a work
        array: their input reads lose CasADi's null test (:func:`derive.cinline.trust_args`,
        which checks every call). The forward-dynamics stage of the 7-joint arms' RK4 step."""
        return [self.qdd_parts[1].name()]

    @functools.cached_property
    def sincos_fn(self) -> ca.Function:
        """q -> (sin q_1, cos q_1, sin q_2, cos q_2, ...) as one SX function: in its C each
        joint's sin and cos are neighbours, which the compiler merges into one sincos call
        (GCC 12: for all the joints but one); MX's sin and cos of a vector are two loops of
        n libm calls each, never merged (docs/performance.md, "Calls in the per-period code")."""
        x = ca.SX.sym("x", self.n)
        return ca.Function(f"{self.prefix}_sincos", [x],
                           [ca.vertcat(*[v for i in range(self.n) for v in (ca.sin(x[i]), ca.cos(x[i]))])])

    def step_symbols(self, sym):
        """The inputs (q, dq, tau, p, dt) of an RK4 step, SX or MX (``sym``)."""
        return (sym(name, *v.shape) for name, v in (("q", self.q), ("dq", self.dq), ("tau", self.tau),
                                                    ("p", self.p), ("dt", ca.SX(1, 1))))

    def rk4_step(self, friction: bool) -> ca.Function:
        """The RK4 step of :meth:`add_rk4` for a plant without Coulomb friction (all its
        coefficients 0: no tanh is evaluated) or with it (``friction``)."""
        Q, DQ, TAU, P, dt = self.step_symbols(ca.MX.sym)
        sc0 = self.sincos_fn(Q)  # sin and cos of each joint side by side in C (MX's are two loops of n calls)
        s0, c0 = sc0[0::2], sc0[1::2]

        def sc(d):  # sin, cos of Q + d from those of Q (d = O(dt dq) is small)
            z = d * d
            sd = d * horner(z, [(-1) ** k / math.factorial(2 * k + 1) for k in range(6)])
            cd = horner(z, [(-1) ** k / math.factorial(2 * k) for k in range(7)])
            return s0 * cd + c0 * sd, c0 * cd - s0 * sd

        pre, stage = self.qdd_parts  # the parameters' part of the forward dynamics once, not in each stage
        K = pre(P)
        fd = lambda s_, c_, q_, v_: stage(s_, c_, q_, v_, tau_of(v_), P, K)  # noqa: E731
        tau_of = (lambda v_: self.friction_fn(v_, TAU, P)) if friction else (lambda v_: TAU)

        def rhs(d, vv):
            s_, c_ = (s0, c0) if d is None else sc(d)
            return vv, fd(s_, c_, Q if d is None else Q + d, vv)

        k1q, k1v = rhs(None, DQ)
        k2q, k2v = rhs(dt / 2 * k1q, DQ + dt / 2 * k1v)
        k3q, k3v = rhs(dt / 2 * k2q, DQ + dt / 2 * k2v)
        k4q, k4v = rhs(dt * k3q, DQ + dt * k3v)
        q1 = Q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq1 = DQ + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        kind = "friction" if friction else "rigid"
        return ca.Function(f"{self.prefix}_rk4_{kind}", [Q, DQ, TAU, dt, P], [q1, dq1])

    # controllers ---------------------------------------------------------------
    def controller_functions(self):
        """The sampled controllers of every task the chain has (:mod:`derive.controllers`)
        and the torque-level loop (23)."""
        for task in tasks(self.chain):
            for kind in KINDS:
                add_controller(self, kind, task)
        add_torque_pid(self)

    def fd_called(self) -> bool:
        """Whether the forward dynamics is called as one generated function (more than
        INLINE_MAX operations: the 7-joint spatial arms) rather than inlined."""
        return self.qdd_sc.n_instructions() > INLINE_MAX


__all__ = ["Generator", "SympyToSX", "ldl_solve"]
