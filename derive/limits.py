"""Joint-limit avoidance in the null space: the potential U_L(q), its gradient and the
integrator gate (docs/interpretation.md section 7).

For joint i with limits q_lower,i < q_upper,i, margin delta_i >= 0 and gain K_L,i >= 0,
the penetrations into the two margins are

    p_lo,i = max(delta_i - (q_i - q_lower,i), 0),    p_hi,i = max(delta_i - (q_upper,i - q_i), 0)

and the potential is

    U_L(q) = sum_i K_L,i / 2 (p_lo,i^2 + p_hi,i^2).

It is zero while every joint is farther than delta_i from both limits, continuously
differentiable everywhere (p^2 has the derivative 2 p dp, which is 0 where p = 0), convex,
with the gradient dU_L/dq_i = K_L,i (p_hi,i - p_lo,i) (continuous, piecewise linear) and
the Hessian diag(K_L,i) on the joints inside their margins (0 elsewhere). With
delta_i <= (q_upper,i - q_lower,i) / 2 (the scenario reader enforces it) at most one of the
two penetrations of a joint is positive.

Everything here is written so that, outside the margins, the value the laws add is an
exact +0.0 and is *subtracted* (x - (+0.0) is x bit for bit, also for x = -0.0), and
the integrator's gate is an exact 1.0 (e * 1.0 is e): the laws are then bit for bit those
without the term. A margin of -NO_MARGIN (what nsctrl passes when a scenario has no
``[null] limit_margin``) keeps every penetration 0 whatever q.

Units: q, delta rad (m for a prismatic joint); K_L in the units of the controller's K_P
(1/s^2 for the null-space laws (31), (32), N m/rad for the torque-level PID (20)); U_L
in those units times rad^2 (rad^2/s^2 or J).
"""

from __future__ import annotations

import casadi as ca

def limit_layout(n: int) -> list[tuple[str, int]]:
    """The parameter blocks of the limit term: ``q_lower, q_upper, limit_margin, K_L`` (n each)."""
    return [("q_lower", n), ("q_upper", n), ("limit_margin", n), ("K_L", n)]


def penetrations(q, C):
    """(p_lo, p_hi): how far each joint is inside its lower and its upper margin (>= 0, rad).

    Parameters
    ----------
    q : SX (n)
        Joint positions, rad.
    C : dict of SX
        The split parameter vector with the blocks of :func:`limit_layout`.
    """
    p_lo = ca.fmax(C["limit_margin"] - (q - C["q_lower"]), 0)
    p_hi = ca.fmax(C["limit_margin"] - (C["q_upper"] - q), 0)
    return p_lo, p_hi


def potential(q, C):
    """U_L(q) = sum_i K_L,i / 2 (p_lo,i^2 + p_hi,i^2), the limit potential (scalar SX)."""
    p_lo, p_hi = penetrations(q, C)
    return ca.sum1(C["K_L"] / 2 * (p_lo**2 + p_hi**2))


def gradient(q, C):
    """dU_L/dq = K_L (p_hi - p_lo) (n), exactly +0.0 outside the margins.

    The null-space laws subtract it, projected by N, from their acceleration (31), (32)
    (a push of K_L p away from the nearer limit); the torque-level PID (20) from its torque.
    """
    p_lo, p_hi = penetrations(q, C)
    return C["K_L"] * (p_hi - p_lo)


def integrator_gate(q, C):
    """1 while every joint is outside its margins, else 0: the integral of (19) is
    frozen for every joint while one is inside (conditional integration).

    Frozen so that the integral K_I z of (31) cannot wind up against the limit term while
    a posture command asks for a joint inside the margin, be it that joint's own command
    or, through the self-motion, another joint's: z keeps the value it had when the first
    joint entered its margin and the arm settles where K_P e + K_I z balances K_L p (the
    gain ordering of docs/interpretation.md section 7). An exact 1.0 outside the margins.
    """
    p_lo, p_hi = penetrations(q, C)
    return 1 - (ca.sum1(p_lo + p_hi) > 0)
