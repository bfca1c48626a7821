"""Numeric checks of the chapter's identities on every generated robot (``make derive``).

The planar arms are also proven symbolically (:mod:`derive.identities`); for a
URDF chain, whose kinematics are numbers from the file, the same identities are
checked here at seeded random states and physically valid random parameters, on
the very CasADi expressions that become the C. Derivatives come from CasADi's
algorithmic differentiation (exact, not finite differences), independent of the
SymPy derivatives used by the generated code.

Checked: S + S^T = 0; (2); (3); passivity d/dt(1/2 dq^T R dq + U) = dq^T tau along
(1); (28) as the derivative of (27) along (23); and, against the Lagrangian
formulation (R the Hessian of the kinetic energy T in dq, g = dU/dq, C from the
Christoffel symbols of that R), that the generated R, g and h = C dq + g are the
same functions. :class:`~derive.identities.IdentityError` names the first failure.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from sympy.core.parameters import distribute

from .identities import IdentityError
from .lagrangian import kinetic_energy, potential_energy

POINTS = 6          # random states per check
RTOL = 1e-9         # relative to the scale of the terms compared


def kinetic_energy_sx(gen):
    """T = sum_i 1/2 m_i |v_i|^2 + 1/2 w_i^T I_i w_i as SX, J: the chain's closed form if it
    has one (the planar arm), else summed with v_i = d p_c,i/dt by CasADi's forward
    derivative of the centre of mass p_c,i along dq and w_i = J_w,i dq (the same sum as
    :func:`derive.lagrangian.kinetic_energy_sum`, whose SymPy Jacobians of the centres of
    mass took most of the checks' time, docs/performance.md)."""
    chain, sx, q, dq = gen.chain, gen.sx, gen.q, gen.dq
    if hasattr(chain, "kinetic_energy"):
        return sx(kinetic_energy(chain))
    T = ca.SX(0)
    for i in range(chain.n_bodies):
        v = ca.jtimes(sx(chain.com_position(i)), q, dq)
        w = ca.mtimes(sx(chain.angular_velocity_jacobian(i)), dq)
        T += sx(chain.mass(i)) * ca.dot(v, v) / 2 + ca.mtimes([w.T, sx(chain.inertia(i)), w]) / 2
    return T


def lagrangian_reference(gen):
    """(R_L, g_L, h_L) as SX: R_L = Hessian of T in dq, g_L = dU/dq, h_L = C_L dq + g_L."""
    chain, q, dq = gen.chain, gen.q, gen.dq
    with distribute(False):
        T, U = kinetic_energy_sx(gen), gen.sx(potential_energy(chain))
    R, _ = ca.hessian(T, dq)
    g = ca.gradient(U, q)
    n = gen.n
    dR = [ca.jacobian(R[:, k], q) for k in range(n)]  # dR[k][i, j] = dR_ik/dq_j
    C = ca.SX.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sum((dR[j][k, i] + dR[i][k, j] - dR[j][i, k]) * dq[i] / 2 for i in range(n))
    return R, g, ca.mtimes(C, dq) + g


def _residuals(gen) -> dict:
    """name -> (residual SX, scale SX) of every identity, as functions of (q, dq, tau, p, c)."""
    q, dq, tau, p = gen.q, gen.dq, gen.tau, gen.p
    M, sx = gen.model, gen.sx
    R, g, U, h = (sx(x) for x in (M.R, M.g, M.U, M.h))
    S, Rdot = gen.S, gen.Rdot  # the generated ones (Generator.velocity_terms)
    quad = ca.mtimes([dq.T, R, dq])
    qdd = gen.qdd_fn(q, dq, tau, p)
    E = quad / 2 + U
    R_L, g_L, h_L = lagrangian_reference(gen)
    out = {
        "S + S^T = 0 (skew-symmetry)": (S + S.T, ca.norm_inf(S)),
        "(2) S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T]":
            (ca.mtimes(S, dq) - (ca.mtimes(Rdot, dq) - ca.gradient(quad, q)) / 2,
             ca.norm_inf(ca.mtimes(Rdot, dq))),
        "Rdot = dR/dt": (Rdot - ca.reshape(ca.jtimes(ca.vec(R), q, dq), gen.n, gen.n),
                         ca.norm_inf(Rdot)),
        "(3) dq^T S dq = 0": (ca.mtimes([dq.T, S, dq]), ca.norm_inf(S) * ca.sumsqr(dq)),
        "passivity d/dt(dq^T R dq/2 + U) = dq^T tau along (1)":
            (ca.jtimes(E, ca.vertcat(q, dq), ca.vertcat(dq, qdd)) - ca.dot(dq, tau),
             ca.norm_1(dq * tau) + ca.norm_1(dq * h)),
        "R equals the Hessian of the kinetic energy": (R - R_L, ca.norm_inf(R)),
        "g equals dU/dq": (g - g_L, ca.norm_inf(g) + 1),
        "h equals C dq + g (Christoffel symbols of the Lagrangian R)": (h - h_L, ca.norm_inf(h) + 1),
        "(1) R qdd + h = tau": (ca.mtimes(R, qdd) + h - tau, ca.norm_inf(tau) + ca.norm_inf(h)),
    }
    return out


def check_numeric(gen, seed: int = 0) -> list[str]:
    """Evaluate every identity at POINTS seeded random states; raise IdentityError if one fails.

    Returns the names of the checks with their worst relative residual.
    """
    res = _residuals(gen)
    args = [gen.q, gen.dq, gen.tau, gen.p]
    rng = np.random.default_rng(seed)
    worst = dict.fromkeys(res, 0.0)
    fns = {k: ca.Function("chk", args, [r, s]) for k, (r, s) in res.items()}
    tpid = next((f for f in gen.functions if f.name().endswith("_tpid_out")), None)
    worst["(28) dS/dt along (23)"] = 0.0
    for _ in range(POINTS):
        p = np.concatenate([gen.chain.sample_params(rng),  # the rigid arm (1): no drive terms
                            np.zeros(gen.p.shape[0] - len(gen.chain.params))])
        x = [rng.uniform(-np.pi, np.pi, gen.n), rng.uniform(-2, 2, gen.n),
             rng.uniform(-20, 20, gen.n), p]
        for k, f in fns.items():
            r, s = f(*x)
            worst[k] = max(worst[k], float(np.max(np.abs(np.array(r)))) / max(float(s), 1e-300))
        n = gen.n
        c = np.concatenate([rng.uniform(-1, 1, n), rng.uniform(10, 100, 3 * n), [rng.uniform(1, 5)],
                            # limits +-2 rad, margins 0.5-1.5 rad: U_L acts on some joints
                            np.full(n, -2.0), np.full(n, 2.0), rng.uniform(0.5, 1.5, n),
                            rng.uniform(10, 100, n)])
        y = np.array(tpid(np.concatenate([rng.normal(size=n), x[0], x[1]]), p, c)).ravel()
        dS_ad, dS28 = y[n + 1], y[n + 2]
        worst["(28) dS/dt along (23)"] = max(worst["(28) dS/dt along (23)"],
                                             abs(dS_ad - dS28) / (abs(dS28) + 1))
    for k, w in worst.items():
        if not w <= RTOL:
            raise IdentityError(f"{gen.model_id}: {k} does not hold numerically "
                                f"(relative residual {w:.3g} > {RTOL:g})")
    return [f"{k} (numeric, worst {w:.1e})" for k, w in worst.items()]
