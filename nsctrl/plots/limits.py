"""Joint-limit avoidance figures (docs/interpretation.md section 7): each joint's distance
to its nearer position limit against time, with the margin and half the margin marked."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..null.inside import distance_to_limits
from .common import CONTROLLER_TITLES, controller_title


def plot_limit_distance(ax, result, lower, upper, margin=None, names=None):
    """Distance of each joint to its nearer position limit over time (rad).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``q``, ``controller``).
    lower, upper : sequence of float
        Position limits per joint, rad (a joint without finite limits is left out).
    margin : float or sequence of float, optional
        The limit margin delta: drawn dotted, delta/2 dashed (the bound panda-limits holds).
    names : sequence of str, optional
        Joint labels (default q1..qn).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``: one line per joint (its closest approach in the legend), the region below
        0 (beyond a limit) shaded red.
    """
    d = distance_to_limits(result.q, lower, upper)
    n = d.shape[1]
    names = list(names) if names is not None else [f"q{j + 1}" for j in range(n)]
    for j in range(n):
        if np.all(np.isfinite(d[:, j])):
            ax.plot(result.t, d[:, j], color=f"C{j}", label=f"{names[j]}: min {d[:, j].min():.3g} rad")
    if margin is not None:
        m = float(np.min(margin))
        ax.axhline(m, color="k", linestyle=":", linewidth=1, label=f"margin delta = {m:g} rad")
        ax.axhline(m / 2, color="k", linestyle="--", linewidth=1, label="delta / 2")
    low = min(0.0, float(np.nanmin(d[np.isfinite(d)]))) - 0.1
    ax.axhspan(-1e3, 0.0, color="C3", alpha=0.15, linewidth=0, label="beyond a limit")
    ax.set_ylim(low, min(float(np.nanmax(d[np.isfinite(d)])), 1.5))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance to the nearer limit (rad)")
    ax.set_title(controller_title(result))
    ax.legend(fontsize=6, loc="upper right", ncol=2)
    return ax


def figure_limit_comparison(runs: dict, lower, upper, margin, names=None) -> Figure:
    """A grid of :func:`plot_limit_distance`: rows ``"without"``/``"with"`` avoidance, one
    column per controller; ``runs`` maps (row, controller) to a result."""
    rows = list(dict.fromkeys(r for r, _ in runs))
    cols = list(dict.fromkeys(c for _, c in runs))
    fig = Figure(figsize=(5.5 * len(cols), 3.6 * len(rows)), constrained_layout=True)
    axes = np.atleast_2d(fig.subplots(len(rows), len(cols), sharex=True, sharey=True, squeeze=False))
    for i, row in enumerate(rows):
        for k, col in enumerate(cols):
            ax = plot_limit_distance(axes[i, k], runs[row, col], lower, upper,
                                     margin if row == "with" else None, names)
            ax.set_title(f"{CONTROLLER_TITLES.get(col, col)}, {row} avoidance")
    lows = [distance_to_limits(r.q, lower, upper) for r in runs.values()]
    axes[0, 0].set_ylim(min(0.0, min(float(d[np.isfinite(d)].min()) for d in lows)) - 0.1, 1.5)
    return fig
