"""Joint-space figures of any result, planar or spatial: joint angles and their
commands, the position of each joint in its range, the errors of the null-space
joints, torques and their limits. Units: time s, angles rad, torques N m.

``names`` are the joints' labels in the legends (default ``q1..qn``; for the
torques ``tau1..taun``).
"""

from __future__ import annotations

import numpy as np


def _names(names, n: int, prefix: str = "q") -> list[str]:
    return list(names) if names is not None else [f"{prefix}{j + 1}" for j in range(n)]


def plot_joint_angles(ax, result, names=None):
    """All joint angles against time; commands of the tracked joints dashed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``q``, ``q_cmd``, ``tracked``).
    names : sequence of str, optional
        Joint labels (default q1..qn).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with n solid lines (q1..qn) and one dashed line per tracked joint,
        in the colour of its joint.
    """
    names = _names(names, result.q.shape[1])
    for j in range(result.q.shape[1]):
        ax.plot(result.t, result.q[:, j], color=f"C{j}", label=names[j])
    for j in result.tracked:
        ax.plot(result.t, result.q_cmd[:, j], color=f"C{j}", linestyle="--",
                label=f"{names[j]} cmd")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint angle [rad]")
    ax.legend(loc="best", ncol=2)
    return ax


def plot_joint_range(ax, result, lower, upper, names=None):
    """Where each joint is in its position range against time: 0 % at the lower limit,
    100 % at the upper one, outside the range shaded red; commands of the tracked joints
    dashed; each joint's closest approach to a limit marked by a dot, its distance (rad)
    and side in the legend.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``q``, ``q_cmd``, ``tracked``).
    lower, upper : sequence of float
        Position limits per joint, rad; a joint without a finite range on both sides is
        left out.
    names : sequence of str, optional
        Joint labels (default q1..qn).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one solid line per joint with a finite range, one dashed line per
        tracked one, one closest-approach marker per joint, and the two red bands.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    names = _names(names, result.q.shape[1])
    ranged = [j for j in range(result.q.shape[1]) if np.isfinite(lower[j]) and np.isfinite(upper[j])]
    for j in ranged:
        span = upper[j] - lower[j]
        to_lower, to_upper = result.q[:, j] - lower[j], upper[j] - result.q[:, j]
        k_lo, k_up = int(np.argmin(to_lower)), int(np.argmin(to_upper))
        k, side = (k_lo, "lower") if to_lower[k_lo] <= to_upper[k_up] else (k_up, "upper")
        margin = min(to_lower[k_lo], to_upper[k_up])
        ax.plot(result.t, 100 * to_lower / span, color=f"C{j}",
                label=f"{names[j]}: {margin:.3g} rad from {side}")
        ax.plot(result.t[k], 100 * to_lower[k] / span, color=f"C{j}", marker="o", markersize=5,
                linestyle="none")
        if j in result.tracked:
            ax.plot(result.t, 100 * (result.q_cmd[:, j] - lower[j]) / span, color=f"C{j}",
                    linestyle="--", linewidth=1)
    ax.axhspan(-10, 0, color="C3", alpha=0.15, linewidth=0, label="outside the limits")
    ax.axhspan(100, 110, color="C3", alpha=0.15, linewidth=0)
    ax.set_ylim(-5, 105)
    ax.set_yticks([0, 25, 50, 75, 100])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position in range [%]\n(0: lower, 100: upper limit)")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return ax


def plot_null_error(ax, results: dict, names=None):
    """Errors ``q_cmd - q`` of the tracked joints against time, per result.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    results : dict of str to result
        Label to simulation result (``t``, ``q``, ``q_cmd``, ``tracked``).
    names : sequence of str, optional
        Joint labels (default q1..qn).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per tracked joint of each result: colour by result,
        line style by joint.
    """
    styles = ["-", "--", ":", "-."]
    for i, (name, result) in enumerate(results.items()):
        labels = _names(names, result.q.shape[1])
        for k, j in enumerate(result.tracked):
            ax.plot(result.t, result.q_cmd[:, j] - result.q[:, j], color=f"C{i}",
                    linestyle=styles[k % len(styles)], label=f"{name}: {labels[j]}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("q cmd - q [rad]")
    ax.legend(loc="best", ncol=2)
    return ax


def plot_null_error_norm(ax, results: dict):
    """Norm of the tracked joints' error ``|q_cmd - q|`` against time, log scale, per result.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per result (none for a result without tracked joints).
    """
    for i, (name, result) in enumerate(results.items()):
        tracked = list(result.tracked)
        if tracked:
            error = np.linalg.norm(result.q_cmd[:, tracked] - result.q[:, tracked], axis=1)
            ax.plot(result.t, error, color=f"C{i}", label=name)
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|q cmd - q| [rad]\n(null-space joints)")
    ax.legend(loc="best")
    return ax


def plot_torques(ax, result, names=None):
    """Joint torques against time.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``tau``).
    names : sequence of str, optional
        Joint labels (default tau1..taun).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per joint.
    """
    names = _names(names, result.tau.shape[1], "tau")
    for j in range(result.tau.shape[1]):
        ax.plot(result.t, result.tau[:, j], color=f"C{j}", label=names[j])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N m]")
    ax.legend(loc="best", ncol=2)
    return ax


def plot_torque_limits(ax, result, effort, names=None):
    """Joint torques as a fraction of their effort limits against time, the limits at +-1.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``tau``).
    effort : sequence of float
        Effort limit per joint, N m; a joint without a finite one is left out.
    names : sequence of str, optional
        Joint labels (default tau1..taun).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per limited joint (its limit and peak in the legend) and
        the bands beyond +-1 shaded red.
    """
    effort = np.asarray(effort, float)
    names = _names(names, result.tau.shape[1], "tau")
    for j in range(result.tau.shape[1]):
        if np.isfinite(effort[j]) and effort[j] > 0:
            peak = np.abs(result.tau[:, j]).max() / effort[j]
            ax.plot(result.t, result.tau[:, j] / effort[j], color=f"C{j}",
                    label=f"{names[j]}: limit {effort[j]:g} N m, peak {100 * peak:.0f} %")
    ax.axhspan(1, 1.5, color="C3", alpha=0.15, linewidth=0, label="beyond the effort limit")
    ax.axhspan(-1.5, -1, color="C3", alpha=0.15, linewidth=0)
    ax.set_ylim(-1.1, 1.1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tau / effort limit")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize="small")
    return ax
