"""Figures of the stability analysis (Section 3.2): the Lyapunov function (27) along
the torque-level loop (23), the bounds (28)-(30), and the interval of alpha
(Assumptions 3-4). Units: time s, S J, dS/dt W, alpha 1/s.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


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
