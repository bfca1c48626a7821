"""The sampled controllers of docs/controller.md, generated for a task of dimension m.

One law for every robot (docs/interpretation.md sections 3 and 5): the joint
disturbance observer, the work-space observer with PD (12), (15), the resolution
through an m x m solve, damped near singular configurations, and the null-space PID
(31) or the null-space observer (32). What changes with the task:

* ``position`` of a planar arm: x = f(q) in the plane, m = 2, the 2 x n Jacobian;
* ``position`` of a spatial arm: the tip origin in the base frame, m = 3, the
  linear rows of the geometric Jacobian;
* ``pose`` of a spatial arm: position and orientation, m = 6, the whole geometric
  Jacobian; the orientation error is the rotation vector log(R_cmd R(q)^T) in the
  base frame (:func:`rotation_log`).

The generated functions are ``<kind>_<task>_step`` and ``<kind>_<task>_init``; their
vector layouts go into the manifest under ``params["<kind>_<task>"]``.
"""

from __future__ import annotations

import casadi as ca

from . import limits
from .command import null_command, r_layout, task_command
from .sx import layout_size, ldl_apply, ldl_factor, ldl_inverse, reciprocal, split

KINDS = ("pid", "nso")
NAMES = {"pid": "null-space PID (31)", "nso": "null-space observer (32)"}
DBL_MAX = 1.7976931348623157e308  # the largest finite double
LOG_SWITCH = -0.9     # cos(angle) below which rotation_log takes the axis from the symmetric part


def tasks(chain) -> dict[str, int]:
    """Task name -> dimension m for a chain: planar ``position`` (2); spatial ``position`` (3)
    and ``pose`` (6)."""
    if chain.m_task == 2:
        return {"position": 2}
    return {"position": 3, "pose": 6}


def layouts(kind: str, n: int, p: int, m: int) -> dict:
    """Layouts of c, s, y and the command r for a task with p position and m task coordinates."""
    c = ([("K_Pw", m), ("K_Dw", m), ("g_W", 1), ("wso_on", 1),
          ("g_dis", 1), ("J_n", n), ("q_start", n), ("q_final", n), ("T_blend", 1), ("null_ref", 1),
          ("vel_mode", 1), ("g_v", 1), ("tau_max", n), ("Ts", 1), ("cond_max", 1), ("damping", 1)]
         + ([("K_P", n), ("K_I", n), ("K_D", n)] if kind == "pid" else
            [("K_P", n), ("K_D", n), ("g_N", 1)])
         + limits.limit_layout(n))
    s = [("w", n), ("eta_W", m), ("xi_d", n), ("z" if kind == "pid" else "xi_N", n)]
    y = [("x", p), ("e_x", m), ("xd", m), ("q_cmd", n), ("xdd_dis_hat", m), ("tau_dis_hat", n),
         ("qdd_ref_work", n), ("qdd_ref_null", n), ("qdd_dis_hat", n), ("cond_JJT", 1)]
    return {"c": c, "s": s, "y": y, "r": r_layout(n, p, m)}


# -- orientation ---------------------------------------------------------------------
def rotation_log(Re):
    """Rotation vector theta a of a rotation matrix Re (SX 3 x 3), |theta| <= pi.

    Away from pi: theta a = theta / sin(theta) vee(Re - Re^T) / 2, with the series
    1 + theta^2/6 + 7 theta^4/360 near 0. Near pi (cos theta < LOG_SWITCH) the axis comes
    from the symmetric part, (Re + Re^T)/2 - cos(theta) I = (1 - cos theta) a a^T (its
    column with the largest diagonal entry), its sign from vee(Re - Re^T), so the result
    is the shortest rotation and continuous up to pi itself. No NaN at 0 or at pi.
    """
    tr = Re[0, 0] + Re[1, 1] + Re[2, 2]
    c = ca.fmin(ca.fmax((tr - 1) * 0.5, -1), 1)
    v = ca.vertcat(Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]) * 0.5
    s = ca.norm_2(v)
    theta = ca.atan2(s, c)
    ratio = ca.if_else(theta < 1e-3, 1 + theta**2 * (1 / 6) + theta**4 * (7 / 360),
                       theta / ca.fmax(s, 1e-300))
    B = (Re + Re.T) * 0.5 - c * ca.SX.eye(3)
    k0 = ca.if_else(B[0, 0] >= B[1, 1], 0, 1)
    d01 = ca.fmax(B[0, 0], B[1, 1])
    use2 = B[2, 2] > d01
    col = ca.if_else(use2, B[:, 2], ca.if_else(k0 < 0.5, B[:, 0], B[:, 1]))
    dkk = ca.if_else(use2, B[2, 2], d01)
    a = col * reciprocal(ca.sqrt(ca.fmax((1 - c) * dkk, 1e-300)))
    sign = ca.if_else(ca.dot(a, v) < 0, -1, 1)
    return ca.if_else(c < LOG_SWITCH, theta * sign * a, ratio * v)


