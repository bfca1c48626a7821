"""The metric families of one run (:func:`nsctrl.metrics.compute_metrics` joins them in
order): final errors, reach, disturbance response, settling times, null-space error,
torques, joint-limit approach. Each takes the run's :class:`~nsctrl.metrics.signals.RunSignals`
and returns plain Python values (JSON-ready).

Times s, work-space positions m, orientations and joint quantities rad, torques N m.
"""

from __future__ import annotations

import numpy as np

from ..null.inside import inside_extremes, inside_summary
from .signals import (BAND_FRACTION, MIN_STEP, ORIENTATION_AXES, POSITION_AXES, RunSignals,
                      limit_margins)


def _settling_time(t: np.ndarray, y: np.ndarray, y0: float, y_final: float,
                   floor: float = 0.0) -> float | None:
    """2 % settling time of the signal ``y`` towards ``y_final``.

    Band half-width ``max(BAND_FRACTION * max(|y_final - y0|, MIN_STEP), floor)``. Returns the
    time of the last sample outside the band, 0.0 if no sample is outside, and
    ``None`` if the last sample is still outside.
    """
    outside = np.flatnonzero(np.abs(y - y_final) > settling_band(y0, y_final, floor))
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1]])


def settling_band(y0: float, y_final: float, floor: float = 0.0) -> float:
    """Half-width of the settling band from y0 to y_final: ``max(BAND_FRACTION *
    max(|y_final - y0|, MIN_STEP), floor)`` (units of y)."""
    return max(BAND_FRACTION * max(abs(y_final - y0), MIN_STEP), floor)


def settled_signals(s: RunSignals, first: RunSignals, last: RunSignals,
                    floors: dict | None = None) -> list[tuple]:
    """What :func:`settling_times` settles, in its order: (name, y (N,), y0, y_final, floor)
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


def _reach(t: np.ndarray, error: np.ndarray) -> tuple[float | None, float | None]:
    """First time with ``error <= 0.02 error(0)`` and the largest error from then on
    (None, None if never)."""
    reached = np.flatnonzero(error <= BAND_FRACTION * error[0])
    if not reached.size:
        return None, None
    return float(t[reached[0]]), float(error[reached[0]:].max())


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


def reach_metrics(s: RunSignals) -> dict:
    """When the task error first came within 2 % of its start, and how far it strayed after.

    Returns
    -------
    dict
        ``reach_time_s`` : float or None, s
            First sample time with ``e_x(t) <= 0.02 e_x(0)``; None if never.
        ``peak_work_deviation_after_reach_m`` : float or None, m
            ``max e_x(t)`` over the samples from the reach time on; None if never
            reached.
        ``orientation_reach_time_s``, ``peak_orientation_deviation_after_reach_rad`` (pose)
            The same for ``|e_o|``, s and rad.
    """
    m = dict(zip(("reach_time_s", "peak_work_deviation_after_reach_m"), _reach(s.t, s.e_x)))
    if s.e_o is not None:
        m["orientation_reach_time_s"], m["peak_orientation_deviation_after_reach_rad"] = \
            _reach(s.t, s.e_o_norm)
    return m


def disturbance_metrics(s: RunSignals, t_d: float | None) -> dict:
    """The largest deviations from the disturbances' earliest start ``t_d`` (s) on
    (:func:`disturbance_start`); empty when the scenario has no ``[disturbance]``.

    Returns
    -------
    dict
        ``disturbance_start_s`` : float, s
            When the scenario has a ``[disturbance]`` (a tip force or joint torques, even of
            zero amplitude): the earliest start t_d of its loads.
        ``peak_work_deviation_after_disturbance_m`` : float or None, m
            ``max e_x(t)`` over the samples with ``t >= t_d`` (None if the run ended
            before t_d): the disturbance's effect on top of what is left of the error at
            t_d.
        ``peak_orientation_deviation_after_disturbance_rad`` (pose)
            The same for ``|e_o|``, rad.
        ``peak_joint_deviation_after_disturbance_rad`` : dict of float, rad
            ``max |q_j(t) - q_cmd_j(t)|`` over ``t >= t_d`` for each tracked joint j.
    """
    if t_d is None:
        return {}
    after = s.t >= t_d
    some = bool(after.any())
    m = {"disturbance_start_s": t_d,
         "peak_work_deviation_after_disturbance_m": float(s.e_x[after].max()) if some else None}
    if s.e_o is not None:
        m["peak_orientation_deviation_after_disturbance_rad"] = \
            float(s.e_o_norm[after].max()) if some else None
    m["peak_joint_deviation_after_disturbance_rad"] = {
        s.q_names[j]: float(np.abs(s.q[after, j] - s.q_cmd[after, j]).max()) if some else None
        for j in s.tracked}
    return m


def settling_times(s: RunSignals, floors: dict | None = None) -> dict:
    """2 % settling times (``settling_time_s``), s, by signal: the position axes ``"x"``,
    ``"y"`` (, ``"z"``), the orientation axes ``"rx"``, ``"ry"``, ``"rz"`` (pose) and each
    tracked joint.

    A position axis and a joint settle towards their final command ``c = x_cmd_i(T)`` (resp.
    ``q_cmd_j(T)``) within the band ``|y - c| <= 0.02 max(|c - y(0)|, 1e-3)`` (1e-3 m or
    rad), or ``floors[name]`` where that is wider; an orientation axis is the error component
    ``e_o,i`` settling to 0 within ``0.02 max(|e_o,i(0)|, 1e-3)``. The value is the time of
    the last sample outside the band (the settling time up to one sample period), 0.0 if
    never outside, None if still outside at T.
    """
    return {name: _settling_time(s.t, y, y0, yf, floor)
            for name, y, y0, yf, floor in settled_signals(s, s, s, floors)}


def rms_null_error(s: RunSignals) -> float:
    """``rms_null_error_rad``: ``sqrt(mean_k sum_j (q_cmd_j(t_k) - q_j(t_k))^2)``, rad, the mean
    over the samples and the sum over the tracked joints (0.0 if none is tracked)."""
    e_null = s.q_cmd[:, s.tracked] - s.q[:, s.tracked]
    return float(np.sqrt(np.mean(np.sum(e_null**2, axis=1))))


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


def limit_metrics(s: RunSignals, limits=None, limit_margin=None) -> dict:
    """The joints' closest approach to their position limits (those finite in ``limits``, a
    :class:`~nsctrl.construction.JointLimits` or None) and, with a ``[null] limit_margin``
    (rad), the time spent inside it; empty without finite limits.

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
        ``inside_margin_joint``, ``inside_margin`` (with ``limit_margin``)
            Time each joint spent inside its margin and where and how deep:
            :func:`nsctrl.null.inside.inside_metrics`.
    """
    if limits is None:
        return {}
    to_lower, to_upper = limit_margins(s.q, limits.lower, limits.upper)
    inside = None
    if limit_margin is not None:
        inside = inside_extremes(s.t, s.q, limits.lower, limits.upper, limit_margin)
    dt = float(s.t[1] - s.t[0]) if len(s.t) > 1 else 0.0
    return limit_summary(to_lower.min(axis=0), to_upper.min(axis=0), s.q_names, inside, dt)


def limit_summary(low, up, q_names, inside: dict | None = None, dt: float = 0.0) -> dict:
    """The entries of :func:`limit_metrics` from each joint's closest approach to its lower
    and upper limit over the run (``low``, ``up``, rad) and, with a limit margin, the run's
    :func:`nsctrl.null.inside.inside_extremes` and sample spacing dt (s)."""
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
