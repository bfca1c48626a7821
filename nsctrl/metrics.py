"""Scalar performance metrics of one simulation run, for every robot.

The functions work on any object with the attributes of a simulation result
(``t``, ``x``, ``x_cmd``, ``q``, ``q_cmd``, ``tau``, ``tracked``, ``controller``;
optionally ``e_x`` and ``scenario``). What is computed follows from the data, not
from the kind of robot: the orientation metrics appear when ``e_x`` carries an
orientation error (the pose task), the torque fractions when the joints have finite
effort limits, the limit approach when they have finite position limits. A planar
run of the chapter's arm (no limits, a 2-D position task) gets exactly the metrics
it always had.

All times are absolute sample times of ``result.t`` in s, work-space positions in
m, orientations and joint quantities in rad, torques in N m. Every value returned
is a plain Python ``float``, ``bool``, ``dict``, ``None`` or ``str``, so the metrics
can be written to JSON directly.
"""

from __future__ import annotations

import numpy as np

from .null.inside import inside_metrics
from .spec.reader import flatten

#: Fraction of the initial error that defines the reach time and the settling band.
BAND_FRACTION = 0.02
#: Lower bound of the step size used for a settling band (m for x, y, z; rad for the
#: orientation axes and the joints), so that an axis that hardly moves does not get a
#: band of zero width.
MIN_STEP = 1e-3
#: Names of the task coordinates: the position axes, then the orientation error axes.
POSITION_AXES = ("x", "y", "z")
ORIENTATION_AXES = ("rx", "ry", "rz")


def robot_of(result, robot=None):
    """The robot of a result: ``robot`` if given, else the :class:`~nsctrl.model.Robot` of
    ``result.scenario.robot``; None for a result without a scenario (synthetic signals)."""
    if robot is not None:
        return robot
    spec = getattr(getattr(result, "scenario", None), "robot", None)
    if spec is None:
        return None
    from .model import Robot

    return Robot(spec)


def joint_labels(robot, n: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names of the joint angles and of the joint torques in the metrics.

    The robot's own joint names when its description names them (a URDF:
    ``panda_joint3``, for angles and torques alike); otherwise 1-based ``q1..qn`` and
    ``tau1..taun`` (the planar arms, as the README quotes them).
    """
    spec = getattr(robot, "spec", None)
    if spec is not None and spec.n == n:
        return spec.joint_labels()
    return tuple(f"q{j + 1}" for j in range(n)), tuple(f"tau{j + 1}" for j in range(n))


def _settling_time(t: np.ndarray, y: np.ndarray, y0: float, y_final: float,
                   floor: float = 0.0) -> float | None:
    """2 % settling time of the signal ``y`` towards ``y_final``.

    Band half-width ``max(BAND_FRACTION * max(|y_final - y0|, MIN_STEP), floor)``. Returns the
    time of the last sample outside the band, 0.0 if no sample is outside, and
    ``None`` if the last sample is still outside.
    """
    band = max(BAND_FRACTION * max(abs(y_final - y0), MIN_STEP), floor)
    outside = np.flatnonzero(np.abs(y - y_final) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1]])


def _reach(t: np.ndarray, error: np.ndarray) -> tuple[float | None, float | None]:
    """First time with ``error <= 0.02 error(0)`` and the largest error from then on
    (None, None if never)."""
    reached = np.flatnonzero(error <= BAND_FRACTION * error[0])
    if not reached.size:
        return None, None
    return float(t[reached[0]]), float(error[reached[0]:].max())


def disturbance_start(result) -> float | None:
    """The earliest start of the scenario's disturbances (``[disturbance.tip_force]``,
    ``[disturbance.joint_torque]``), s; None when it has none (or no scenario)."""
    dist = getattr(getattr(result, "scenario", None), "disturbance", None)
    loads = (getattr(dist, "tip_force", None), getattr(dist, "joint_torque", None))
    starts = [float(load.start) for load in loads if load is not None]
    return min(starts) if starts else None


def disturbance_end(result) -> float | None:
    """The latest end (``stop``) of the scenario's disturbances, s; None when it has none."""
    dist = getattr(getattr(result, "scenario", None), "disturbance", None)
    loads = (getattr(dist, "tip_force", None), getattr(dist, "joint_torque", None))
    stops = [float(load.stop) for load in loads if load is not None]
    return max(stops) if stops else None


