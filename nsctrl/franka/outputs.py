"""What a robot run writes (docs/franka.md): the outputs of a simulation plus the robot's.

``DIR/<controller>.npz`` and ``.csv``: every cycle, the signals of a simulation
(:class:`nsctrl.simulation.Result`: t, q, dq, tau, x, e_x, x_cmd, q_cmd, the observer
estimates, ...) and the robot's: ``tau_J`` (measured joint torques), ``tau_ext`` (its
external-torque estimate), ``tau_law`` (the law's torque before the limits), ``bite``
(the torque a limit cut), ``compute_us`` (state arrival -> write call), ``duration_ms``
(libfranka's Duration since the previous state), ``success`` (the command success rate).
``DIR/metrics.json``: nsctrl.metrics of the run plus ``robot`` (outcome, timing, limit
events, model check); the figures of a simulation and ``<controller>_timing``. The same for
the pre-flight prediction with the prefix ``preflight_``. Every file is written atomically
(nsctrl.io): on every exit path the data recorded so far is complete.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..spec import Scenario
from ..library import unpack
from ..io import save_figure, write_csv, write_json, write_npz
from ..metrics import compute_metrics
from ..model import Robot
from ..simulation import Result
from .commands import Targets

ROBOT_SIGNALS = ("tau_J", "tau_ext", "tau_law", "bite", "compute_us", "duration_ms", "success")


def to_result(run: Scenario, model: Robot, arrays: dict, Rt: np.ndarray, completed: bool) -> Result:
    """The recorded cycles as a :class:`~nsctrl.simulation.Result` (for metrics and figures)."""
    lay = model.manifest["params"][run.law]
    y, s = unpack(arrays["y"], lay["y"]), unpack(arrays["s"], lay["s"])
    q, k = arrays["q"], len(arrays["t"])
    xc = unpack(Rt[:k], lay["r"])["x_cmd"].copy()
    points = model.points_along(q) if k and np.all(np.isfinite(q)) else np.zeros((k, run.n + 1, 3))
    return Result(scenario=run, controller=run.gains.kind, t=arrays["t"], q=q, dq=arrays["dq"],
                  tau=arrays["tau"], x=y["x"], e_x=y["e_x"], xd=y["xd"], x_cmd=xc,
                  q_cmd=y["q_cmd"], xdd_dis_hat=y["xdd_dis_hat"], tau_dis_hat=y["tau_dis_hat"],
                  qdd_ref_work=y["qdd_ref_work"], qdd_ref_null=y["qdd_ref_null"],
                  qdd_dis_hat=y["qdd_dis_hat"], z=s["z"] if "z" in s else np.zeros_like(q),
                  cond_JJT=y["cond_JJT"][:, 0], state=arrays["s"], points=points,
                  tracked=run.tracked, tau_ext=arrays["tau_ext"], completed=completed)


def timing(arrays: dict) -> dict:
    """Compute time (us: median, p99, p99.9, max), Durations (ms: counts of 1 ms and longer)
    and the command success rate (min, last) of a run."""
    c, d, s = arrays["compute_us"], arrays["duration_ms"], arrays["success"]
    if not len(c):
        return {"cycles": 0}
    rounded = np.rint(d[1:]).astype(int) if len(d) > 1 else np.zeros(0, int)
    return {"cycles": int(len(c)),
            "compute_us": {"median": float(np.median(c)), "p99": float(np.percentile(c, 99)),
                           "p99.9": float(np.percentile(c, 99.9)), "max": float(np.max(c))},
            "duration_ms": {"max": float(np.max(d[1:])) if len(d) > 1 else 0.0,
                            "cycles_of_1ms": int(np.sum(rounded == 1)),
                            "longer": int(np.sum(rounded > 1)),
                            "lost_cycles": int(np.sum(np.maximum(rounded - 1, 0)))},
            "success_rate": {"min": float(np.min(s)), "last": float(s[-1])}}


def limit_events(arrays: dict, Ts: float) -> dict:
    """When and how much a torque limit bit (cycles, first time s, largest cut N m)."""
    b = arrays["bite"]
    hit = np.flatnonzero(b > 0)
    return {"cycles": int(len(hit)), "first_s": float(hit[0] * Ts) if len(hit) else None,
            "last_s": float(hit[-1] * Ts) if len(hit) else None,
            "max_Nm": float(b.max()) if len(b) else 0.0}


def plot_timing(axes, arrays: dict):
    """Compute time per cycle and libfranka's Durations (two axes); returns the axes."""
    ax1, ax2 = axes
    t = arrays["t"]
    ax1.plot(t, arrays["compute_us"], lw=0.5, color="C0")
    ax1.set_ylabel("compute time (us)\nstate -> write")
    ax1.set_yscale("log")
    ax1.grid(True, alpha=0.3)
    ax2.plot(t, arrays["duration_ms"], lw=0.8, color="C1", label="Duration (ms)")
    ax2.plot(t, arrays["success"], lw=0.8, color="C2", label="success rate")
    ax2.set_xlabel("t (s)")
    ax2.legend(loc="lower right")
    ax2.grid(True, alpha=0.3)
    return axes


def figure_timing(arrays: dict, title: str):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5))
    axes = fig.subplots(2, 1, sharex=True)
    plot_timing(axes, arrays)
    axes[0].set_title(title)
    return fig


def write_run(out: Path, stem: str, run: Scenario, model: Robot, arrays: dict, Rt: np.ndarray,
              info: dict, *, completed: bool, plots: bool = True) -> Path:
    """Write one run (robot or pre-flight) as DIR/<stem>.npz/.csv, metrics and figures;
    returns the npz path. ``info`` goes into metrics.json under ``robot``."""
    out.mkdir(parents=True, exist_ok=True)
    result = to_result(run, model, arrays, Rt, completed)
    cols = {**result.arrays(), **{k: arrays[k] for k in ROBOT_SIGNALS}}
    write_npz(out / f"{stem}.npz", {**cols, "points": result.points,
                                    "tracked": list(result.tracked)})
    write_csv(out / f"{stem}.csv", cols)
    metrics = compute_metrics(result, model) if len(result.t) > 1 else {}
    info = {**info, "timing": timing(arrays), "limit_events": limit_events(arrays, run.Ts)}
    path = out / "metrics.json"
    write_json(path, {**_read(path), stem: {**metrics, "robot": info}})
    if plots and len(result.t) > 1:
        from .. import plots as figs

        save_figure(figs.figure_responses(result, robot=model), out / f"{stem}_responses.png")
        save_figure(figs.figure_arm(result, robot=model), out / f"{stem}_arm.png")
        save_figure(figure_timing(arrays, f"{run.name}/{stem}: loop timing"),
                    out / f"{stem}_timing.png")
    return out / f"{stem}.npz"


def _read(path: Path) -> dict:
    import json

    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def targets_info(tg: Targets) -> dict:
    """The measured start and the targets (for metrics.json)."""
    return {"q_start": tg.q0.tolist(), "p_start": tg.p0.tolist(), "p_target": tg.p1.tolist(),
            "R_start": tg.R0.tolist(), "R_target": None if tg.R1 is None else tg.R1.tolist(),
            "waypoints": [[t, q.tolist()] for t, q in tg.waypoints]}
