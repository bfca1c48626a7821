"""Figures of a study: maps of the simulated outcome over two swept fields, with the
conditions of ``[check]`` (Assumptions 1-4 and the joint DOB's limits, nsctrl.analysis)
drawn over them, so that what the sufficient conditions promise and what the
simulation does can be compared cell by cell; and, for Monte-Carlo studies such as
``robustness``, the share of each outcome per sweep and controller
(:func:`plot_outcome_shares`) and the distributions of metrics over the runs, the
controllers side by side (:func:`plot_distributions`).

The ``plot_*`` functions draw on a given :class:`matplotlib.axes.Axes` and return it;
:func:`figure_map` builds a whole figure, :func:`save_figures` writes a study's. As
nsctrl.plots: the object-oriented API only, nothing shown.

A map's axes are the cells' values; an axis whose values span more than a decade
(or that the study made a log grid) is drawn in log10 of its values, so that the
lines between cells are interpolated as the grid was made. The condition lines are
the 0-level of the log10 of a ratio per cell, interpolated linearly between the
cell centres: Assumptions 3-4 hold where an alpha exists, alpha_max / alpha_min >= 1
((25) and (26)); a DOB limit where g_dis / limit = 1.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter

__all__ = ["OUTCOME_COLOURS", "grid", "plot_outcome_map", "plot_conditions", "plot_metric_map",
           "figure_map", "metric_values", "plot_outcome_shares", "plot_distributions",
           "figure_outcomes", "figure_distributions", "save_figures"]

OUTCOME_COLOURS = {"settled": "#5aae61", "unsettled": "#f1b040", "diverged": "#d6604d",
                   "stopped": "#969696"}
#: Condition lines: (column, label, line style, colour).
LINES = [
    ("alpha", "Assumptions 3-4: an alpha exists (robot R(q), loop (23))", "-", "k"),
    ("alpha_acc", "Assumptions 3-4 with J_vn = I (the controller (31))", "--", "k"),
    ("check.dob_observer_ratio", "DOB limit, observer alone: Ts g_dis rho(J_n R^-1) = 2", "--", "#2166ac"),
    ("check.dob_loop_ratio", "DOB limit, whole sampled loop linearised", "-", "#2166ac"),
]


def _log_axis(values: np.ndarray) -> bool:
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
        log = (_log_axis(xs), _log_axis(ys))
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


def _edges(c: np.ndarray) -> np.ndarray:
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _padded(tx, ty, z):
    """Cell-centre data extended, linearly, by one ring at the outer cell edges, so that the
    lines run to the border of the map."""
    ex, ey = _edges(tx), _edges(ty)
    z = np.pad(z, 1, mode="reflect", reflect_type="odd") if min(z.shape) > 1 else np.pad(z, 1, mode="edge")
    z[0], z[-1] = (z[0] + z[1]) / 2, (z[-1] + z[-2]) / 2  # half a cell out, not a whole one
    z[:, 0], z[:, -1] = (z[:, 0] + z[:, 1]) / 2, (z[:, -1] + z[:, -2]) / 2
    return np.concatenate([ex[:1], tx, ex[-1:]]), np.concatenate([ey[:1], ty, ey[-1:]]), z


def _hatch(ax, tx, ty, mask, hatch: str) -> None:
    """Hatch the cells where ``mask`` is true."""
    if mask.any():
        ax.pcolor(_edges(tx), _edges(ty), np.ma.masked_where(~mask, np.ones(mask.shape)),
                  hatch=hatch, facecolor="none", edgecolor="k", linewidth=0.0, alpha=None)


def _format_axes(ax, x_label: str, y_label: str, log) -> None:
    power = FuncFormatter(lambda v, _: f"$10^{{{v:g}}}$" if float(v).is_integer() else "")
    for axis, is_log, label in ((ax.xaxis, log[0], x_label), (ax.yaxis, log[1], y_label)):
        if is_log:
            axis.set_major_formatter(power)
        axis.set_label_text(label + (" (log)" if is_log else ""))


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
    ax.pcolormesh(_edges(tx), _edges(ty), codes, cmap=ListedColormap(list(OUTCOME_COLOURS.values())),
                  vmin=-0.5, vmax=len(names) - 0.5, edgecolors="white", linewidth=0.3)
    _format_axes(ax, x_label or x, y_label or y, log)
    return ax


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
            _hatch(ax, tx, ty, z <= 0, "////")
            handles.append(Patch(facecolor="none", edgecolor="k", hatch="////",
                                 label="Assumptions 3-4 hold (an alpha exists)"))
        if z.min() < 0 < z.max():
            ax.contour(*_padded(tx, ty, z), levels=[0], colors=colour, linestyles=style, linewidths=1.6)
            handles.append(Line2D([], [], color=colour, linestyle=style, label=label))
        else:
            side = "every cell inside" if z.max() <= 0 else "every cell beyond"
            handles.append(Line2D([], [], color="none", label=f"{label}: {side}"))
    if "check.proposition1" in table:
        held = table["check.proposition1"].fillna(False).to_numpy(bool)[cell]
        if held.any():
            _hatch(ax, tx, ty, held, "xx")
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
    mesh = ax.pcolormesh(_edges(tx), _edges(ty), z, cmap=cmap, edgecolors="white", linewidth=0.3)
    _format_axes(ax, x_label or x, y_label or y, log)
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
        log = tuple(g if g is not None else _log_axis(np.unique(part[c].to_numpy(float)))
                    for g, c in zip(guess, (spec.x, spec.y)))
        plot_outcome_map(left, part, spec.x, spec.y, xl, yl, log)
        _, drawn = plot_conditions(left, part, spec.x, spec.y, log)
        handles.update({h.get_label(): h for h in drawn})
        counts = ", ".join(f"{int((part['outcome'] == o).sum())} {o}" for o in OUTCOME_COLOURS
                           if (part["outcome"] == o).any())
        left.set_title(f"{name}: simulated outcome ({counts})", fontsize=10)
        _, mesh = plot_metric_map(right, part, spec.x, spec.y, spec.metric, xl, yl, log)
        plot_conditions(right, part, spec.x, spec.y, log)
        fig.colorbar(mesh, ax=right, label=f"log10 of {spec.metric} (largest entry)", pad=0.02)
        right.set_title(f"{name}: {spec.metric} at the end (grey: diverged or stopped)", fontsize=10)
        notes += _assumption_notes(part, name)
    outcome = [Patch(color=c, label=o) for o, c in OUTCOME_COLOURS.items()]
    fig.legend(handles=outcome + list(handles.values()), loc="lower center", ncol=3, fontsize=8.5,
               frameon=False, bbox_to_anchor=(0.5, 0.45 / (height + 2.2)))
    where = f"over {region} configurations of the base run" if region else "over each run's configurations"
    fig.suptitle(f"{study.name}, sweep {spec.sweep!r}: Assumptions 1-4 and the DOB limits per run "
                 f"(nsctrl.analysis, {where})", fontsize=11)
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


# --------------------------------------------------------------------------
# Monte-Carlo studies: outcome shares and distributions, controllers side by side
# --------------------------------------------------------------------------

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


def _controller_colour(name: str, order: list) -> str:
    return CONTROLLER_COLOURS.get(name) or _OTHER_COLOURS[order.index(name) % len(_OTHER_COLOURS)]


def _metric_unit(metric: str) -> str:
    stem = metric.split(".")[0]
    return next((u for suffix, u in (("_m", "m"), ("_rad", "rad"), ("_s", "s"), ("_Nm", "N m"))
                 if stem.endswith(suffix)), "")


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


def _order(table, sweeps=(), controllers=None) -> tuple[list, list]:
    present = list(dict.fromkeys(table["sweep"]))
    chosen = [s for s in sweeps if s in present] if sweeps else present
    names = list(controllers) if controllers else list(dict.fromkeys(table["controller"]))
    return chosen, names


def _late(part) -> str:
    """What the unsettled runs of ``part`` left outside their band, most often first:
    ``"; outside: ry 35, rx 30"`` (from the runs' reasons)."""
    if "reason" not in part:
        return ""
    counts: dict = {}
    for reason in part.loc[part["outcome"] == "unsettled", "reason"].dropna():
        for signal in str(reason).rsplit(": ", 1)[-1].split(", "):
            counts[signal] = counts.get(signal, 0) + 1
    ranked = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))
    return ("; outside: " + ", ".join(f"{k} {v}" for k, v in ranked[:4])) if ranked else ""


