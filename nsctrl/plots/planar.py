"""Figures of planar results, like the chapter's Figs. 5-8.

Results of a 2-D position task: ``x``, ``x_cmd`` (N, 2) and ``points`` (N, n+1, 2).
Units: time s, positions m, angles rad, torques N m.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from .common import controller_title
from .joints import plot_joint_angles, plot_null_error, plot_torques


def plot_work_position(ax, result, axis: int = 0):
    """End-effector coordinate against time, with its command dashed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``x``, ``x_cmd``).
    axis : {0, 1}
        0 for x, 1 for y.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with two lines: the response (solid) and the command (dashed).
    """
    name = "xy"[axis]
    ax.plot(result.t, result.x[:, axis], color="C0", label=name)
    ax.plot(result.t, result.x_cmd[:, axis], color="C0", linestyle="--", label=f"{name} cmd")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{name} [m]")
    ax.legend(loc="best")
    return ax


def plot_arm(ax, result, instants: int = 6):
    """The arm in the plane at equally spaced instants, like Figs. 6 and 8.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``points`` (N, n+1, 2), ``x``, ``x_cmd``).
    instants : int
        Number of configurations drawn, at sample indices equally spaced from the
        first to the last sample; drawn from light (early) to dark (late).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with ``instants`` arm lines (links with joint markers), the
        end-effector path and the target marker at ``x_cmd(T)``; equal aspect.
    """
    cmap = matplotlib.colormaps["Blues"]
    indices = np.linspace(0, len(result.t) - 1, instants).round().astype(int)
    shades = np.linspace(0.3, 1.0, instants)
    for k, shade in zip(indices, shades):
        ax.plot(result.points[k, :, 0], result.points[k, :, 1], color=cmap(shade),
                marker="o", markersize=4, linewidth=2, label=f"t = {result.t[k]:.2f} s")
    ax.plot(result.x[:, 0], result.x[:, 1], color="C1", linewidth=1, label="end-effector path")
    ax.plot(*result.x_cmd[-1], color="C3", marker="x", markersize=10, markeredgewidth=2,
            linestyle="none", label="x cmd")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax


def plot_work_error(ax, results: dict):
    """Work-space error ``|x - x_cmd|`` against time, log scale, per result.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    results : dict of str to result
        Label to simulation result (``t``, ``x``, ``x_cmd``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per result.
    """
    for i, (name, result) in enumerate(results.items()):
        error = np.linalg.norm(result.x - result.x_cmd, axis=1)
        ax.plot(result.t, error, color=f"C{i}", label=name)
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|x - x cmd| [m]")
    ax.legend(loc="best")
    return ax


def figure_responses(result) -> Figure:
    """Position and joint-angle responses, the analogue of Figs. 5 and 7.

    Three stacked axes sharing time: x with its command, y with its command, and
    the joint angles with the commands of the tracked joints.
    """
    fig = Figure(figsize=(7, 8), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    plot_work_position(axes[0], result, axis=0)
    plot_work_position(axes[1], result, axis=1)
    plot_joint_angles(axes[2], result)
    for ax in axes[:-1]:
        ax.set_xlabel("")
    fig.suptitle(f"Position and joint-angle responses: {controller_title(result)}")
    return fig


def figure_arm(result, instants: int = 6) -> Figure:
    """The arm's motion in the plane, the analogue of Figs. 6 and 8."""
    fig = Figure(figsize=(6, 6), layout="constrained")
    plot_arm(fig.subplots(), result, instants=instants)
    fig.suptitle(f"Manipulator motion: {controller_title(result)}")
    return fig


def figure_comparison(results: dict) -> Figure:
    """Comparison of controllers: work-space error, tracked-joint errors, torques.

    Stacked axes sharing time: the work-space error of every result (log scale),
    the tracked-joint errors of every result, then one torque axes per result.

    Parameters
    ----------
    results : dict of str to result
        Label (e.g. ``"pid"``) to simulation result.
    """
    fig = Figure(figsize=(8, 3 + 2.2 * (2 + len(results))), layout="constrained")
    axes = fig.subplots(2 + len(results), 1, sharex=True)
    plot_work_error(axes[0], results)
    plot_null_error(axes[1], results)
    for ax, (name, result) in zip(axes[2:], results.items()):
        plot_torques(ax, result)
        ax.set_title(f"joint torques: {name}", fontsize="medium")
    for ax in axes[:-1]:
        ax.set_xlabel("")
    fig.suptitle("Comparison of the null-space controllers")
    return fig

