"""The torque-level closed loop (23) of the chapter, generated: robot (1) under the PID
torque law (20), its vector field, RK4 step and the Lyapunov terms (27)-(30).

Functions of a :class:`derive.codegen.Generator` (``gen``): ``tpid_f``, ``tpid_rk4``,
``tpid_out`` and the layouts ``"tpid"``; docs/interpretation.md sections 2 and 7.
"""

from __future__ import annotations

import casadi as ca

from . import limits
from .sx import layout_size, split

TPID_DOCS = {"tpid_f": "vector field of the closed loop (23) with (19), state (z, q, dq)",
             "tpid_out": "tau (20), S (27), dS/dt by AD, (28), (29), (30), cross term, U_L, its term of (28)"}


def add_torque_pid(gen) -> None:
    """The closed loop (23): robot (1) under the torque-level PID (20), and (27)-(30).

    State x = (z, q, dq) with zd = e = q_cmd - q (19). ``tpid_out`` gives tau (20),
    the candidate S (27), its derivative along (23) by automatic differentiation,
    the right-hand side of (28), the bounds (29) and (30) and the cross term
    alpha e^T (-Rdot/2 + S) dq that (30) drops, evaluated as alpha e^T (h - g - Rdot dq)
    (S = C - Rdot/2 and C dq = h - g, both checked in derive/checks.py; Rdot dq by
    forward AD): the same number to rounding without the C of S and Rdot, which made
    ``tpid_out`` twice as long (docs/performance.md). With the limit potential U_L
    (derive/limits.py): tau (20) minus dU_L/dq, U_L added to (27) and
    alpha e^T dU_L/dq to (28) (docs/interpretation.md section 7); U_L and that
    term are outputs too. Outside the margins all of it is bit for bit without U_L.
    """
    n, M, sx, p = gen.n, gen.model, gen.sx, gen.p
    layout = [("q_cmd", n), ("K_P", n), ("K_I", n), ("K_D", n), ("alpha", 1), *limits.limit_layout(n)]
    c = ca.SX.sym("c", layout_size(layout))
    C = split(c, layout)
    x = ca.SX.sym("x", 3 * n)
    z, q, dq = x[:n], x[n:2 * n], x[2 * n:]
    sub = lambda e: ca.substitute(e, ca.vertcat(gen.q, gen.dq), ca.vertcat(q, dq))  # noqa: E731
    R, g, U, h = (sub(sx(m)) for m in (M.R, M.g, M.U, M.h))
    # Rdot dq = (d(R dq)/dq) dq, by forward AD with dq held (exact)
    Rdot_dq = sub(ca.jtimes(ca.mtimes(sx(M.R), gen.dq), gen.q, gen.dq))
    e = C["q_cmd"] - q
    KP, KI, KD = (ca.diag(C[k]) for k in ("K_P", "K_I", "K_D"))
    alpha = C["alpha"]
    grad_L = limits.gradient(q, C)
    tau = ca.mtimes(KP, e) + ca.mtimes(KI, z) - ca.mtimes(KD, dq) - grad_L  # (20) - dU_L/dq
    qdd = gen.qdd_fn(q, dq, tau, p)
    f = ca.vertcat(e, dq, qdd)  # (19), (23)
    quad = lambda a, W, b: ca.mtimes([a.T, W, b])  # noqa: E731
    S27 = (alpha * quad(z, KI, z) / 2 + alpha * quad(e, KD, e) / 2 + quad(z, KI, e)
           + quad(dq, R, dq) / 2 + U + quad(e, KP, e) / 2 - alpha * quad(e, R, dq))
    U_L = limits.potential(q, C)
    S27 = S27 + U_L
    dS_ad = ca.jtimes(S27, x, f)
    cross = alpha * ca.mtimes(e.T, h - g - Rdot_dq)  # = alpha e^T (-Rdot/2 + S) dq, see above
    dS28 = (-quad(e, alpha * KP - KI, e) - quad(dq, KD - alpha * R, dq) + cross
            + alpha * ca.mtimes(e.T, g))
    dS_L = alpha * ca.mtimes(e.T, grad_L)
    dS28 = dS28 + dS_L
    bound30 = -alpha / 16 * quad(e, KP, e) - quad(dq, KD, dq) / 4
    bound29 = bound30 + cross
    out = ca.vertcat(tau, S27, dS_ad, dS28, bound29, bound30, cross, U_L, dS_L)
    if gen.fd_called():
        tpid_f = tpid_f_called(gen, (x, p, c), tau, f)
    else:
        tpid_f = gen.add("tpid_f", [("x", x), ("p", p), ("c", c)], [("xdot", f)], TPID_DOCS["tpid_f"])
    add_tpid_rk4(gen, tpid_f, (x, p, c), f)
    gen.add("tpid_out", [("x", x), ("p", p), ("c", c)], [("y", out)], TPID_DOCS["tpid_out"])
    gen.layouts["tpid"] = {"c": layout, "x": [("z", n), ("q", n), ("dq", n)],
                            "y": [("tau", n), ("S27", 1), ("dS_ad", 1), ("dS28", 1),
                                  ("bound29", 1), ("bound30", 1), ("cross", 1),
                                  ("U_L", 1), ("dS_L", 1)]}