def plot_outcome_shares(ax, table, sweeps=(), controllers=None):
    """Per sweep and controller a horizontal bar of the share of each outcome
    (:data:`OUTCOME_COLOURS`), with the count of settled runs (the success rate) and, for
    the unsettled ones, how often each signal was outside its 2 % band at the end.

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
    chosen, names = _order(table, sweeps, controllers)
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
            ax.text(101.5, y, f"{settled}/{n} settled ({100.0 * settled / n:.0f} %)" + _late(part),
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
    chosen, names = _order(table, sweeps, controllers)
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
            colour = _controller_colour(name, names)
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
    handles = [Patch(facecolor=_controller_colour(n, names), alpha=0.6, label=f"{n}: {CONTROLLER_NAMES.get(n, n)}")
               for n in names]
    fig.legend(handles=handles, loc="upper center", ncol=len(names), fontsize=9.5, frameon=False,
               bbox_to_anchor=(0.5, y))


def figure_outcomes(study, table, spec) -> Figure:
    """The outcome shares of ``spec.sweeps`` (default all), one bar per sweep and controller."""
    chosen, names = _order(table, spec.sweeps)
    bars = sum(1 for s in chosen for n in names
               if ((table["sweep"] == s) & (table["controller"] == n)).any())
    height = 1.3 + 0.28 * bars + 0.17 * len(chosen)
    fig = Figure(figsize=(10.0, height), dpi=100)
    ax = fig.subplots()
    fig.subplots_adjust(left=0.17, right=0.64, top=1 - 0.55 / height, bottom=0.55 / height)
    plot_outcome_shares(ax, table, chosen, names)
    total = ", ".join(f"{n} {int(((table['controller'] == n) & (table['outcome'] == 'settled')).sum())}"
                      f"/{int((table['controller'] == n).sum())}" for n in names)
    fig.suptitle(f"{study.name}: outcome of every run (settled = every axis and tracked joint in its "
                 f"2 % band at the end)\nsettled in all: {total}", fontsize=10)
    return fig


def figure_distributions(study, table, spec) -> Figure:
    """One panel per metric of ``spec.metrics``, two columns: the distributions over the
    runs of each sweep, the controllers side by side (:func:`plot_distributions`)."""
    chosen, names = _order(table, spec.sweeps)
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


def save_figures(prepared, table, out, fmt: str = "png") -> list:
    """Write each figure of the study as ``<out>/<name>.<fmt>``; the paths."""
    from pathlib import Path

    from ..io import save_figure

    study = prepared.study
    region = None
    if study.check is not None and study.check.region == "base" and prepared.base.region is not None:
        region = len(prepared.base.region)
    paths = []
    for spec in study.figures:
        path = Path(out) / f"{spec.name}.{fmt}"
        if spec.kind == "outcomes":
            fig = figure_outcomes(study, table, spec)
        elif spec.kind == "distributions":
            fig = figure_distributions(study, table, spec)
        else:
            fig = figure_map(study, table, spec, region)
        save_figure(fig, path)
        paths.append(path)
    return paths