# -- resolution ----------------------------------------------------------------------------
def _inv2(A):
    """Inverse of a 2 x 2 SX matrix (J J^T of a planar arm), by the adjugate."""
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    return ca.vertcat(ca.horzcat(A[1, 1], -A[0, 1]), ca.horzcat(-A[1, 0], A[0, 0])) / det


def gram(J):
    """J J^T (m x m, symmetric) from the m (m + 1) / 2 products of rows of J on and below
    the diagonal, mirrored (``ca.mtimes(J, J.T)`` computes all m^2: for the pose task's
    6 x 7 J, 15 dot products of 7 twice). Used for m > 2; the planar laws (m = 2, one
    product more) keep ``ca.mtimes``, and so their generated C."""
    m = J.shape[0]
    rows = [J[i, :] for i in range(m)]
    dots = {(i, j): ca.dot(rows[i], rows[j]) for i in range(m) for j in range(i + 1)}
    return ca.vertcat(*[ca.horzcat(*[dots[max(i, j), min(i, j)] for j in range(m)])
                        for i in range(m)])


def condition_number(JJT):
    """cond(J J^T) of a 2 x 2 J J^T (planar arm), exact: the ratio of its closed-form
    eigenvalues."""
    tr, det = JJT[0, 0] + JJT[1, 1], JJT[0, 0] * JJT[1, 1] - JJT[0, 1] ** 2
    disc = ca.sqrt(ca.fmax(tr**2 / 4 - det, 0))
    return (tr / 2 + disc) / ca.fmax(tr / 2 - disc, 1e-300)


def frobenius_sq(A):
    """||A||_F^2 of a symmetric m x m A (SX, or nested lists as :func:`ldl_inverse` gives),
    from its upper triangle: sum_i A_ii^2 + 2 sum_{i<j} A_ij^2."""
    m = len(A) if isinstance(A, list) else A.shape[0]
    at = (lambda i, j: A[i][j]) if isinstance(A, list) else (lambda i, j: A[i, j])
    return sum((at(i, j) ** 2 * (1 if i == j else 2) for i in range(m) for j in range(i, m)),
               ca.SX(0))


def frobenius_cond_sq(JJT, factor):
    """kappa_F^2 = ||A||_F^2 ||A^-1||_F^2 of A = J J^T (m > 2), A^-1 from the LDL^T
    ``factor`` of A (:func:`ldl_inverse`).

    For A symmetric positive definite with eigenvalues lambda_1 >= ... >= lambda_m > 0,
    ||A||_F = sqrt(sum lambda_i^2) lies in [lambda_1, sqrt(m) lambda_1] and ||A^-1||_F in
    [1/lambda_m, sqrt(m)/lambda_m], so cond(A) <= kappa_F <= m cond(A): an upper bound
    on the 2-norm condition number, never below it (docs/controller.md, step 6). An
    exactly singular A gives inf or NaN.
    """
    return frobenius_sq(JJT) * frobenius_sq(ldl_inverse(factor))


def resolution(J, JJT, cond_max, damping):
    """(solve, cond) of step 6: solve is b -> J^T (J J^T + lambda^2 I)^-1 b, the
    resolution (8) of a task acceleration b (m/s^2, rad/s^2) into a joint acceleration
    (rad/s^2), damped with lambda^2 = damping^2 (m^2) once the condition estimate cond of
    J J^T (dimensionless) exceeds cond_max.

    m = 2: cond is cond(J J^T) exactly (:func:`condition_number`), the inverse by the
    adjugate. m > 2: cond = kappa_F = ||J J^T||_F ||(J J^T)^-1||_F
    (:func:`frobenius_cond_sq`, cond(J J^T) <= kappa_F <= m cond(J J^T)) from the LDL^T
    factorisation of J J^T, compared squared with cond_max^2, so that the switch does not
    wait for its square root; a NaN (an exactly singular J J^T) damps and is recorded as
    inf. The solve then
    factorises J J^T + lambda^2 I (lambda^2 = 0 or damping^2), its pivots' reciprocals
    once each, every other use a product (:func:`~derive.sx.ldl_factor`).
    """
    m = JJT.shape[0]
    if m == 2:
        cond = condition_number(JJT)
        lam2 = ca.if_else(cond > cond_max, damping ** 2, 0)
        inv = _inv2(JJT + lam2 * ca.SX.eye(2))
        return (lambda b: ca.mtimes(J.T, ca.mtimes(inv, b))), cond
    kappa2 = frobenius_cond_sq(JJT, ldl_factor(JJT, products=True))
    lam2 = ca.if_else(kappa2 <= cond_max ** 2, 0, damping ** 2)
    factor = ldl_factor(JJT + lam2 * ca.SX.eye(m), products=True)
    # recorded: kappa_F, and inf for a NaN or inf kappa_F^2 (a singularity.action = "stop"
    # compares it with cond_max in the loop, where a NaN would never stop)
    cond = ca.if_else(kappa2 <= DBL_MAX, ca.sqrt(kappa2), ca.inf)
    return (lambda b: ca.mtimes(J.T, ldl_apply(factor, b))), cond


