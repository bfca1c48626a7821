"""Assumptions 1-4 with the limit potential U_L (docs/interpretation.md section 7).

With limit avoidance the torque law (20) becomes ``tau = K_P e + K_I z - K_D dq - dU_L/dq``
and the Lyapunov candidate (27) gains U_L: ``S_L = S + U_L``. Along (23) its rate is (28)
plus one term, ``alpha e^T dU_L/dq(q)`` (the -dq^T dU_L/dq of the torque cancels the
+dq^T dU_L/dq of U_L's own rate, as the gravity torque cancels U's). U_L is convex, so
when q_cmd lies outside every margin (dU_L/dq(q_cmd) = 0)

    alpha e^T dU_L/dq(q) = -alpha (q - q_cmd)^T (dU_L/dq(q) - dU_L/dq(q_cmd)) <= 0,

and by the mean value theorem it equals -alpha e^T H_L e with H_L the Hessian of U_L
averaged over the segment from q_cmd to q (diag K_L on the part of the segment inside
the margins). Hence:

- Assumption 1: unchanged, plus K_L >= 0 (U_L convex and >= 0) and q_cmd outside every
  margin (then the equilibrium (K_I^-1 g(q_cmd), q_cmd, 0) and S_L there are unchanged);
- Assumption 2 (24): g(q) becomes g(q) + dU_L/dq(q); with q_cmd outside the margins this
  is implied by (24) itself (the added term is <= 0);
- Assumption 3 (25): K_P becomes K_P + H_L on the joints inside their margins: weaker;
- Assumption 4 (26): unchanged (U_L has no velocity term);
- (29), (30) bound (28) with U_L as they bound (28) without it.

The null-space PID (31) adds the priority rule: a joint whose command lies c inside its
margin settles, with its integral frozen (derive/limits.py), at the penetration
p = K_P c / (K_P + K_L) (plus K_I z_entry / (K_P + K_L)); it stays at least delta/2 from
its limit when K_L >= K_P (2 c / delta - 1), which :func:`limit_conditions` reports.
Units: rad, gains as the checked controller's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .potential import gradient, hessian_diagonal, penetrations, potential, spec_position_limits


@dataclass(frozen=True)
class LimitConditions:
    """Assumptions 1-4 of one PID with U_L over a region (see the module docstring).

    Attributes
    ----------
    cmd_outside : bool
        q_cmd is outside every margin (U_L(q_cmd) = 0, dU_L/dq(q_cmd) = 0).
    cmd_inside_joints : tuple of int
        0-based joints whose command lies inside their margin.
    required_K_L : dict of int to float
        For those joints: the K_L that keeps them delta/2 from their limit at rest.
    gain_ordering_holds : bool
        K_L >= required_K_L on each of them (True when there is none).
    inside_configurations : int
        Configurations of the region with some joint inside its margin.
    a2_margin, a2_margin_L : float, units of K_P times rad^2
        min over the region of e^T K_P e - 16 e^T g(q), and with g + dU_L/dq.
    a2_failures, a2_failures_L : int
    max_limit_term : float
        max over the region of e^T dU_L/dq(q) (<= 0 when q_cmd is outside the margins).
    a3_lo, a3_lo_L : float, 1/s
        The lower bound of alpha from (25) with K_P and, at the region's worst
        configuration, with K_P + H_L.
    lines : tuple of str
        The report, one line per finding.
    """

    cmd_outside: bool
    cmd_inside_joints: tuple
    required_K_L: dict
    gain_ordering_holds: bool
    inside_configurations: int
    a2_margin: float
    a2_margin_L: float
    a2_failures: int
    a2_failures_L: int
    max_limit_term: float
    a3_lo: float
    a3_lo_L: float
    lines: tuple


def _alpha_lo(K_P, K_I) -> float:
    ratio = np.divide(8 * K_I, 7 * K_P, out=np.full_like(K_I, np.inf), where=K_P > 0)
    return float(np.max(np.where(K_I > 0, ratio, 0.0), axis=-1).max())


def limit_conditions(scenario, robot, gains, region) -> LimitConditions | None:
    """Assumptions 1-4 with U_L for ``gains`` (K_P, K_I, K_D) over ``region`` (M, n) rad.

    None when the scenario has no ``[null] limit_margin``.
    """
    null = scenario.null
    if null.limit_margin is None:
        return None
    lo, hi = spec_position_limits(scenario.robot)
    args = (lo, hi, np.asarray(null.limit_margin), np.asarray(null.limit_gain))
    K_P, K_I = np.asarray(gains.K_P, float), np.asarray(gains.K_I, float)
    q_cmd = np.asarray(null.q_cmd, float)
    Q = np.atleast_2d(np.asarray(region, float))
    p_lo, p_hi = penetrations(q_cmd, *args[:3])
    inside_cmd = tuple(int(j) for j in np.flatnonzero((p_lo > 0) | (p_hi > 0)))
    delta, K_L = args[2], args[3]
    need = {j: float(K_P[j] * max(2 * (p_lo[j] + p_hi[j]) / delta[j] - 1, 0.0)) for j in inside_cmd}
    ordering = all(K_L[j] >= need[j] for j in inside_cmd)
    E = q_cmd - Q
    G = np.array([robot.g(q) for q in Q])
    GL = gradient(Q, *args)
    quad = np.einsum("ki,i,ki->k", E, K_P, E)
    m2, m2L = quad - 16 * np.einsum("ki,ki->k", E, G), quad - 16 * np.einsum("ki,ki->k", E, G + GL)
    term = np.einsum("ki,ki->k", E, GL)
    H = hessian_diagonal(Q, *args)
    inside = int(np.sum(H.any(axis=1) | (potential(Q, *args) > 0)))
    lo3 = _alpha_lo(K_P, K_I)
    lo3L = max(_alpha_lo(K_P + h, K_I) for h in H)
    lines = [
        f"limit avoidance: margins {_short(null.limit_margin)} rad, gain K_L {_short(null.limit_gain)}; "
        f"{inside} of the region's {len(Q)} configurations have a joint inside its margin",
        "  1: K_L >= 0 (U_L convex, >= 0); q_cmd " + (
            "outside every margin: the equilibrium and S_L there are those without U_L" if not inside_cmd
            else f"INSIDE the margin of joints {_joints(inside_cmd)}: the equilibrium moves"),
        f"  2: (24) with g + dU_L/dq: margin {m2L.min():.4g} ({int((m2L < 0).sum())} failures) against "
        f"{m2.min():.4g} ({int((m2 < 0).sum())}) without; max e^T dU_L/dq = {term.max():.3g} "
        + ("(<= 0: implied by (24))" if term.max() <= 0 else "(> 0: U_L adds to the gravity term)"),
        f"  3: (25) with K_P + H_L: alpha >= {lo3L:.4g} (without U_L: {lo3:.4g}); H_L = diag K_L "
        "on the joints inside their margins",
        "  4: (26) unchanged (U_L has no velocity term); (29), (30) bound (28) with U_L",
    ]
    if inside_cmd:
        lines.append("  priority: commands inside the margin need K_L >= " + ", ".join(
            f"{need[j]:.4g} (joint {j + 1})" for j in inside_cmd)
            + f" to stay delta/2 from the limit: {'holds' if ordering else 'NOT met'}")
    return LimitConditions(not inside_cmd, inside_cmd, need, ordering, inside, float(m2.min()),
                           float(m2L.min()), int((m2 < 0).sum()), int((m2L < 0).sum()),
                           float(term.max()), lo3, lo3L, tuple(lines))


def _short(values) -> str:
    v = list(values)
    return f"{v[0]:g}" if len(set(v)) == 1 else "(" + ", ".join(f"{x:g}" for x in v) + ")"


def _joints(indices) -> str:
    return ", ".join(str(i + 1) for i in indices)
