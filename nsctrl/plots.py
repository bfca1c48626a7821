"""Figures of simulation results, like the chapter's Figs. 5-8.

The functions work on any object with the attributes of a simulation result
(``controller``, ``t``, ``q``, ``q_cmd``, ``x``, ``x_cmd``, ``tau``, ``points``,
``tracked``) and do not depend on the rest of nsctrl. They use the object-oriented
matplotlib API only: figures are :class:`matplotlib.figure.Figure` instances made
directly (not through pyplot), so they work headless and in threads and leave no
global state behind. Nothing is shown or saved here; call ``fig.savefig``.

The ``plot_*`` functions draw on a given :class:`matplotlib.axes.Axes` and return
it; the ``figure_*`` functions build complete figures. Units: time s, positions m,
angles rad, torques N m.
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.figure import Figure

#: Titles of the controllers of the chapter, by ``result.controller``.
CONTROLLER_TITLES = {"pid": "null-space PID", "nso": "null-space observer"}


def controller_title(result) -> str:
    """Readable name of the controller of ``result`` (the raw name if unknown)."""
    return CONTROLLER_TITLES.get(result.controller, str(result.controller))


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


# -- the stability analysis (Section 3.2): Lyapunov function (27)-(30), alpha ----------------


def _shade(ax, t, mask, color, label):
    """Shade the time spans where ``mask`` holds (full height of ``ax``)."""
    if np.any(mask):
        ax.fill_between(t, 0, 1, where=mask, color=color, alpha=0.25, linewidth=0,
                        transform=ax.get_xaxis_transform(), label=label)


def plot_lyapunov(ax, tresult):
    """The Lyapunov candidate S(t) of (27) along a run of the torque-level loop (23).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    tresult : object
        Torque-level result (``t`` s, ``S27`` J, ``gravity``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with S(t) (log scale when S stays > 0, as for g0 = 0).
    """
    ax.plot(tresult.t, tresult.S27, color="C0", label="S (27)")
    if np.all(tresult.S27 > 0):
        ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("S [J]")
    ax.legend(loc="best")
    return ax


def plot_lyapunov_rate(ax, tresult):
    """dS/dt along (23) against the right-hand sides of (28), (29) and (30).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    tresult : object
        Torque-level result (``t``, ``dS_ad``, ``dS28``, ``bound29``, ``bound30`` W).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax`` (symmetric log scale), with dS/dt by automatic differentiation, (28)
        dashed, the bounds (29) and (30), and shaded the spans where (28) exceeds
        (29) (red) or (30) (orange).
    """
    t = tresult.t
    ax.plot(t, tresult.dS_ad, color="C0", linewidth=2, label="dS/dt (AD)")
    ax.plot(t, tresult.dS28, color="k", linestyle="--", linewidth=1, label="(28)")
    ax.plot(t, tresult.bound29, color="C3", linewidth=1, label="bound (29)")
    ax.plot(t, tresult.bound30, color="C1", linewidth=1, linestyle=":", label="bound (30)")
    _shade(ax, t, tresult.dS28 > tresult.bound30, "C1", "(28) > (30)")
    _shade(ax, t, tresult.dS28 > tresult.bound29, "C3", "(28) > (29)")
    peak = float(np.max(np.abs(tresult.dS28))) or 1.0
    ax.set_yscale("symlog", linthresh=peak * 1e-10)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("dS/dt [W]")
    ax.legend(loc="best", fontsize="small", ncol=2)
    return ax


def plot_convergence(ax, tresult):
    """Norms of the joint error |q_cmd - q| and of the joint velocity |dq|, log scale.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``, with two lines.
    """
    ax.plot(tresult.t, np.linalg.norm(tresult.q_cmd - tresult.q, axis=1), color="C0", label="|q cmd - q| [rad]")
    ax.plot(tresult.t, np.linalg.norm(tresult.dq, axis=1), color="C2", label="|dq| [rad/s]")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best")
    return ax


def figure_lyapunov(tresult) -> Figure:
    """Convergence, S(t) (27) and dS/dt against (28)-(30) along a torque-level run."""
    fig = Figure(figsize=(8, 9), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    plot_convergence(axes[0], tresult)
    plot_lyapunov(axes[1], tresult)
    plot_lyapunov_rate(axes[2], tresult)
    for ax in axes[:-1]:
        ax.set_xlabel("")
    fig.suptitle(f"Lyapunov function (27) along (23): g0 = {tresult.gravity:g} m/s^2, "
                 f"alpha = {tresult.alpha:g} 1/s")
    return fig


def plot_alpha_feasibility(ax, analysis):
    """Both bounds on alpha over the region of a stability analysis.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    analysis : object
        With ``alpha`` (``lo``, ``hi_per_q``, ``hi_torque``, ``hi_acceleration``)
        and ``assumptions["3"].alpha`` (see nsctrl.analysis.Analysis).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax`` (log scale) against the configuration index of the region: the
        upper bound of (26) at each configuration with R(q), its minimum, the
        upper bound with J_vn = I, the lower bound of (25), the feasible band of
        (23) shaded and the alpha tested.
    """
    iv = analysis.alpha
    if iv is None:
        ax.text(0.5, 0.5, "no PID controller: Assumptions 1-4 do not apply",
                ha="center", va="center", transform=ax.transAxes)
        return ax
    k = np.arange(len(iv.hi_per_q))
    ax.plot(k, iv.hi_per_q, color="C0", linewidth=1, label="(26) with R(q): 3/4 K_D / lambda_max(R(q))")
    ax.axhline(iv.hi_torque, color="C0", linestyle="--", label=f"min over the region = {iv.hi_torque:.4g}")
    ax.axhline(iv.hi_acceleration, color="C2", linestyle="--",
               label=f"(26) with J_vn = I: {iv.hi_acceleration:.4g}")
    if np.isfinite(iv.lo) and iv.lo > 0:
        ax.axhline(iv.lo, color="C3", label=f"(25): 8 K_I / (7 K_P) = {iv.lo:.4g}")
    if iv.torque is not None:
        ax.axhspan(*iv.torque, color="C0", alpha=0.12, label="feasible for (23)")
    alpha = analysis.assumptions["3"].alpha
    if alpha is not None:
        ax.axhline(alpha, color="k", linestyle=":", label=f"alpha = {alpha:.4g}")
    ax.set_yscale("log")
    ax.set_xlabel("configuration of the region (index)")
    ax.set_ylabel("alpha [1/s]")
    ax.legend(loc="best", fontsize="small")
    return ax


def figure_alpha_feasibility(analysis) -> Figure:
    """The alpha feasibility picture of a stability analysis (Assumptions 3 and 4)."""
    fig = Figure(figsize=(8, 5), layout="constrained")
    plot_alpha_feasibility(fig.subplots(), analysis)
    fig.suptitle(f"Assumptions 3-4: alpha over the region, scenario {analysis.scenario!r}")
    return fig
