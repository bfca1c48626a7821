"""Maps of a study: the outcome of each run over two swept fields, the simulated
stability edge (where the runs stop settling or converging and turn unstable or
diverge), and the conditions of ``[check]`` (Assumptions 1-4 and the joint DOB's
limits, nsctrl.analysis) drawn over them, so that what the sufficient conditions
promise and what the simulation does can be compared cell by cell.

A map's axes are the cells' values; an axis whose values span more than a decade
(or that the study made a log grid) is drawn in log10 of its values, so that the
lines between cells are interpolated as the grid was made. The condition lines are
the 0-level of the log10 of a ratio per cell, interpolated linearly between the
cell centres: Assumptions 3-4 hold where an alpha exists, alpha_max / alpha_min >= 1
((25) and (26)); a DOB limit where g_dis / limit = 1. The simulated edge is the
0.5-level of the stable indicator (1 for settled or converging) interpolated alike.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .common import OUTCOME_COLOURS, STABLE, edges, format_axes, grid, hatch, log_axis, padded

__all__ = ["LINES", "plot_outcome_map", "plot_edge", "plot_conditions", "plot_metric_map", "figure_map"]


#: Condition lines: (column, label, line style, colour).
LINES = [
    ("alpha", "Assumptions 3-4: an alpha exists (robot R(q), loop (23))", "-", "k"),
    ("alpha_acc", "Assumptions 3-4 with J_vn = I (the controller (31))", "--", "k"),
    ("check.dob_observer_ratio", "DOB limit, observer alone: Ts g_dis rho(J_n R^-1) = 2", "--", "#2166ac"),
    ("check.dob_loop_ratio", "DOB limit, whole sampled loop linearised", "-", "#2166ac"),
]


def plot_outcome_map(ax, table, x: str, y: str, x_label: str | None = None,
                     y_label: str | None = None, log=None):
    """The outcome of each run as a coloured cell (:data:`OUTCOME_COLOURS`).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    table : pandas.DataFrame
        One row per cell: the ``x`` and ``y`` columns and ``outcome``.
    x, y : str
        The columns of the map's axes.
    x_label, y_label : str, optional
        Axis labels (default the column names).
    log : (bool, bool), optional
        Draw an axis in log10 of its values (default: where they span over a decade).

    Returns
    -------
    matplotlib.axes.Axes
    """
    tx, ty, cell, log = grid(table, x, y, log)
    names = list(OUTCOME_COLOURS)
    codes = np.array([names.index(o) for o in table["outcome"]])[cell]
    ax.pcolormesh(edges(tx), edges(ty), codes, cmap=ListedColormap(list(OUTCOME_COLOURS.values())),
                  vmin=-0.5, vmax=len(names) - 0.5, edgecolors="white", linewidth=0.3)
    format_axes(ax, x_label or x, y_label or y, log)
    return ax


#: The simulated edge: (label, colour, line width).
EDGE = ("simulated edge: settled or converging | unstable, diverged or stopped", "#d01c8b", 2.6)


def plot_edge(ax, table, x: str, y: str, log=None):
    """The simulated stability edge: the 0.5-level of 1 (settled or converging) or 0 (the
    other outcomes) per cell, between the cell centres.

    Returns
    -------
    (matplotlib.axes.Axes, list)
        ``ax`` and the legend handle (a text-only entry where every cell is on one side).
    """
    tx, ty, cell, log = grid(table, x, y, log)
    z = table["outcome"].isin(STABLE).to_numpy(float)[cell]
    label, colour, width = EDGE
    if z.min() < 0.5 < z.max():
        ax.contour(*padded(tx, ty, z), levels=[0.5], colors=colour, linewidths=width)
        return ax, [Line2D([], [], color=colour, linewidth=width, label=label)]
    side = "every cell stable" if z.min() >= 0.5 else "no cell stable"
    return ax, [Line2D([], [], color="none", label=f"simulated edge: {side}")]


def _ratio_field(table, key: str) -> np.ndarray | None:
    """log10 of the ratio whose 0-level is the line ``key`` (> 0: beyond the limit or
    outside the assumptions), clipped to +-6."""
    if key in ("alpha", "alpha_acc"):
        top = "check.alpha_max_torque" if key == "alpha" else "check.alpha_max_acceleration"
        if top not in table or table[top].isna().all():
            return None
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.log10(table["check.alpha_min"].to_numpy(float) / table[top].to_numpy(float))
    else:
        if key not in table or table[key].isna().all():
            return None
        with np.errstate(divide="ignore"):
            r = np.log10(table[key].to_numpy(float))
    return np.clip(np.nan_to_num(r, nan=6.0, posinf=6.0, neginf=-6.0), -6.0, 6.0)


def plot_conditions(ax, table, x: str, y: str, log=None):
    """The lines of the ``check.*`` columns over a map (see the module's docstring), the
    cells where Assumptions 3-4 hold hatched, those where all of 1-4 hold cross-hatched.

    Returns
    -------
    (matplotlib.axes.Axes, list)
        ``ax`` and legend handles for what was drawn; a line whose
        ratio does not change sides on the map is not drawn but named in the list as
        a text-only entry.
    """
    tx, ty, cell, log = grid(table, x, y, log)
    handles = []
    for key, label, style, colour in LINES:
        r = _ratio_field(table, key)
        if r is None:
            continue
        z = r[cell]
        if key == "alpha":
            hatch(ax, tx, ty, z <= 0, "////")
            handles.append(Patch(facecolor="none", edgecolor="k", hatch="////",
                                 label="Assumptions 3-4 hold (an alpha exists)"))
        if z.min() < 0 < z.max():
            ax.contour(*padded(tx, ty, z), levels=[0], colors=colour, linestyles=style, linewidths=1.6)
            handles.append(Line2D([], [], color=colour, linestyle=style, label=label))
        else:
            side = "every cell inside" if z.max() <= 0 else "every cell beyond"
            handles.append(Line2D([], [], color="none", label=f"{label}: {side}"))
    if "check.proposition1" in table:
        held = table["check.proposition1"].fillna(False).to_numpy(bool)[cell]
        if held.any():
            hatch(ax, tx, ty, held, "xx")
            handles.append(Patch(facecolor="none", edgecolor="k", hatch="xx",
                                 label="Assumptions 1-4 all hold (Proposition 1)"))
    return ax, handles


def plot_metric_map(ax, table, x: str, y: str, metric: str, x_label: str | None = None,
                    y_label: str | None = None, log=None):
    """log10 of a metric per cell (a group such as ``final_joint_error_rad``: the largest of
    its entries); runs without it (diverged, stopped) in grey.

    Returns
    -------
    (matplotlib.axes.Axes, matplotlib.collections.QuadMesh)
        ``ax`` and the mesh, for a colour bar.
    """
    tx, ty, cell, log = grid(table, x, y, log)
    columns = [c for c in table.columns if c == metric or c.startswith(metric + ".")]
    if not columns:
        raise ValueError(f"no metric {metric!r} in the table")
    values = table[columns].to_numpy(float)
    largest = np.where(np.isnan(values), -np.inf, values).max(axis=1)
    with np.errstate(divide="ignore"):
        v = np.log10(np.where(np.isneginf(largest), np.nan, largest))
    z = np.ma.masked_invalid(v[cell])
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad=OUTCOME_COLOURS["stopped"])
    mesh = ax.pcolormesh(edges(tx), edges(ty), z, cmap=cmap, edgecolors="white", linewidth=0.3)
    format_axes(ax, x_label or x, y_label or y, log)
    return ax, mesh


#: Units of the scenario fields a map names, by the field's last key (nsctrl/scenarios/paper.toml).
UNITS = {"K_P": "1/s²", "K_I": "1/s³", "K_D": "1/s", "g_dis": "rad/s", "g_W": "rad/s", "g_N": "rad/s",
         "g_v": "rad/s", "duration": "s", "Ts": "s", "blend_time": "s", "x_cmd": "m", "xd_cmd": "m/s",
         "q_cmd": "rad", "q": "rad", "dq": "rad/s", "lengths": "m", "masses": "kg", "inertias": "kg m²",
         "com": "m", "gravity": "m/s²", "J_n": "kg m²", "damping": "m"}


def _label(study, sweep: str, field: str) -> str:
    """A field, the others its axis sets to the same value and its unit:
    ``controllers.pid.K_P[0] (= [3]), 1/s²``."""
    axis = next(a for s in study.sweeps if s.name == sweep for a in s.axes if field in a.fields)
    stem = field.split("[")[0]
    others = [f[len(stem):] if f.startswith(stem + "[") else f for f in axis.fields if f != field]
    unit = UNITS.get(stem.rsplit(".", 1)[-1])
    return field + (f" (= {', '.join(others)})" if others else "") + (f", {unit}" if unit else "")


def _axis_log(study, sweep: str, field: str) -> bool | None:
    axis = next(a for s in study.sweeps if s.name == sweep for a in s.axes if field in a.fields)
    return axis.spec[3] == "log" if axis.kind == "grid" else None


def figure_map(study, table, spec, region: int | None = None) -> Figure:
    """The map ``spec`` (a FigureSpec) of ``table``: per controller a row of two panels, the
    outcome with the conditions over it, and ``spec.metric`` with the same lines."""
    rows = table[table["sweep"] == spec.sweep]
    controllers = list(dict.fromkeys(rows["controller"]))
    xl, yl = _label(study, spec.sweep, spec.x), _label(study, spec.sweep, spec.y)
    guess = (_axis_log(study, spec.sweep, spec.x), _axis_log(study, spec.sweep, spec.y))
    height = 5.0 * len(controllers)
    fig = Figure(figsize=(13.0, height + 2.2), dpi=100)
    axes = fig.subplots(len(controllers), 2, squeeze=False)
    fig.subplots_adjust(left=0.07, right=0.97, top=1 - 0.55 / (height + 2.2), bottom=1.9 / (height + 2.2),
                        wspace=0.22, hspace=0.35)
    handles: dict = {}
    notes = []
    for (left, right), name in zip(axes, controllers):
        part = rows[rows["controller"] == name].reset_index(drop=True)
        log = tuple(g if g is not None else log_axis(np.unique(part[c].to_numpy(float)))
                    for g, c in zip(guess, (spec.x, spec.y)))
        plot_outcome_map(left, part, spec.x, spec.y, xl, yl, log)
        _, drawn = plot_conditions(left, part, spec.x, spec.y, log)
        _, edge = plot_edge(left, part, spec.x, spec.y, log)
        handles.update({h.get_label(): h for h in edge + drawn})
        counts = ", ".join(f"{int((part['outcome'] == o).sum())} {o}" for o in OUTCOME_COLOURS
                           if (part["outcome"] == o).any())
        left.set_title(f"{name}: simulated outcome ({counts})", fontsize=10)
        _, mesh = plot_metric_map(right, part, spec.x, spec.y, spec.metric, xl, yl, log)
        plot_conditions(right, part, spec.x, spec.y, log)
        plot_edge(right, part, spec.x, spec.y, log)
        fig.colorbar(mesh, ax=right, label=f"log10 of {spec.metric} (largest entry)", pad=0.02)
        right.set_title(f"{name}: {spec.metric} at the end (grey: diverged or stopped)", fontsize=10)
        notes += _assumption_notes(part, name)
    outcome = [Patch(color=c, label=o) for o, c in OUTCOME_COLOURS.items()]
    fig.legend(handles=outcome + list(handles.values()), loc="lower center", ncol=3, fontsize=8.5,
               frameon=False, bbox_to_anchor=(0.5, 0.45 / (height + 2.2)))
    where = f"over {region} configurations of the base run" if region else "over each run's configurations"
    fig.suptitle(f"{study.name}, sweep {spec.sweep!r}: simulated outcome and edge against Assumptions 1-4 "
                 f"and the DOB limits per run (nsctrl.analysis, {where})", fontsize=11)
    if notes:
        fig.text(0.5, 0.01, "\n".join(notes), ha="center", va="bottom", fontsize=8.5)
    return fig


def _assumption_notes(part, name: str) -> list[str]:
    """What the hatching cannot show: assumptions that fail (or hold) in every cell."""
    if "check.assumption1" not in part or part["check.assumption1"].isna().all():
        return []
    always = [k for k in "1234" if not part[f"check.assumption{k}"].fillna(False).any()]
    if not always:
        return []
    text = ", ".join(always)
    held = int(part["check.proposition1"].fillna(False).sum())
    return [f"{name}: Assumption{'s' if len(always) > 1 else ''} {text} fail{'' if len(always) > 1 else 's'} "
            f"in every cell, so Assumptions 1-4 all hold in {held} of {len(part)} (Proposition 1 "
            f"covers {'none' if held == 0 else 'those'}); see python -m nsctrl.check for why"]


