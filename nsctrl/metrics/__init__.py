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

from ..spec.reader import flatten
from .families import final_errors, limit_summary, torque_metrics  # noqa: F401
from .reductions import Reductions, run_metrics
from .signals import (BAND_FRACTION, MIN_STEP, ORIENTATION_AXES, POSITION_AXES,  # noqa: F401
                      RunSignals, disturbance_end, disturbance_start, joint_labels, limit_margins,
                      orientation_error, robot_of, run_signals)


def compute_metrics(result, robot=None, floors: dict | None = None) -> dict:
    """Performance metrics of one run, family by family.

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
        ``"panda_joint3"`` for the Panda), in this order: ``controller``
        (``result.controller``, str); the entries of :func:`final_errors`,
        :meth:`Reductions.reach`, :meth:`Reductions.disturbance` (when the scenario has a
        ``[disturbance]``); ``settling_time_s`` (:meth:`Reductions.settling`, with
        ``floors``); ``rms_null_error_rad`` (:meth:`Reductions.rms_null_error`); the entries
        of :func:`torque_metrics` and :func:`limit_summary`. Entries marked (pose), (effort)
        and (range) there are present only when the run has an orientation error, finite
        effort limits, finite position limits.
    """
    robot = robot_of(result, robot)
    s = run_signals(result, robot)
    null = getattr(getattr(result, "scenario", None), "null", None)
    dt = float(s.t[1] - s.t[0]) if len(s.t) > 1 else 0.0
    return run_metrics(str(result.controller), s, s, len(s.t), (s,), disturbance_start(result),
                       dt, getattr(robot, "limits", None), getattr(null, "limit_margin", None),
                       floors)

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
