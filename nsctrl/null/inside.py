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
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    return inside_summary(inside_extremes(t, q, lower, upper, margin), dt, names)


def inside_extremes(t, q, lower, upper, margin) -> dict:
    """What :func:`inside_summary` needs of samples (t, q) (arguments as :func:`inside_metrics`):
    per joint the samples inside its margin (``count``), the first and last time inside
    (``first``, ``last``, s, None if never) and the largest margin - distance (``deepest``,
    rad). The extremes of consecutive parts of a run combine by :func:`combine_inside`."""
    d = distance_to_limits(q, lower, upper)
    inside = d < np.asarray(margin, float)
    tj = [t[inside[:, j]] for j in range(d.shape[1])]
    return {"count": inside.sum(axis=0), "first": [float(a[0]) if a.size else None for a in tj],
            "last": [float(a[-1]) if a.size else None for a in tj],
            "deepest": np.max(np.asarray(margin, float) - d, axis=0)}


def combine_inside(a: dict | None, b: dict) -> dict:
    """The :func:`inside_extremes` of part a followed by part b (a None: b alone)."""
    if a is None:
        return b
    return {"count": a["count"] + b["count"],
            "first": [x if x is not None else y for x, y in zip(a["first"], b["first"])],
            "last": [y if y is not None else x for x, y in zip(a["last"], b["last"])],
            "deepest": np.max(np.stack([a["deepest"], b["deepest"]]), axis=0)}


def inside_summary(ext: dict, dt: float, names) -> dict:
    """The entries of :func:`inside_metrics` from a run's :func:`inside_extremes` and its
    sample spacing dt (s)."""
    total = ext["count"] * dt
    m = {"time_inside_margin_s": {names[j]: float(total[j]) for j in range(len(total))}}
    hit = [j for j in range(len(total)) if ext["count"][j] > 0]
    m["inside_margin_interval_s"] = {names[j]: [ext["first"][j], ext["last"][j]] for j in hit}
    m["deepest_in_margin_rad"] = {names[j]: float(ext["deepest"][j]) for j in hit}
    m["inside_margin_joint"] = names[int(np.argmax(total))] if hit else None
    m["inside_margin"] = bool(hit)
    return m
