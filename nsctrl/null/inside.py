"""What a run did inside its joint-limit margins (docs/interpretation.md section 7).

A joint is *inside its margin* at a sample when it is nearer than its margin delta to one
of its position limits. A run whose task can only be done with a joint there shows it
here: which joint, how near it came to the limit, for how long and when (nothing is
silent). The closest approach per joint is :func:`nsctrl.metrics.compute_metrics`'s
``limit_margin_rad``.
"""

from __future__ import annotations

import numpy as np


def distance_to_limits(q, lower, upper) -> np.ndarray:
    """Distance of each joint to its nearer position limit, (N, n) rad (< 0 outside)."""
    q = np.asarray(q, float)
    return np.minimum(q - np.asarray(lower, float), np.asarray(upper, float) - q)


def inside_metrics(t, q, lower, upper, margin, names) -> dict:
    """Time spent inside the margin per joint and the joint that spent the longest there.

    Parameters
    ----------
    t : array (N,), s
        Sample times (equally spaced: each sample stands for one spacing).
    q : array (N, n), rad
    lower, upper : arrays of n floats, rad
        Position limits (inf where none: such a joint is never inside).
    margin : array of n floats, rad
        The scenario's ``[null] limit_margin``.
    names : sequence of str
        Joint labels (as :func:`nsctrl.metrics.joint_labels`).

    Returns
    -------
    dict
        ``time_inside_margin_s`` (dict per joint, s: samples inside times the spacing),
        ``inside_margin_interval_s`` (dict, joints that were inside: [first, last] s),
        ``deepest_in_margin_rad`` (dict, those joints: largest penetration delta - d),
        ``inside_margin_joint`` (str or None: the joint with the longest time inside) and
        ``inside_margin`` (bool: any joint was inside at any sample).
    """
    t = np.asarray(t, float)
    d = distance_to_limits(q, lower, upper)
    margin = np.asarray(margin, float)
    inside = d < margin
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    total = inside.sum(axis=0) * dt
    m = {"time_inside_margin_s": {names[j]: float(total[j]) for j in range(d.shape[1])}}
    hit = [j for j in range(d.shape[1]) if inside[:, j].any()]
    m["inside_margin_interval_s"] = {names[j]: [float(t[inside[:, j]][0]), float(t[inside[:, j]][-1])]
                                     for j in hit}
    m["deepest_in_margin_rad"] = {names[j]: float(np.max(margin[j] - d[:, j])) for j in hit}
    m["inside_margin_joint"] = names[int(np.argmax(total))] if hit else None
    m["inside_margin"] = bool(hit)
    return m
