"""Figures of spatial results: an arm in 3-D with a 3-D position or 6-D pose task.

Results with ``x``, ``x_cmd`` (N, 3) and ``points`` (N, n+1, 3), and ``e_x`` (N, 3 or 6):
the position error ``x_cmd - x`` (m), then, for the pose task, the orientation error
log(R_cmd R^T) as a rotation vector in the base frame (rad). The joint limits, the
joint names and the tip frames come from the robot: the ``robot`` argument or, by
default, the robot of ``result.scenario`` (:func:`nsctrl.metrics.robot_of`); the
target orientation from ``result.scenario.work`` (pose task).

Colours: the task axes x, y, z (and rx, ry, rz) are red, green, blue, as the axes of
the frame triads; joints and controllers use the default colour cycle.
Units: time s, positions m (errors mm where marked), angles rad, torques N m.
"""

from __future__ import annotations

import os

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..metrics import BAND_FRACTION, joint_labels, orientation_error, robot_of
from .common import controller_title
from .joints import plot_joint_angles, plot_joint_range, plot_null_error, plot_null_error_norm, \
    plot_torque_limits

#: Colours of the axes x, y, z of a frame and of the task coordinates.
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


def short_names(names) -> list[str]:
    """Joint names without the prefix they all share up to an underscore
    (``panda_joint3`` -> ``joint3``), for legends."""
    names = list(names)
    prefix = os.path.commonprefix(names)
    cut = prefix.rfind("_") + 1
    return [name[cut:] for name in names] if cut and all(len(n) > cut for n in names) else names


def _joint_names(result, robot) -> list[str]:
    return short_names(joint_labels(robot, result.q.shape[1])[0])


def target_rotation(result) -> np.ndarray | None:
    """The commanded tip orientation R_cmd (3 x 3) of a pose-task result, else None."""
    work = getattr(getattr(result, "scenario", None), "work", None)
    if work is None or getattr(work, "task", None) != "pose":
        return None
    return np.asarray(work.R_cmd(), float)


def plot_frame(ax, origin, R, length: float, **style):
    """A frame as an RGB triad on 3-D axes: its x, y, z axes (the columns of R) as red,
    green and blue segments of ``length`` (m) from ``origin``; ``style`` goes to the
    lines (e.g. ``linestyle``, ``linewidth``, ``alpha``). Returns ``ax``."""
    origin, R = np.asarray(origin, float), np.asarray(R, float)
    for i, color in enumerate(AXIS_COLORS):
        end = origin + length * R[:, i]
        ax.plot(*np.stack([origin, end], axis=1), color=color, **style)
    return ax


