"""Tracking metrics of a run with a moving command (docs/controller.md, "Trajectories").

Over the window of the path, from its first to its last time (the task path, else the
null-space path): RMS and peak of the position error |x_cmd(t) - x(t)| (m), of the
orientation error |Log(R_cmd R^T)| (rad, pose task) and of each tracked joint's
q_cmd - q (rad); and the lag, the time shift tau in [-LAG_RANGE[0], LAG_RANGE[1]] that
minimises the RMS of x(t) - x_cmd(t - tau) (by a grid of LAG_STEP, then a parabola
through the three best), s.
"""

from __future__ import annotations

import numpy as np

from .command import Command

LAG_RANGE = (0.02, 0.1)  # s: lags searched from -0.02 to +0.1 s
LAG_STEP = 1e-3          # s


def window(scenario) -> tuple[float, float] | None:
    """(t_first, t_last) of the task path, else of the null path; None without a path."""
    path = scenario.work.path or scenario.null.path
    return (path.t[0], path.t[-1]) if path is not None else None


def lag(t, x, command: Command) -> float:
    """The shift tau (s) minimising the RMS of x(t) - x_cmd(t - tau)."""
    taus = np.arange(-LAG_RANGE[0], LAG_RANGE[1] + LAG_STEP / 2, LAG_STEP)
    rms = np.array([np.sqrt(np.mean(np.sum((x - command.position(t - tau)) ** 2, axis=1)))
                    for tau in taus])
    k = int(np.clip(np.argmin(rms), 1, len(taus) - 2))
    a, b, c = rms[k - 1:k + 2]
    den = a - 2 * b + c
    return float(taus[k] + (0.5 * LAG_STEP * (a - c) / den if den > 0 else 0.0))


def tracking_metrics(result, robot) -> dict | None:
    """The metrics above for a :class:`~nsctrl.simulation.Result` of a scenario with a path
    (None without one); ``robot`` gives the layout of r (its Library)."""
    sc = result.scenario
    span = window(sc)
    if span is None:
        return None
    cmd = Command(sc, robot.lib.layout(sc.law, "r"))
    t = np.asarray(result.t)
    sel = (t >= span[0]) & (t <= span[1])
    out = {"window_s": [float(span[0]), float(span[1])]}
    p = result.x.shape[1]
    if sc.work.path is not None:
        e = np.linalg.norm(result.x_cmd[sel] - result.x[sel], axis=1)
        out.update(rms_position_error_m=float(np.sqrt(np.mean(e**2))),
                   peak_position_error_m=float(e.max()),
                   lag_s=lag(t[sel], result.x[sel], cmd))
        if result.e_x.shape[1] > p:
            eo = np.linalg.norm(result.e_x[sel, p:], axis=1)
            out.update(rms_orientation_error_rad=float(np.sqrt(np.mean(eo**2))),
                       peak_orientation_error_rad=float(eo.max()))
    names = getattr(robot, "joint_names", None) or [f"q{j + 1}" for j in range(sc.n)]
    joints = {}
    for j in result.tracked:
        e = result.q_cmd[sel, j] - result.q[sel, j]
        joints[names[j]] = {"rms_rad": float(np.sqrt(np.mean(e**2))),
                            "peak_rad": float(np.abs(e).max())}
    out["null_joints"] = joints
    return out