def orientation_error(result) -> np.ndarray | None:
    """The orientation error log(R_cmd R^T) as a rotation vector (N, 3), rad: the columns of
    ``result.e_x`` after the position; None when the task has no orientation."""
    e_x = getattr(result, "e_x", None)
    d = np.shape(result.x)[1]
    if e_x is None or np.shape(e_x)[1] <= d:
        return None
    return np.asarray(e_x, dtype=float)[:, d:]


def limit_margins(q: np.ndarray, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """Distances of every sample to the lower and the upper position limit, (N, n) each,
    rad (negative outside the range; inf for an unlimited side)."""
    return q - np.asarray(lower, float), np.asarray(upper, float) - q


def compute_metrics(result, robot=None, floors: dict | None = None) -> dict:
    """Performance metrics of one run.

    Parameters
    ----------
    result : object
        Simulation result with ``t`` (N,) s, ``x`` and ``x_cmd`` (N, d) m (d = 2
        planar, 3 spatial), ``q`` and ``q_cmd`` (N, n) rad, ``tau`` (N, n) N m,
        ``tracked`` (0-based indices of the joints with a joint command),
        ``controller`` (str); optionally ``e_x`` (N, m), whose columns after the d
        position ones are the orientation error (pose task), and ``scenario``.
    robot : object, optional
        The robot (``limits``, and ``spec.joint_labels()``: the names of its joints);
        default :func:`robot_of` ``(result)``. Without one there are no limits and the
        joints are ``q1..qn``.
    floors : dict of str to float, optional
        The smallest half-width of a settling band by signal name (``"x"``, ``"rz"``,
        ``"q1"``, m or rad), e.g. a noise floor (nsctrl.study.outcome); default none.

    Returns
    -------
    dict
        With ``e_x(t) = |x(t) - x_cmd(t)|`` (Euclidean norm of the position error),
        ``e_o(t)`` the orientation error vector (pose task), T the last sample, and
        joints named by :func:`joint_labels` (``"q1"``, ``"tau1"`` for a planar arm,
        ``"panda_joint3"`` for the Panda). In this order, entries marked (pose),
        (effort) and (range) present only when the run has an orientation error,
        finite effort limits, finite position limits:

        ``controller`` : str
            ``result.controller``.
        ``final_work_error_m`` : float, m
            ``e_x(T)``.
        ``final_orientation_error_rad`` : float, rad (pose)
            ``|e_o(T)|``, the angle of the remaining rotation.
        ``final_joint_error_rad`` : dict of float, rad
            ``|q_j(T) - q_cmd_j(T)|`` for each tracked joint j (the null-space joints).
        ``reach_time_s`` : float or None, s
            First sample time with ``e_x(t) <= 0.02 e_x(0)``; None if never.
        ``peak_work_deviation_after_reach_m`` : float or None, m
            ``max e_x(t)`` over the samples from the reach time on; None if never
            reached.
        ``orientation_reach_time_s``, ``peak_orientation_deviation_after_reach_rad`` (pose)
            The same for ``|e_o|``, s and rad.
        ``disturbance_start_s`` : float, s (disturbance)
            When the scenario has a ``[disturbance]`` (a tip force or joint torques, even of
            zero amplitude): the earliest start t_d of its loads.
        ``peak_work_deviation_after_disturbance_m`` : float or None, m (disturbance)
            ``max e_x(t)`` over the samples with ``t >= t_d`` (None if the run ended
            before t_d): the disturbance's effect on top of what is left of the error at
            t_d.
        ``peak_orientation_deviation_after_disturbance_rad`` (pose, disturbance)
            The same for ``|e_o|``, rad.
        ``peak_joint_deviation_after_disturbance_rad`` : dict of float, rad (disturbance)
            ``max |q_j(t) - q_cmd_j(t)|`` over ``t >= t_d`` for each tracked joint j.
        ``settling_time_s`` : dict of (float or None), s
            2 % settling times of the position axes ``"x"``, ``"y"`` (, ``"z"``), of the
            orientation axes ``"rx"``, ``"ry"``, ``"rz"`` (pose) and of each tracked
            joint. A position axis and a joint settle towards their final command
            ``c = x_cmd_i(T)`` (resp. ``q_cmd_j(T)``) within the band ``|y - c| <= 0.02
            max(|c - y(0)|, 1e-3)`` (1e-3 m or rad), or ``floors[name]`` where that is wider; an orientation axis is the error
            component ``e_o,i`` settling to 0 within ``0.02 max(|e_o,i(0)|, 1e-3)``. The
            value is the time of the last sample outside the band (the settling time up
            to one sample period), 0.0 if never outside, None if still outside at T.
        ``rms_null_error_rad`` : float, rad
            ``sqrt(mean_k sum_j (q_cmd_j(t_k) - q_j(t_k))^2)``, the mean over the
            samples and the sum over the tracked joints (0.0 if none is tracked).
        ``peak_tau_Nm`` : dict of float, N m
            ``max_k |tau_j(t_k)|`` for every joint j.
        ``peak_tau_max_Nm`` : float, N m
            The largest of ``peak_tau_Nm``.
        ``peak_tau_fraction`` : dict of float (effort)
            ``peak_tau_Nm`` over the effort limit, for the joints that have one (1.0: the
            torque reached its limit).
        ``peak_tau_fraction_max`` : float (effort)
            The largest of ``peak_tau_fraction``.
        ``limit_margin_rad`` : dict of float, rad (range)
            Closest approach of each joint with finite limits to them:
            ``min_k min(q_j(t_k) - lower_j, upper_j - q_j(t_k))``, negative if the joint
            left its range.
        ``limit_side`` : dict of str (range)
            ``"lower"`` or ``"upper"``: the limit of that closest approach.
        ``closest_limit_joint`` : str, ``closest_limit_margin_rad`` : float (range)
            The joint with the smallest ``limit_margin_rad`` and that margin.
        ``left_limits`` : bool (range)
            Whether any joint was outside its position limits at any sample.
        ``time_inside_margin_s``, ``inside_margin_interval_s``, ``deepest_in_margin_rad``,
        ``inside_margin_joint``, ``inside_margin`` (range, with ``[null] limit_margin``)
            Time each joint spent inside its margin and where and how deep:
            :func:`nsctrl.null.inside.inside_metrics`.
    """
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    x_cmd = np.asarray(result.x_cmd, dtype=float)
    q = np.asarray(result.q, dtype=float)
    q_cmd = np.asarray(result.q_cmd, dtype=float)
    tau = np.asarray(result.tau, dtype=float)
    tracked = [int(j) for j in result.tracked]
    robot = robot_of(result, robot)
    q_names, tau_names = joint_labels(robot, q.shape[1])
    e_o = orientation_error(result)

    e_x = np.linalg.norm(x - x_cmd, axis=1)
    reach_time, peak_after = _reach(t, e_x)

    floor = (floors or {}).get
    settling = {
        name: _settling_time(t, x[:, i], x[0, i], x_cmd[-1, i], floor(name, 0.0))
        for i, name in enumerate(POSITION_AXES[: x.shape[1]])
    }
    if e_o is not None:
        settling.update({name: _settling_time(t, e_o[:, i], e_o[0, i], 0.0, floor(name, 0.0))
                         for i, name in enumerate(ORIENTATION_AXES)})
    settling.update({
        q_names[j]: _settling_time(t, q[:, j], q[0, j], q_cmd[-1, j], floor(q_names[j], 0.0)) for j in tracked
    })

    e_null = q_cmd[:, tracked] - q[:, tracked]
    peak_tau = np.abs(tau).max(axis=0)

    m = {"controller": str(result.controller), "final_work_error_m": float(e_x[-1])}
    if e_o is not None:
        e_o_norm = np.linalg.norm(e_o, axis=1)
        m["final_orientation_error_rad"] = float(e_o_norm[-1])
    m["final_joint_error_rad"] = {
        q_names[j]: float(abs(q[-1, j] - q_cmd[-1, j])) for j in tracked
    }
    m["reach_time_s"] = reach_time
    m["peak_work_deviation_after_reach_m"] = peak_after
    if e_o is not None:
        m["orientation_reach_time_s"], m["peak_orientation_deviation_after_reach_rad"] = \
            _reach(t, e_o_norm)
    t_d = disturbance_start(result)
    if t_d is not None:
        after = t >= t_d
        some = bool(after.any())
        m["disturbance_start_s"] = t_d
        m["peak_work_deviation_after_disturbance_m"] = float(e_x[after].max()) if some else None
        if e_o is not None:
            m["peak_orientation_deviation_after_disturbance_rad"] = \
                float(e_o_norm[after].max()) if some else None
        m["peak_joint_deviation_after_disturbance_rad"] = {
            q_names[j]: float(np.abs(q[after, j] - q_cmd[after, j]).max()) if some else None
            for j in tracked}
    m["settling_time_s"] = settling
    m["rms_null_error_rad"] = float(np.sqrt(np.mean(np.sum(e_null**2, axis=1))))
    m["peak_tau_Nm"] = {tau_names[j]: float(v) for j, v in enumerate(peak_tau)}
    m["peak_tau_max_Nm"] = float(peak_tau.max())

    limits = getattr(robot, "limits", None)
    if limits is not None:
        effort = np.asarray(limits.effort, float)
        limited = [j for j in range(q.shape[1]) if np.isfinite(effort[j]) and effort[j] > 0]
        if limited:
            m["peak_tau_fraction"] = {tau_names[j]: float(peak_tau[j] / effort[j]) for j in limited}
            m["peak_tau_fraction_max"] = max(m["peak_tau_fraction"].values())
        to_lower, to_upper = limit_margins(q, limits.lower, limits.upper)
        low, up = to_lower.min(axis=0), to_upper.min(axis=0)
        ranged = [j for j in range(q.shape[1]) if np.isfinite(low[j]) or np.isfinite(up[j])]
        if ranged:
            m["limit_margin_rad"] = {q_names[j]: float(min(low[j], up[j])) for j in ranged}
            m["limit_side"] = {q_names[j]: "lower" if low[j] <= up[j] else "upper" for j in ranged}
            closest = min(m["limit_margin_rad"], key=m["limit_margin_rad"].get)
            m["closest_limit_joint"] = closest
            m["closest_limit_margin_rad"] = m["limit_margin_rad"][closest]
            m["left_limits"] = bool(m["closest_limit_margin_rad"] < 0)
            null = getattr(getattr(result, "scenario", None), "null", None)
            if getattr(null, "limit_margin", None) is not None:  # limit avoidance (nsctrl.null)
                m.update(inside_metrics(t, q, limits.lower, limits.upper, null.limit_margin, q_names))
    return m


#: The entries :func:`format_metrics` shows with ``summary=True`` (the headline values).
SUMMARY = ("final_work_error_m", "final_orientation_error_rad", "final_joint_error_rad",
           "peak_work_deviation_after_reach_m", "peak_orientation_deviation_after_reach_rad",
           "peak_work_deviation_after_disturbance_m", "peak_orientation_deviation_after_disturbance_rad",
           "peak_joint_deviation_after_disturbance_rad",
           "settling_time_s", "rms_null_error_rad", "peak_tau_max_Nm", "peak_tau_fraction_max",
           "closest_limit_joint", "closest_limit_margin_rad", "left_limits", "inside_margin_joint",
           "inside_margin")


def _format_value(value) -> str:
    """A metric value as text: 4 significant digits, ``-`` for None or missing, yes/no."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def format_metrics(metrics_by_controller: dict[str, dict], summary: bool = False) -> str:
    """Aligned text table of metrics, one column per controller.

    Parameters
    ----------
    metrics_by_controller : dict of str to dict
        Column title (e.g. ``"pid"``) to the output of :func:`compute_metrics`.
        Nested entries become rows ``"key.subkey"``; a row missing in a column, and
        a value None (never reached, not settled), is shown as ``-``; a flag as
        ``yes``/``no``.
    summary : bool
        Only the headline entries of :data:`SUMMARY` (those present), in that order.

    Returns
    -------
    str
        The table, rows in order of first appearance, without a trailing newline.
    """
    if summary:
        metrics_by_controller = {name: {k: m[k] for k in SUMMARY if k in m}
                                 for name, m in metrics_by_controller.items()}
    flat = {name: flatten(m) for name, m in metrics_by_controller.items()}
    rows = list(dict.fromkeys(key for m in flat.values() for key in m if key != "controller"))
    header = ["metric", *flat]
    body = [[row, *(_format_value(m.get(row)) for m in flat.values())] for row in rows]
    widths = [max(len(line[c]) for line in [header, *body]) for c in range(len(header))]

    def render(line: list[str]) -> str:
        cells = [line[0].ljust(widths[0])] + [s.rjust(w) for s, w in zip(line[1:], widths[1:])]
        return "  ".join(cells).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([render(header), rule, *(render(line) for line in body)])