def _equal_box(ax, pts: np.ndarray, pad: float = 0.05) -> None:
    """Equal scales on the three axes: a cube around ``pts`` (k x 3)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, (1 + pad) * (hi - lo).max() / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))


def plot_arm_3d(ax, result, robot=None, instants: int = 6, frame_length: float = 0.1):
    """The arm in 3-D at equally spaced instants, with the tip path, the target and frames.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D
        3-D axes (``fig.add_subplot(projection="3d")``).
    result : object
        Simulation result (``t``, ``q``, ``points`` (N, n+1, 3), ``x``, ``x_cmd``).
    robot : object, optional
        For the tip frames (``pose(q)``, 4 x 4); default the result's robot. Without
        one (and without a scenario) no tip frames are drawn.
    instants : int
        Number of configurations drawn, at sample indices equally spaced from the
        first to the last sample; drawn from light (early) to dark (late).
    frame_length : float
        Length of the triads' axes, m.

    Returns
    -------
    Axes3D
        ``ax``, with ``instants`` arm lines through the joint origins and the tip (joint
        markers), the base pedestal, the tip path, the target position, the target
        frame (pose task, dashed, thick), the initial (dotted) and the final (solid) tip
        frames; equal scales on x, y, z.
    """
    cmap = matplotlib.colormaps["Blues"]
    indices = np.linspace(0, len(result.t) - 1, instants).round().astype(int)
    shades = np.linspace(0.35, 1.0, instants)
    P = result.points
    base = np.array([P[0, 0, 0], P[0, 0, 1], 0.0])
    ax.plot(*np.stack([base, P[0, 0]], axis=1), color="0.5", linewidth=5, solid_capstyle="butt",
            label="base")
    for k, shade in zip(indices, shades):
        ax.plot(P[k, :, 0], P[k, :, 1], P[k, :, 2], color=cmap(shade), marker="o", markersize=3,
                linewidth=2, label=f"t = {result.t[k]:.2f} s")
    ax.plot(result.x[:, 0], result.x[:, 1], result.x[:, 2], color="C1", linewidth=1.5,
            label="tip path")
    target = result.x_cmd[-1]
    ax.plot(*target[:, None], color="C3", marker="x", markersize=9, markeredgewidth=2,
            linestyle="none", label="target position")
    drawn = [P[indices].reshape(-1, 3), result.x, target[None], base[None]]
    handles = []
    R_cmd = target_rotation(result)
    if R_cmd is not None:
        plot_frame(ax, target, R_cmd, 1.5 * frame_length, linestyle="--", linewidth=3, alpha=0.5)
        drawn.append(target + 1.5 * frame_length * R_cmd.T)
        handles.append(Line2D([], [], color="0.3", linestyle="--", linewidth=3, alpha=0.5,
                              label="target frame"))
    robot = robot_of(result, robot)
    if robot is not None and hasattr(robot, "pose"):
        for k, style, what in ((0, dict(linestyle=":", linewidth=1.5), "initial"),
                               (-1, dict(linestyle="-", linewidth=1.5), "final")):
            T = np.asarray(robot.pose(result.q[k]), float)
            plot_frame(ax, T[:3, 3], T[:3, :3], frame_length, **style)
            drawn.append(T[:3, 3] + frame_length * T[:3, :3].T)
            handles.append(Line2D([], [], color="0.3", label=f"{what} tip frame", **style))
    _equal_box(ax, np.concatenate(drawn))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    main, labels = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], color="none", label="frame axes x, y, z: red, green, blue"))
    ax.legend(handles=main + handles, labels=labels + [h.get_label() for h in handles],
              loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    return ax


def plot_tip_projection(ax, result, axes=(0, 1), instants: int = 6):
    """The arm and the tip path projected on a plane of the base frame (``axes``: (0, 1)
    the top view x-y, (0, 2) the side view x-z, (1, 2) the front view y-z), equal
    aspect; same colours as :func:`plot_arm_3d`. Returns ``ax``."""
    cmap = matplotlib.colormaps["Blues"]
    a, b = axes
    indices = np.linspace(0, len(result.t) - 1, instants).round().astype(int)
    for k, shade in zip(indices, np.linspace(0.35, 1.0, instants)):
        ax.plot(result.points[k, :, a], result.points[k, :, b], color=cmap(shade), marker="o",
                markersize=3, linewidth=2)
    ax.plot(result.x[:, a], result.x[:, b], color="C1", linewidth=1.5)
    ax.plot(result.x_cmd[-1, a], result.x_cmd[-1, b], color="C3", marker="x", markersize=9,
            markeredgewidth=2, linestyle="none")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{'xyz'[a]} [m]")
    ax.set_ylabel(f"{'xyz'[b]} [m]")
    ax.grid(True, alpha=0.3)
    return ax


def _components(ax, t, values, labels, ylabel):
    """Three components against time (red, green, blue) about a zero line; none if values is None."""
    if values is not None:
        for i, color in enumerate(AXIS_COLORS):
            ax.plot(t, values[:, i], color=color, label=labels[i])
    ax.axhline(0, color="0.6", linewidth=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(loc="best")
    return ax


def plot_position_error(ax, result):
    """Components of the position error ``x_cmd - x`` against time, mm (x, y, z: red,
    green, blue). Returns ``ax`` with three lines."""
    return _components(ax, result.t, 1e3 * (result.x_cmd - result.x),
                       [f"{a} cmd - {a}" for a in "xyz"], "position error [mm]")


def plot_orientation_error(ax, result):
    """Components of the orientation error log(R_cmd R^T) (a rotation vector in the base
    frame) against time, rad (rx, ry, rz: red, green, blue). Returns ``ax`` with three
    lines (none for a result without an orientation error)."""
    return _components(ax, result.t, orientation_error(result), [f"r{a}" for a in "xyz"],
                       "orientation error\nlog(R cmd R^T) [rad]")


def plot_error_norm(ax, results: dict, kind: str = "position"):
    """Norm of the position error |x_cmd - x| (m) or of the orientation error |log(R_cmd
    R^T)| (rad, the angle of the remaining rotation) against time, log scale, one line
    per result, with the 2 % of the first result's initial error dotted.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    results : dict of str to result
    kind : {"position", "orientation"}

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per result (that has the error) and the 2 % line.
    """
    first = None
    for i, (name, result) in enumerate(results.items()):
        if kind == "position":
            error = np.linalg.norm(result.x_cmd - result.x, axis=1)
        else:
            e_o = orientation_error(result)
            if e_o is None:
                continue
            error = np.linalg.norm(e_o, axis=1)
        ax.plot(result.t, error, color=f"C{i}", label=name)
        first = error[0] if first is None else first
    if first:
        ax.axhline(BAND_FRACTION * first, color="0.4", linestyle=":", linewidth=1,
                   label="2 % of the initial error")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|x cmd - x| [m]" if kind == "position" else "|log(R cmd R^T)| [rad]")
    ax.legend(loc="best")
    return ax


def figure_responses(result, robot=None) -> Figure:
    """Task errors, joint angles with their limits and torques against their limits.

    Rows sharing time: the position error (components, mm) and, for the pose task, the
    orientation error (components, rad) side by side; their norms on a log scale; the
    joint angles with the commands of the tracked joints; each joint's position in its
    range (:func:`~nsctrl.plots.joints.plot_joint_range`); the torques as fractions of
    the effort limits.
    """
    robot = robot_of(result, robot)
    names = _joint_names(result, robot)
    pose = orientation_error(result) is not None
    mosaic = [["p", "o"], ["pn", "on"]] if pose else [["p"], ["pn"]]
    width = len(mosaic[0])
    mosaic += [[key] * width for key in ("q", "range", "tau")]
    fig = Figure(figsize=(11, 13), layout="constrained")
    axes = fig.subplot_mosaic(mosaic, sharex=True, height_ratios=[1, 1, 1.2, 1.2, 1.2])
    plot_position_error(axes["p"], result)
    plot_error_norm(axes["pn"], {"|x cmd - x|": result}, "position")
    axes["pn"].get_legend().remove()
    if pose:
        plot_orientation_error(axes["o"], result)
        plot_error_norm(axes["on"], {"|log(R cmd R^T)|": result}, "orientation")
        axes["on"].get_legend().remove()
    plot_joint_angles(axes["q"], result, names)
    axes["q"].legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    limits = getattr(robot, "limits", None)
    if limits is not None:
        plot_joint_range(axes["range"], result, limits.lower, limits.upper, names)
        plot_torque_limits(axes["tau"], result, limits.effort, names)
    for key, ax in axes.items():
        if key != "tau":
            ax.set_xlabel("")
    task = "pose" if pose else "position"
    fig.suptitle(f"Responses, {task} task: {controller_title(result)}")
    return fig


def figure_arm(result, robot=None, instants: int = 6) -> Figure:
    """The arm's motion in 3-D (:func:`plot_arm_3d`) with its top (x-y) and front (y-z)
    projections."""
    fig = Figure(figsize=(12, 8), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[1.8, 1])
    ax3 = fig.add_subplot(grid[:, 0], projection="3d")
    ax3.view_init(elev=20, azim=-55)
    plot_arm_3d(ax3, result, robot, instants=instants)
    legend = ax3.get_legend()
    handles, labels = legend.legend_handles, [x.get_text() for x in legend.get_texts()]
    legend.remove()
    fig.legend(handles, labels, loc="outside lower center", ncol=5, fontsize="small")
    top = plot_tip_projection(fig.add_subplot(grid[0, 1]), result, (0, 1), instants)
    top.set_title("top view", fontsize="medium")
    front = plot_tip_projection(fig.add_subplot(grid[1, 1]), result, (1, 2), instants)
    front.set_title("front view (from +x)", fontsize="medium")
    fig.suptitle(f"Manipulator motion: {controller_title(result)}")
    return fig


def figure_comparison(results: dict, robot=None) -> Figure:
    """Comparison of controllers: task errors and null-space errors.

    Stacked axes sharing time: the position error norm of every result (log scale), the
    orientation error norm (pose task), the tracked joints' errors and their norm (log
    scale).

    Parameters
    ----------
    results : dict of str to result
        Label (e.g. ``"pid"``) to simulation result.
    robot : object, optional
        For the joint names; default the first result's robot.
    """
    first = next(iter(results.values()))
    names = _joint_names(first, robot_of(first, robot))
    pose = any(orientation_error(r) is not None for r in results.values())
    rows = ["p", *(["o"] if pose else []), "null", "nulln"]
    fig = Figure(figsize=(9, 2.6 * len(rows) + 1), layout="constrained")
    axes = fig.subplots(len(rows), 1, sharex=True)
    ax = dict(zip(rows, axes))
    plot_error_norm(ax["p"], results, "position")
    if pose:
        plot_error_norm(ax["o"], results, "orientation")
    plot_null_error(ax["null"], results, names)
    plot_null_error_norm(ax["nulln"], results)
    for a in axes[:-1]:
        a.set_xlabel("")
    fig.suptitle("Comparison of the null-space controllers: task and null-space errors")
    return fig
