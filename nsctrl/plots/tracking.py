"""Figures of tracking runs (a moving command): commanded and actual paths, per axis and
in the plane or in 3-D, and the tracking errors over time, for one or several controllers.

Results as in :mod:`nsctrl.plots` (``t``, ``x``, ``x_cmd`` (N, 2 or 3), ``e_x``,
``q``, ``q_cmd``, ``tracked``, ``controller``). Units: time s, positions m, errors mm
and mrad.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

AXES = "xyz"


def plot_path(ax, results: dict):
    """The commanded path (black, dashed) and each result's tip path, in the plane (x, y)
    or in 3-D (``ax`` a 3-D axes). Returns ``ax``."""
    first = next(iter(results.values()))
    three_d = first.x.shape[1] == 3
    cmd = first.x_cmd
    ax.plot(*cmd.T, color="k", linestyle="--", linewidth=1, label="command")
    for i, (name, res) in enumerate(results.items()):
        ax.plot(*res.x.T, color=f"C{i}", linewidth=1, label=name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if three_d:  # equal scales on the three axes, so that the path's shape is true
        pts = np.concatenate([cmd] + [res.x for res in results.values()])
        centre, half = (pts.max(0) + pts.min(0)) / 2, max(np.ptp(pts, axis=0).max() / 2, 1e-3)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_zlabel("z [m]")
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best")
    return ax


def plot_axis(ax, results: dict, axis: int):
    """Commanded (black, dashed) and actual task coordinate ``axis`` against time, m."""
    first = next(iter(results.values()))
    ax.plot(first.t, first.x_cmd[:, axis], color="k", linestyle="--", linewidth=1, label="command")
    for i, (name, res) in enumerate(results.items()):
        ax.plot(res.t, res.x[:, axis], color=f"C{i}", linewidth=1, label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{AXES[axis]} [m]")
    ax.legend(loc="best")
    return ax


def plot_tracking_error(ax, results: dict, kind: str = "position"):
    """|x_cmd - x| (mm), |log(R_cmd R^T)| (mrad, ``kind="orientation"``) or the tracked
    joints' |q_cmd - q| (mrad, ``kind="null"``) against time, one line per result (per
    joint for ``null``), log scale. Returns ``ax``."""
    for i, (name, res) in enumerate(results.items()):
        p = res.x.shape[1]
        if kind == "position":
            ax.plot(res.t, 1e3 * np.linalg.norm(res.x_cmd - res.x, axis=1), color=f"C{i}", label=name)
        elif kind == "orientation" and res.e_x.shape[1] > p:
            ax.plot(res.t, 1e3 * np.linalg.norm(res.e_x[:, p:], axis=1), color=f"C{i}", label=name)
        elif kind == "null":
            for k, j in enumerate(res.tracked):
                ax.plot(res.t, 1e3 * np.abs(res.q_cmd[:, j] - res.q[:, j]), color=f"C{i}",
                        linestyle=("-", "--", ":", "-.")[k % 4], label=f"{name} q{j + 1}")
    ax.set_yscale("log")
    top = max((line.get_ydata().max() for line in ax.get_lines() if len(line.get_ydata())), default=1)
    ax.set_ylim(bottom=1e-4 * top)  # four decades below the peak: the rounding floor is not shown
    ax.set_xlabel("time [s]")
    ax.set_ylabel({"position": "|x cmd - x| [mm]", "orientation": "|log(R cmd R^T)| [mrad]",
                   "null": "|q cmd - q| [mrad]"}[kind])
    ax.legend(loc="best", fontsize="small")
    return ax


def figure_tracking(results: dict) -> Figure:
    """Both controllers' tracking: the path (plane or 3-D), the position error, each task
    axis against time, the orientation error (pose task) and the null-space joints' errors,
    in a two-column grid."""
    first = next(iter(results.values()))
    p = first.x.shape[1]
    panels = [lambda ax: plot_tracking_error(ax, results, "position")]
    panels += [lambda ax, a=a: plot_axis(ax, results, a) for a in range(p)]
    if first.e_x.shape[1] > p:
        panels.append(lambda ax: plot_tracking_error(ax, results, "orientation"))
    if len(first.tracked):
        panels.append(lambda ax: plot_tracking_error(ax, results, "null"))
    rows = (len(panels) + 2) // 2
    fig = Figure(figsize=(12, 3.2 * rows))
    plot_path(fig.add_subplot(rows, 2, 1, **({"projection": "3d"} if p == 3 else {})), results)
    for k, draw in enumerate(panels):
        draw(fig.add_subplot(rows, 2, k + 2))
    fig.suptitle(f"{first.scenario.name}: tracking")
    fig.tight_layout()
    return fig
