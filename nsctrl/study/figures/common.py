"""What the figure modules of a study share: the outcome colours, the cells of a map,
its axes, the sweeps and controllers in table order, a metric per row.
"""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import FuncFormatter

__all__ = ["OUTCOME_COLOURS", "STABLE", "log_axis", "grid", "edges", "padded", "hatch", "format_axes",
           "metric_values", "table_order"]

#: The outcomes (nsctrl.study.outcome.OUTCOMES) and their colours: greens where the loop
#: settles or still approaches, orange where it is unstable, red where it ran away.
OUTCOME_COLOURS = {"settled": "#5aae61", "converging": "#c2e699", "unstable": "#f1963f",
                   "diverged": "#c0392b", "stopped": "#969696"}
#: The outcomes on the stable side of a map's simulated edge.
STABLE = ("settled", "converging")


def log_axis(values: np.ndarray) -> bool:
    return bool(np.all(values > 0) and values.max() / values.min() > 10)


def grid(table, x: str, y: str, log: tuple[bool, bool] | None = None):
    """The cells of a map: sorted x and y values (log10 where ``log``), and an index array
    ``cell[j, i]`` of the table row at (x_i, y_j).

    Raises
    ------
    ValueError
        If a cell has no run or more than one.
    """
    xs, ys = np.unique(table[x].to_numpy(float)), np.unique(table[y].to_numpy(float))
    if log is None:
        log = (log_axis(xs), log_axis(ys))
    ix = np.searchsorted(xs, table[x].to_numpy(float))
    iy = np.searchsorted(ys, table[y].to_numpy(float))
    cell = np.full((len(ys), len(xs)), -1)
    counts = np.zeros_like(cell)
    np.add.at(counts, (iy, ix), 1)
    if np.any(counts != 1):
        raise ValueError(f"a map of {x} and {y} needs one run per cell, found {counts.min()} to {counts.max()}")
    cell[iy, ix] = np.arange(len(table))
    tx = np.log10(xs) if log[0] else xs
    ty = np.log10(ys) if log[1] else ys
    return tx, ty, cell, log


def edges(c: np.ndarray) -> np.ndarray:
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def padded(tx, ty, z):
    """Cell-centre data extended, linearly, by one ring at the outer cell edges, so that the
    lines run to the border of the map."""
    ex, ey = edges(tx), edges(ty)
    z = np.pad(z, 1, mode="reflect", reflect_type="odd") if min(z.shape) > 1 else np.pad(z, 1, mode="edge")
    z[0], z[-1] = (z[0] + z[1]) / 2, (z[-1] + z[-2]) / 2  # half a cell out, not a whole one
    z[:, 0], z[:, -1] = (z[:, 0] + z[:, 1]) / 2, (z[:, -1] + z[:, -2]) / 2
    return np.concatenate([ex[:1], tx, ex[-1:]]), np.concatenate([ey[:1], ty, ey[-1:]]), z


def hatch(ax, tx, ty, mask, hatch: str) -> None:
    """Hatch the cells where ``mask`` is true."""
    if mask.any():
        ax.pcolor(edges(tx), edges(ty), np.ma.masked_where(~mask, np.ones(mask.shape)),
                  hatch=hatch, facecolor="none", edgecolor="k", linewidth=0.0, alpha=None)


def format_axes(ax, x_label: str, y_label: str, log) -> None:
    power = FuncFormatter(lambda v, _: f"$10^{{{v:g}}}$" if float(v).is_integer() else "")
    for axis, is_log, label in ((ax.xaxis, log[0], x_label), (ax.yaxis, log[1], y_label)):
        if is_log:
            axis.set_major_formatter(power)
        axis.set_label_text(label + (" (log)" if is_log else ""))


def metric_values(table, metric: str) -> np.ndarray:
    """A metric per row: its column, or for a group such as ``final_joint_error_rad``
    (columns ``final_joint_error_rad.q1``, ...) the largest of its entries; NaN where a
    run has none (it did not reach its end).

    Raises
    ------
    ValueError
        If the table has no such metric.
    """
    columns = [c for c in table.columns if c == metric or c.startswith(metric + ".")]
    if not columns:
        raise ValueError(f"no metric {metric!r} in the table")
    values = table[columns].to_numpy(float)
    with np.errstate(invalid="ignore"):
        largest = np.where(np.isnan(values), -np.inf, values).max(axis=1)
    return np.where(np.isneginf(largest), np.nan, largest)


def table_order(table, sweeps=(), controllers=None) -> tuple[list, list]:
    present = list(dict.fromkeys(table["sweep"]))
    chosen = [s for s in sweeps if s in present] if sweeps else present
    names = list(controllers) if controllers else list(dict.fromkeys(table["controller"]))
    return chosen, names