def tpid_f_called(gen, xpc, tau, f) -> ca.Function:
    """``tpid_f`` of (23) calling the forward dynamics ``qdd`` (one generated function)
    instead of inlining it: tau (20) and the stacked (19), (23) as in the SX ``f`` of
    :func:`add_torque_pid`, the same operations. ``tpid_out`` keeps its forward
    dynamics inlined: it shares the kinematics with R, h and g there (called, it
    cost the 7-joint torque loop about 10 % a step)."""
    (x, p, c), n, pre = xpc, gen.n, gen.prefix
    X, P, C = (ca.MX.sym(k, *v.shape) for k, v in zip("xpc", xpc))
    a = ca.SX.sym("qdd", n)
    tau_fn = ca.Function(f"{pre}_tpid_tau", [x, c], ca.cse([tau]))
    xdot_fn = ca.Function(f"{pre}_tpid_xdot", [x, c, a], ca.cse([ca.vertcat(f[:2 * n], a)]))
    xdot = xdot_fn(X, C, gen.qdd_fn(X[n:2 * n], X[2 * n:], tau_fn(X, C), P))
    tpid_f = ca.Function(f"{pre}_tpid_f", [X, P, C], [xdot], ["x", "p", "c"], ["xdot"])
    gen.functions.append(tpid_f)
    gen.docs["tpid_f"] = TPID_DOCS["tpid_f"]
    return tpid_f


def add_tpid_rk4(gen, tpid_f, xpc, f) -> None:
    """One RK4 step of (23) by the vector field ``f`` (``tpid_f``); as in :meth:`derive.codegen.Generator.add_rk4`,
    a called forward dynamics (:meth:`~derive.codegen.Generator.fd_called`) makes the step call ``tpid_f``
    four times, not inline it (a quarter of the C to compile at the first use)."""
    big = gen.fd_called()
    x, p, c = (ca.MX.sym(k, *v.shape) for k, v in zip("xpc", xpc)) if big else xpc
    dt = (ca.MX if big else ca.SX).sym("dt")
    F, k1 = (tpid_f, tpid_f(x, p, c)) if big else (ca.Function("f", [x, p, c], [f]), f)
    k2 = F(x + dt / 2 * k1, p, c)
    k3 = F(x + dt / 2 * k2, p, c)
    k4 = F(x + dt * k3, p, c)
    x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if not big:
        return gen.add("tpid_rk4", [("x", x), ("dt", dt), ("p", p), ("c", c)],
                        [("x_next", x_next)], "one RK4 step of (23)")
    gen.functions.append(ca.Function(f"{gen.prefix}_tpid_rk4", [x, dt, p, c], [x_next],
                                      ["x", "dt", "p", "c"], ["x_next"]))
    gen.docs["tpid_rk4"] = "one RK4 step of (23)"


__all__ = ["TPID_DOCS", "add_torque_pid", "add_tpid_rk4", "tpid_f_called"]
