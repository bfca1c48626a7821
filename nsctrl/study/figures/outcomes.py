"""The outcome-share figure of a study: per sweep and controller, the share of each
outcome (:func:`plot_outcome_shares`, :func:`figure_outcomes`).
"""

from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .common import OUTCOME_COLOURS, table_order

__all__ = ["plot_outcome_shares", "figure_outcomes"]


OUTSIDE = "outside the band: "


def _late(part) -> str:
    """What the runs of ``part`` that did not settle left outside their band, most often
    first: ``"; outside: ry 35, rx 30"`` (from the runs' reasons, nsctrl.study.outcome)."""
    if "reason" not in part:
        return ""
    counts: dict = {}
    for reason in part.loc[part["outcome"] != "settled", "reason"].dropna():
        reason = str(reason)
        if not reason.startswith(OUTSIDE):
            continue
        for signal in reason[len(OUTSIDE):].split(";", 1)[0].split(", "):
            counts[signal] = counts.get(signal, 0) + 1
    ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    return ("; outside: " + ", ".join(f"{k} {v}" for k, v in ranked[:4])) if ranked else ""


def plot_outcome_shares(ax, table, sweeps=(), controllers=None):
    """Per sweep and controller a horizontal bar of the share of each outcome
    (:data:`OUTCOME_COLOURS`), with the count of settled runs (the success rate), the
    counts of the other outcomes and, for the runs that did not settle, how often each
    signal was outside its band at the end.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    table : pandas.DataFrame
        The study's table (``sweep``, ``controller``, ``outcome``).
    sweeps : sequence of str, optional
        The sweeps, top to bottom (default: all, in table order).
    controllers : sequence of str, optional
        Default: those of the table, in table order.

    Returns
    -------
    matplotlib.axes.Axes
    """
    chosen, names = table_order(table, sweeps, controllers)
    ticks, labels, y = [], [], 0.0
    for sweep in chosen:
        for name in names:
            part = table[(table["sweep"] == sweep) & (table["controller"] == name)]
            n = len(part)
            if n == 0:
                continue
            left = 0.0
            for outcome, colour in OUTCOME_COLOURS.items():
                share = 100.0 * float((part["outcome"] == outcome).sum()) / n
                if share:
                    ax.barh(y, share, left=left, height=0.8, color=colour, edgecolor="white", linewidth=0.5)
                left += share
            settled = int((part["outcome"] == "settled").sum())
            others = "".join(f", {k} {o}" for o in OUTCOME_COLOURS
                             if o != "settled" and (k := int((part["outcome"] == o).sum())))
            ax.text(101.5, y, f"{settled}/{n} settled ({100.0 * settled / n:.0f} %)" + others + _late(part),
                    va="center", fontsize=8.5)
            ticks.append(y)
            labels.append(f"{sweep}: {name}")
            y += 1.0
        y += 0.6
    ax.set_yticks(ticks, labels, fontsize=9)
    ax.set_ylim(y - 0.6 - 0.5, -0.5)
    ax.set_xlim(0.0, 100.0)
    ax.set_xlabel("share of the sweep's runs (%)")
    present = [o for o in OUTCOME_COLOURS if (table["outcome"] == o).any()]
    ax.legend(handles=[Patch(color=OUTCOME_COLOURS[o], label=o) for o in present], loc="upper left",
              bbox_to_anchor=(1.0, -0.06), fontsize=8.5, frameon=False)
    return ax


def figure_outcomes(study, table, spec) -> Figure:
    """The outcome shares of ``spec.sweeps`` (default all), one bar per sweep and controller."""
    chosen, names = table_order(table, spec.sweeps)
    bars = sum(1 for s in chosen for n in names
               if ((table["sweep"] == s) & (table["controller"] == n)).any())
    height = 1.3 + 0.28 * bars + 0.17 * len(chosen)
    fig = Figure(figsize=(10.0, height), dpi=100)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.17, right=0.64, top=1 - 0.55 / height, bottom=0.55 / height)
    plot_outcome_shares(ax, table, chosen, names)
    total = ", ".join(f"{n} {int(((table['controller'] == n) & (table['outcome'] == 'settled')).sum())}"
                      f"/{int((table['controller'] == n).sum())}" for n in names)
    fig.suptitle(f"{study.name}: outcome of every run (settled = every axis and tracked joint in its band, "
                 f"2 % of its step or its noise floor,\nover the last window; docs/studies.md) settled in all: "
                 f"{total}", fontsize=10)
    return fig


