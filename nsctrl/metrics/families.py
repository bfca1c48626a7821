"""The metric families read from single samples or from a run's extremes: final errors, the
torques, the joint-limit approach, and the settling bands. The families that reduce the
whole run (reach, disturbance response, settling times, null-space error, the extremes)
are :class:`nsctrl.metrics.reductions.Reductions`; :func:`~nsctrl.metrics.reductions.run_metrics`
joins them all in order. Each returns plain Python values (JSON-ready).

Times s, work-space positions m, orientations and joint quantities rad, torques N m.
"""

from __future__ import annotations

import numpy as np

from ..null.inside import inside_extremes, inside_summary
from .signals import (BAND_FRACTION, MIN_STEP, ORIENTATION_AXES, POSITION_AXES, RunSignals,
                      limit_margins)


def settling_band(y0: float, y_final: float, floor: float = 0.0) -> float:
    """Half-width of the settling band from y0 to y_final: ``max(BAND_FRACTION *
    max(|y_final - y0|, MIN_STEP), floor)`` (units of y)."""
    return max(BAND_FRACTION * max(abs(y_final - y0), MIN_STEP), floor)


def settled_signals(s: RunSignals, first: RunSignals, last: RunSignals,
                    floors: dict | None = None) -> list[tuple]:
    """What :meth:`~nsctrl.metrics.reductions.Reductions.settling` settles, in its order: (name, y (N,), y0, y_final, floor)
    with y from ``s`` and y0, y_final from the run's ``first`` and ``last`` samples (which
    may be other RunSignals than ``s``: a part of a run)."""
    floor = (floors or {}).get
    out = [(name, s.x[:, i], first.x[0, i], last.x_cmd[-1, i], floor(name, 0.0))
           for i, name in enumerate(POSITION_AXES[: s.x.shape[1]])]
    if s.e_o is not None:
        out += [(name, s.e_o[:, i], first.e_o[0, i], 0.0, floor(name, 0.0))
                for i, name in enumerate(ORIENTATION_AXES)]
    out += [(s.q_names[j], s.q[:, j], first.q[0, j], last.q_cmd[-1, j], floor(s.q_names[j], 0.0))
            for j in s.tracked]
    return out


def final_errors(s: RunSignals) -> dict:
    """The errors left at the last sample T.

    Returns
    -------
    dict
        ``final_work_error_m`` : float, m
            ``e_x(T)``.
        ``final_orientation_error_rad`` : float, rad (pose)
            ``|e_o(T)|``, the angle of the remaining rotation.
        ``final_joint_error_rad`` : dict of float, rad
            ``|q_j(T) - q_cmd_j(T)|`` for each tracked joint j (the null-space joints).
    """
    m = {"final_work_error_m": float(s.e_x[-1])}
    if s.e_o is not None:
        m["final_orientation_error_rad"] = float(s.e_o_norm[-1])
    m["final_joint_error_rad"] = {
        s.q_names[j]: float(abs(s.q[-1, j] - s.q_cmd[-1, j])) for j in s.tracked
    }
    return m


def torque_metrics(s: RunSignals, limits=None) -> dict:
    """The peak torques, and their fractions of the effort limits where ``limits`` (a
    :class:`~nsctrl.construction.JointLimits`, or None) gives finite ones.

    Returns
    -------
    dict
        ``peak_tau_Nm`` : dict of float, N m
            ``max_k |tau_j(t_k)|`` for every joint j.
        ``peak_tau_max_Nm`` : float, N m
            The largest of ``peak_tau_Nm``.
        ``peak_tau_fraction`` : dict of float (effort)
            ``peak_tau_Nm`` over the effort limit, for the joints that have one (1.0: the
            torque reached its limit).
        ``peak_tau_fraction_max`` : float (effort)
            The largest of ``peak_tau_fraction``.
    """
    peak_tau = np.abs(s.tau).max(axis=0)
    m = {"peak_tau_Nm": {s.tau_names[j]: float(v) for j, v in enumerate(peak_tau)},
         "peak_tau_max_Nm": float(peak_tau.max())}
    if limits is not None:
        effort = np.asarray(limits.effort, float)
        limited = [j for j in range(s.q.shape[1]) if np.isfinite(effort[j]) and effort[j] > 0]
        if limited:
            m["peak_tau_fraction"] = {s.tau_names[j]: float(peak_tau[j] / effort[j])
                                      for j in limited}
            m["peak_tau_fraction_max"] = max(m["peak_tau_fraction"].values())
    return m


def limit_summary(low, up, q_names, inside: dict | None = None, dt: float = 0.0) -> dict:
    """The joint-limit entries from each joint's closest approach to its lower and upper
    limit over the run (``low``, ``up``, rad; the joints with a finite limit) and, with a
    ``[null] limit_margin``, the run's :func:`nsctrl.null.inside.inside_extremes` and sample
    spacing dt (s); empty without finite limits.

    Returns
    -------
    dict
        ``limit_margin_rad`` : dict of float, rad
            Closest approach of each joint with finite limits to them:
            ``min_k min(q_j(t_k) - lower_j, upper_j - q_j(t_k))``, negative if the joint
            left its range.
        ``limit_side`` : dict of str
            ``"lower"`` or ``"upper"``: the limit of that closest approach.
        ``closest_limit_joint`` : str, ``closest_limit_margin_rad`` : float
            The joint with the smallest ``limit_margin_rad`` and that margin.
        ``left_limits`` : bool
            Whether any joint was outside its position limits at any sample.
        ``time_inside_margin_s``, ``inside_margin_interval_s``, ``deepest_in_margin_rad``,
        ``inside_margin_joint``, ``inside_margin`` (with a limit margin)
            Time each joint spent inside its margin and where and how deep:
            :func:`nsctrl.null.inside.inside_metrics`.
    """
    ranged = [j for j in range(len(low)) if np.isfinite(low[j]) or np.isfinite(up[j])]
    if not ranged:
        return {}
    margin = {q_names[j]: float(min(low[j], up[j])) for j in ranged}
    closest = min(margin, key=margin.get)
    m = {"limit_margin_rad": margin,
         "limit_side": {q_names[j]: "lower" if low[j] <= up[j] else "upper" for j in ranged},
         "closest_limit_joint": closest, "closest_limit_margin_rad": margin[closest],
         "left_limits": bool(margin[closest] < 0)}
    if inside is not None:  # limit avoidance (nsctrl.null)
        m.update(inside_summary(inside, dt, q_names))
    return m
