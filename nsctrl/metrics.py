"""Scalar performance metrics of one simulation run.

The functions work on any object with the attributes of a simulation result
(``t``, ``x``, ``x_cmd``, ``q``, ``q_cmd``, ``tau``, ``tracked``, ``controller``);
they do not depend on the rest of nsctrl. All times are absolute sample times of
``result.t`` in s, work-space quantities are in m, joint quantities in rad and
torques in N m. Every value returned is a plain Python ``float``, ``dict``,
``None`` or ``str``, so the metrics can be written to JSON directly.
"""

from __future__ import annotations

import numpy as np

#: Fraction of the initial error that defines the reach time and the settling band.
BAND_FRACTION = 0.02
#: Lower bound of the step size used for a settling band (m for x, y; rad for joints),
#: so that an axis that hardly moves does not get a band of zero width.
MIN_STEP = 1e-3


def _joint_name(j: int) -> str:
    """1-based joint-angle name of the 0-based joint index ``j``, e.g. ``"q1"``."""
    return f"q{j + 1}"


def _settling_time(t: np.ndarray, y: np.ndarray, y0: float, y_final: float) -> float | None:
    """2 % settling time of the signal ``y`` towards ``y_final``.

    Band half-width ``BAND_FRACTION * max(|y_final - y0|, MIN_STEP)``. Returns the
    time of the last sample outside the band, 0.0 if no sample is outside, and
    ``None`` if the last sample is still outside.
    """
    band = BAND_FRACTION * max(abs(y_final - y0), MIN_STEP)
    outside = np.flatnonzero(np.abs(y - y_final) > band)
    if outside.size == 0:
        return 0.0
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1]])


def compute_metrics(result) -> dict:
    """Performance metrics of one run.

    Parameters
    ----------
    result : object
        Simulation result with ``t`` (N,) s, ``x`` and ``x_cmd`` (N, 2) m,
        ``q`` and ``q_cmd`` (N, n) rad, ``tau`` (N, n) N m, ``tracked`` (0-based
        indices of the joints with a joint command) and ``controller`` (str).

    Returns
    -------
    dict
        With ``e_x(t) = |x(t) - x_cmd(t)|`` (Euclidean norm), T the last sample and
        joint names 1-based (``"q1"``, ``"tau1"``):

        ``controller`` : str
            ``result.controller``.
        ``final_work_error_m`` : float, m
            ``e_x(T)``.
        ``final_joint_error_rad`` : dict of float, rad
            ``|q_j(T) - q_cmd_j(T)|`` for each tracked joint j.
        ``reach_time_s`` : float or None, s
            First sample time with ``e_x(t) <= 0.02 e_x(0)``; None if never.
        ``peak_work_deviation_after_reach_m`` : float or None, m
            ``max e_x(t)`` over the samples from the reach time on; None if never
            reached.
        ``settling_time_s`` : dict of (float or None), s
            2 % settling times of ``"x"``, ``"y"`` and of each tracked joint towards
            its final command ``c = x_cmd_i(T)`` (resp. ``q_cmd_j(T)``): the band is
            ``|y - c| <= 0.02 max(|c - y(0)|, 1e-3)`` (1e-3 m or rad). The value is
            the time of the last sample outside the band (the settling time up to
            one sample period), 0.0 if never outside, None if still outside at T.
        ``rms_null_error_rad`` : float, rad
            ``sqrt(mean_k sum_j (q_cmd_j(t_k) - q_j(t_k))^2)``, the mean over the
            samples and the sum over the tracked joints (0.0 if none is tracked).
        ``peak_tau_Nm`` : dict of float, N m
            ``max_k |tau_j(t_k)|`` for every joint j.
        ``peak_tau_max_Nm`` : float, N m
            The largest of ``peak_tau_Nm``.
    """
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.x, dtype=float)
    x_cmd = np.asarray(result.x_cmd, dtype=float)
    q = np.asarray(result.q, dtype=float)
    q_cmd = np.asarray(result.q_cmd, dtype=float)
    tau = np.asarray(result.tau, dtype=float)
    tracked = [int(j) for j in result.tracked]

    e_x = np.linalg.norm(x - x_cmd, axis=1)
    reached = np.flatnonzero(e_x <= BAND_FRACTION * e_x[0])
    if reached.size:
        reach_time = float(t[reached[0]])
        peak_after = float(e_x[reached[0]:].max())
    else:
        reach_time = peak_after = None

    settling = {
        name: _settling_time(t, x[:, i], x[0, i], x_cmd[-1, i])
        for i, name in enumerate(("x", "y"))
    }
    settling.update({
        _joint_name(j): _settling_time(t, q[:, j], q[0, j], q_cmd[-1, j]) for j in tracked
    })

    e_null = q_cmd[:, tracked] - q[:, tracked]
    peak_tau = np.abs(tau).max(axis=0)

    return {
        "controller": str(result.controller),
        "final_work_error_m": float(e_x[-1]),
        "final_joint_error_rad": {
            _joint_name(j): float(abs(q[-1, j] - q_cmd[-1, j])) for j in tracked
        },
        "reach_time_s": reach_time,
        "peak_work_deviation_after_reach_m": peak_after,
        "settling_time_s": settling,
        "rms_null_error_rad": float(np.sqrt(np.mean(np.sum(e_null**2, axis=1)))),
        "peak_tau_Nm": {f"tau{j + 1}": float(v) for j, v in enumerate(peak_tau)},
        "peak_tau_max_Nm": float(peak_tau.max()),
    }


def _flatten(metrics: dict, prefix: str = "") -> dict:
    """Nested metrics as ``{"key.subkey": value}``, in insertion order."""
    flat = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def _format_value(value) -> str:
    """A metric value as text: 4 significant digits, ``-`` for None or missing."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def format_metrics(metrics_by_controller: dict[str, dict]) -> str:
    """Aligned text table of metrics, one column per controller.

    Parameters
    ----------
    metrics_by_controller : dict of str to dict
        Column title (e.g. ``"pid"``) to the output of :func:`compute_metrics`.
        Nested entries become rows ``"key.subkey"``; a row missing in a column, and
        a value None (never reached, not settled), is shown as ``-``.

    Returns
    -------
    str
        The table, rows in order of first appearance, without a trailing newline.
    """
    flat = {name: _flatten(m) for name, m in metrics_by_controller.items()}
    rows = list(dict.fromkeys(key for m in flat.values() for key in m if key != "controller"))
    header = ["metric", *flat]
    body = [[row, *(_format_value(m.get(row)) for m in flat.values())] for row in rows]
    widths = [max(len(line[c]) for line in [header, *body]) for c in range(len(header))]

    def render(line: list[str]) -> str:
        cells = [line[0].ljust(widths[0])] + [s.rjust(w) for s, w in zip(line[1:], widths[1:])]
        return "  ".join(cells).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([render(header), rule, *(render(line) for line in body)])