def resolve(J, JJT, lam2):
    """The (damped) pseudo-inverse as a function: b -> J^T (J J^T + lam2 I)^-1 b (8)."""
    m = JJT.shape[0]
    if m == 2:
        inv = _inv2(JJT + lam2 * ca.SX.eye(2))
        return lambda b: ca.mtimes(J.T, ca.mtimes(inv, b))
    factor = ldl_factor(JJT + lam2 * ca.SX.eye(m))
    return lambda b: ca.mtimes(J.T, ldl_apply(factor, b))


def null_projector(J, solve):
    """v -> N v = v - J+ (J v), N = I - J+ J applied without forming it (two products and
    one m x m solve instead of n)."""
    return lambda v: v - solve(ca.mtimes(J, v))


# -- the task ----------------------------------------------------------------------------
def task_map(gen, task: str):
    """(x, J_t, R) of a task as SX of gen.q: position x (2 or 3), task Jacobian J_t (m x n),
    tip rotation R (pose) or None."""
    p = gen.f.shape[0]
    if task == "position":
        return gen.f, gen.J[:p, :], None
    return gen.f, gen.J, gen.sx(gen.chain.pose())[:3, :3]


# -- the law -------------------------------------------------------------------------------
def add_controller(gen, kind: str, task: str) -> None:
    """The sampled controller of docs/controller.md, steps 1-9, for one task."""
    n, q, dq, p = gen.n, gen.q, gen.dq, gen.p
    x_sx, J_sx, R_sx = task_map(gen, task)
    pm, m = x_sx.shape[0], J_sx.shape[0]
    fk_f = ca.Function("fk", [q, p], [x_sx])
    J_f = ca.Function("J", [q, p], [J_sx])
    R_f = ca.Function("Rt", [q, p], [R_sx]) if R_sx is not None else None
    g_f = ca.Function("g", [q, p], [gen.g])
    lay = layouts(kind, n, pm, m)
    c = ca.SX.sym("c", layout_size(lay["c"]))
    s = ca.SX.sym("s", layout_size(lay["s"]))
    r = ca.SX.sym("r", layout_size(lay["r"]))
    t = ca.SX.sym("t")
    C, X, Rv = split(c, lay["c"]), split(s, lay["s"]), split(r, lay["r"])
    x_cmd, R_cmd, xd_cmd, xdd_cmd = task_command(Rv, pm, m)
    Ts = C["Ts"]

    # 1. velocity
    dq_u = ca.if_else(C["vel_mode"] > 0.5, C["g_v"] * (q - X["w"]), dq)
    w_next = X["w"] + Ts * C["g_v"] * (q - X["w"])
    # 2. kinematics (6): task position, task error, task velocity
    x, J = fk_f(q, p), J_f(q, p)
    e_x = x_cmd - x
    if R_f is not None:
        e_x = ca.vertcat(e_x, rotation_log(ca.mtimes(R_cmd, R_f(q, p).T)))
    xd = ca.mtimes(J, dq_u)
    # 3. joint command: the quintic blend or r's, with its velocity and acceleration
    q_cmd, qd_cmd, qdd_cmd = null_command(Rv, C, t)
    # 4. work-space PD (15) with the command's acceleration as feedforward
    xdd_ref = C["K_Pw"] * e_x + C["K_Dw"] * (xd_cmd - xd) + xdd_cmd
    # 5. work-space observer (12)
    xdd_dis_hat = C["wso_on"] * (X["eta_W"] - C["g_W"] * xd)
    u_x = xdd_ref + xdd_dis_hat
    eta_next = X["eta_W"] + Ts * C["g_W"] * (u_x + C["g_W"] * xd - X["eta_W"])
    # 6. resolution (8), (12): damped J^T (J J^T + lambda^2 I)^-1 once the estimate of
    # cond(J J^T) exceeds cond_max
    JJT = gram(J) if m > 2 else ca.mtimes(J, J.T)  # the planar laws as they were
    solve, cond = resolution(J, JJT, C["cond_max"], C["damping"])
    # 7. null space, with the limit term N dU_L/dq (+0.0 outside the margins, derive/limits.py)
    # resolved with the work-space acceleration in one solve: qdd_ref = Jp u_x + (... - N
    # dU_L/dq) = Jp (u_x + J dU_L/dq) + (... - dU_L/dq), so Jp J dU_L/dq is in qdd_ref_work
    e = q_cmd - q
    grad_L = limits.gradient(q, C)
    qdd_ref_work = solve(u_x + ca.mtimes(J, grad_L))
    if kind == "pid":  # (31), J_vn = I, with the command's feedforward, minus dU_L/dq
        qdd_ref_null = (C["K_P"] * e + C["K_I"] * X["z"] + C["K_D"] * (qd_cmd - dq_u) + qdd_cmd
                        - grad_L)
        null_next = X["z"] + Ts * (e * limits.integrator_gate(q, C))
        qdd_dis_hat = ca.SX.zeros(n)
    else:  # (32) with the null-space observer; its input N (... - dU_L/dq) is N (... - N dU_L/dq)
        # for the undamped N (N N = N)
        N = null_projector(J, solve)  # held at its current value
        Ndq = N(dq_u)
        qdd_dis_hat = X["xi_N"] - C["g_N"] * Ndq
        qdd_ref_null = C["K_P"] * e + C["K_D"] * (qd_cmd - dq_u) + qdd_dis_hat + qdd_cmd - grad_L
        null_next = X["xi_N"] + Ts * C["g_N"] * (N(qdd_ref_null) + C["g_N"] * Ndq - X["xi_N"])
    # 8. (14)
    qdd_ref = qdd_ref_work + qdd_ref_null
    # 9. joint disturbance observer
    Jn_dq = C["J_n"] * dq_u
    tau_dis_hat = X["xi_d"] - C["g_dis"] * Jn_dq
    tau = ca.fmin(ca.fmax(C["J_n"] * qdd_ref + tau_dis_hat, -C["tau_max"]), C["tau_max"])
    xi_d_next = X["xi_d"] + Ts * C["g_dis"] * (tau + C["g_dis"] * Jn_dq - X["xi_d"])

    law = f"{kind}_{task}"
    s_next = ca.vertcat(w_next, eta_next, xi_d_next, null_next)
    diag = ca.vertcat(x, e_x, xd, q_cmd, xdd_dis_hat, tau_dis_hat, qdd_ref_work, qdd_ref_null,
                      qdd_dis_hat, cond)
    gen.add(f"{law}_step", [("t", t), ("q", q), ("dq", dq), ("s", s), ("r", r), ("p", p), ("c", c)],
            [("tau", tau), ("s_next", s_next), ("y", diag)],
            f"one sampling period of the {NAMES[kind]} controller, task {task} (m = {m}; "
            "docs/controller.md)")
    add_initial_state(gen, kind, task, law, J_f, g_f, c, C)
    gen.layouts[law] = lay


def add_initial_state(gen, kind: str, task: str, law: str, J_f, g_f, c, C) -> None:
    """``<law>_init``: the controller state at rest-consistent values for (q, dq): the
    velocity filter at q, the work-space observer's eta_W = g_W J dq, the joint observer's
    xi_d = g_dis J_n dq + g(q) (tau_dis_hat = g(q) at rest) and the null-space state (the
    PID's integral 0; the observer's xi_N = g_N N dq)."""
    n, q, dq, p = gen.n, gen.q, gen.dq, gen.p
    J0 = J_f(q, p)
    if kind == "pid":
        null0 = ca.SX.zeros(n)
    else:
        null0 = C["g_N"] * null_projector(J0, resolve(J0, ca.mtimes(J0, J0.T), 0))(dq)
    s0 = ca.vertcat(q, C["g_W"] * ca.mtimes(J0, dq), C["g_dis"] * C["J_n"] * dq + g_f(q, p), null0)
    gen.add(f"{law}_init", [("q", q), ("dq", dq), ("p", p), ("c", c)], [("s", s0)],
            f"rest-consistent initial state of the {NAMES[kind]} controller, task {task}")
