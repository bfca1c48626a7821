"""Joint-space figures of any result, planar or spatial: joint angles and their
commands, the errors of the null-space joints, torques. Units: time s, angles rad,
torques N m.
"""

from __future__ import annotations


def plot_joint_angles(ax, result):
    """All joint angles against time; commands of the tracked joints dashed.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``q``, ``q_cmd``, ``tracked``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with n solid lines (q1..qn) and one dashed line per tracked joint,
        in the colour of its joint.
    """
    for j in range(result.q.shape[1]):
        ax.plot(result.t, result.q[:, j], color=f"C{j}", label=f"q{j + 1}")
    for j in result.tracked:
        ax.plot(result.t, result.q_cmd[:, j], color=f"C{j}", linestyle="--",
                label=f"q{j + 1} cmd")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("joint angle [rad]")
    ax.legend(loc="best", ncol=2)
    return ax


def plot_null_error(ax, results: dict):
    """Errors ``q_cmd - q`` of the tracked joints against time, per result.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    results : dict of str to result
        Label to simulation result (``t``, ``q``, ``q_cmd``, ``tracked``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per tracked joint of each result: colour by result,
        line style by joint.
    """
    styles = ["-", "--", ":", "-."]
    for i, (name, result) in enumerate(results.items()):
        for k, j in enumerate(result.tracked):
            ax.plot(result.t, result.q_cmd[:, j] - result.q[:, j], color=f"C{i}",
                    linestyle=styles[k % len(styles)], label=f"{name}: q{j + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("q cmd - q [rad]")
    ax.legend(loc="best", ncol=2)
    return ax


def plot_torques(ax, result):
    """Joint torques against time.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    result : object
        Simulation result (``t``, ``tau``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with one line per joint.
    """
    for j in range(result.tau.shape[1]):
        ax.plot(result.t, result.tau[:, j], color=f"C{j}", label=f"tau{j + 1}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N m]")
    ax.legend(loc="best", ncol=2)
    return ax
