"""Figures of Monte-Carlo studies such as ``robustness``: the distributions of metrics
over the runs of each sweep, the controllers side by side (:func:`plot_distributions`,
:func:`figure_distributions`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .common import metric_values, table_order

__all__ = ["CONTROLLER_COLOURS", "CONTROLLER_NAMES", "METRIC_TITLES", "controller_colour",
           "plot_distributions", "figure_distributions"]

#: Colours and names of the controllers in the outcome and distribution figures.
CONTROLLER_COLOURS = {"pid": "#3b6fb6", "nso": "#c8553d"}
CONTROLLER_NAMES = {"pid": "null-space PID (31)", "nso": "null-space observer (32)"}
_OTHER_COLOURS = ("#5e8c31", "#7b4f9d", "#8c6d31", "#3d9a9a")

#: Panel titles of the metrics the robustness studies show (others: the metric's name).
METRIC_TITLES = {
    "final_work_error_m": "final position error |x - x_cmd|",
    "final_orientation_error_rad": "final orientation error",
    "final_joint_error_rad": "final null-space joint error",
    "peak_work_deviation_after_disturbance_m": "peak position error from the disturbance start on",
    "peak_orientation_deviation_after_disturbance_rad": "peak orientation error from the disturbance start on",
    "peak_joint_deviation_after_disturbance_rad": "peak null-space joint error from the disturbance start on",
    "peak_work_deviation_after_reach_m": "peak position error after the reach time",
    "rms_null_error_rad": "RMS null-space joint error",
}


def controller_colour(name: str, order: list) -> str:
    return CONTROLLER_COLOURS.get(name) or _OTHER_COLOURS[order.index(name) % len(_OTHER_COLOURS)]


def _metric_unit(metric: str) -> str:
    stem = metric.split(".")[0]
    return next((u for suffix, u in (("_m", "m"), ("_rad", "rad"), ("_s", "s"), ("_Nm", "N m"))
                 if stem.endswith(suffix)), "")


def plot_distributions(ax, table, metric: str, sweeps=(), controllers=None, log: bool | None = None):
    """The distribution of ``metric`` over the runs of each sweep, one box per controller
    side by side: the box from the 25th to the 75th percentile, the line the median, the
    whiskers the smallest and the largest value (the worst case), every run a dot; a
    sweep of one run per controller is a diamond. Runs without the metric (diverged or
    stopped) are left out and counted below the axis.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    table : pandas.DataFrame
    metric : str
        A metric column, or a group (its largest entry, :func:`metric_values`).
    sweeps, controllers : sequence of str, optional
        As for :func:`plot_outcome_shares`; the sweeps go left to right.
    log : bool, optional
        A log scale (default: where the positive values span more than a decade).

    Returns
    -------
    matplotlib.axes.Axes
    """
    chosen, names = table_order(table, sweeps, controllers)
    values = metric_values(table, metric)
    finite = values[np.isfinite(values)]
    if log is None:
        positive = finite[finite > 0]
        log = bool(positive.size and positive.max() / positive.min() > 10)
    floor = finite[finite > 0].min() if log and (finite > 0).any() else None
    width = 0.8 / len(names)
    jitter = np.random.default_rng(0)
    missing = []
    for i, sweep in enumerate(chosen):
        for j, name in enumerate(names):
            mask = (table["sweep"] == sweep).to_numpy() & (table["controller"] == name).to_numpy()
            v = values[mask]
            if not mask.any():
                continue
            if np.isnan(v).any():
                missing.append(f"{sweep}, {name}: {int(np.isnan(v).sum())} of {int(mask.sum())} runs")
            v = v[np.isfinite(v)]
            if log and floor is not None:
                v = np.maximum(v, floor)
            x = i + (j - (len(names) - 1) / 2) * width
            colour = controller_colour(name, names)
            if len(v) > 1:
                box = ax.boxplot([v], positions=[x], widths=width * 0.78, whis=(0, 100), showfliers=False,
                                 patch_artist=True, manage_ticks=False)
                for patch in box["boxes"]:
                    patch.set(facecolor=colour, alpha=0.30, edgecolor=colour)
                for part in ("whiskers", "caps"):
                    for line in box[part]:
                        line.set(color=colour, linewidth=1.0)
                for line in box["medians"]:
                    line.set(color=colour, linewidth=2.0)
                ax.scatter(x + jitter.uniform(-0.28, 0.28, len(v)) * width, v, s=5, color=colour,
                           alpha=0.55, linewidths=0, zorder=3)
            elif len(v) == 1:
                ax.scatter([x], v, marker="D", s=28, color=colour, zorder=3)
    if log:
        ax.set_yscale("log")
    ax.set_xticks(range(len(chosen)), chosen, fontsize=9)
    ax.set_xlim(-0.6, len(chosen) - 0.4)
    ax.grid(axis="y", which="major", alpha=0.3)
    unit = _metric_unit(metric)
    ax.set_ylabel((unit or metric) + (" (log scale)" if log else ""), fontsize=9)
    group = [c.split(".", 1)[1] for c in table.columns if c.startswith(metric + ".")]
    title = METRIC_TITLES.get(metric, metric)
    if group:
        title += f" ({'largest of ' + ', '.join(group) if len(group) > 1 else group[0]})"
    ax.set_title(title + (f", {unit}" if unit else ""), fontsize=10)
    if missing:
        ax.text(0.0, -0.16, "no value (diverged or stopped): " + "; ".join(missing), transform=ax.transAxes,
                fontsize=7.5, va="top")
    return ax


def _controller_legend(fig, names: list, y: float) -> None:
    handles = [Patch(facecolor=controller_colour(n, names), alpha=0.6, label=f"{n}: {CONTROLLER_NAMES.get(n, n)}")
               for n in names]
    fig.legend(handles=handles, loc="upper center", ncol=len(names), fontsize=9.5, frameon=False,
               bbox_to_anchor=(0.5, y))


def figure_distributions(study, table, spec) -> Figure:
    """One panel per metric of ``spec.metrics``, two columns: the distributions over the
    runs of each sweep, the controllers side by side (:func:`plot_distributions`)."""
    chosen, names = table_order(table, spec.sweeps)
    rows = (len(spec.metrics) + 1) // 2
    cols = 1 if len(spec.metrics) == 1 else 2
    height = 3.5 * rows + 1.0
    fig = Figure(figsize=(6.4 * cols, height), dpi=100)
    axes = fig.subplots(rows, cols, squeeze=False)
    fig.subplots_adjust(left=0.07, right=0.98, top=1 - 0.95 / height, bottom=0.45 / height,
                        wspace=0.2, hspace=0.42)
    for ax, metric in zip(axes.flat, spec.metrics):
        plot_distributions(ax, table, metric, chosen, names)
    for ax in list(axes.flat)[len(spec.metrics):]:
        ax.set_visible(False)
    start = ""
    if "disturbance_start_s" in table and table["disturbance_start_s"].notna().any():
        starts = np.unique(table["disturbance_start_s"].dropna().to_numpy(float))
        start = f"; disturbance start t = {', '.join(f'{v:g}' for v in starts)} s"
    fig.suptitle(f"{study.name}: distributions over the runs of each sweep (box: quartiles and median; "
                 f"whiskers: best and worst run; dots: every run{start})", fontsize=10.5,
                 y=1 - 0.12 / height)
    _controller_legend(fig, names, 1 - 0.42 / height)
    return fig


