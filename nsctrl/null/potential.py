"""The joint-limit potential U_L(q) in numbers (docs/interpretation.md section 7).

The generated laws evaluate the same expressions (derive/limits.py); this module gives
them to the analysis, the metrics and the tests, checks a scenario's margins against the
robot's position limits and packs the parameters the generated laws take.

For joint i, margin delta_i, gain K_L,i and limits [q_lower,i, q_upper,i]:
``p_lo = max(delta - (q - q_lower), 0)``, ``p_hi = max(delta - (q_upper - q), 0)``,
``U_L = sum K_L / 2 (p_lo^2 + p_hi^2)``, ``dU_L/dq = K_L (p_hi - p_lo)``,
``d^2 U_L/dq^2 = diag(K_L [p_lo > 0 or p_hi > 0])``. Units: rad, K_L as the controller's K_P.
"""

from __future__ import annotations

import numpy as np

#: Stands for an infinite limit and for "no margin" in the generated laws' inputs (finite).
BIG = 1e300


def spec_position_limits(spec) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits of a robot spec, rad (inf where none: a planar arm)."""
    lower, upper = spec.limits()[:2]
    return np.asarray(lower, float), np.asarray(upper, float)


def margin_problem(margin, lower, upper) -> str | None:
    """Why margins are impossible for these limits (None if they are fine).

    A margin must be finite and >= 0 (the scenario reader checks that) and at most half
    its joint's range, so that the two margins of a joint do not overlap.
    """
    half = (np.asarray(upper, float) - np.asarray(lower, float)) / 2
    for i, (d, h) in enumerate(zip(margin, half)):
        if d > h:
            return (f"margin {d:g} rad of joint {i + 1} is wider than half its range "
                    f"({h:.6g} rad): its two margins would overlap")
    return None


def penetrations(q, lower, upper, margin) -> tuple[np.ndarray, np.ndarray]:
    """(p_lo, p_hi) >= 0: how far q (..., n) is inside the lower and upper margins, rad."""
    q = np.asarray(q, float)
    return (np.maximum(np.asarray(margin) - (q - lower), 0.0),
            np.maximum(np.asarray(margin) - (upper - q), 0.0))


def potential(q, lower, upper, margin, gain) -> np.ndarray:
    """U_L(q) (scalar, or one per row of q), units of K_L times rad^2."""
    p_lo, p_hi = penetrations(q, lower, upper, margin)
    return np.sum(np.asarray(gain) / 2 * (p_lo**2 + p_hi**2), axis=-1)


def gradient(q, lower, upper, margin, gain) -> np.ndarray:
    """dU_L/dq (..., n), units of K_L times rad; 0 outside the margins."""
    p_lo, p_hi = penetrations(q, lower, upper, margin)
    return np.asarray(gain) * (p_hi - p_lo)


def hessian_diagonal(q, lower, upper, margin, gain) -> np.ndarray:
    """The diagonal of d^2 U_L/dq^2 (..., n): K_L on the joints inside a margin, else 0."""
    p_lo, p_hi = penetrations(q, lower, upper, margin)
    return np.where((p_lo > 0) | (p_hi > 0), np.asarray(gain, float), 0.0)


def limit_values(null, lower, upper) -> dict[str, np.ndarray]:
    """The blocks ``q_lower, q_upper, limit_margin, K_L`` of a generated law's parameters.

    Parameters
    ----------
    null : NullCommand
        The scenario's ``[null]`` (``limit_margin``, ``limit_gain``; None: no avoidance).
    lower, upper : array of n floats, rad
        The robot's position limits (inf where none).

    Notes
    -----
    Without avoidance the margin is -BIG and the gain 0: every penetration is then 0
    whatever q, also beyond a limit, and the laws are bit for bit those without the term.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    n = lower.size
    on = null.limit_margin is not None
    return {"q_lower": np.maximum(lower, -BIG), "q_upper": np.minimum(upper, BIG),
            "limit_margin": np.asarray(null.limit_margin, float) if on else np.full(n, -BIG),
            "K_L": np.asarray(null.limit_gain, float) if on else np.zeros(n)}
