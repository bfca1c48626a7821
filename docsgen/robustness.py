"""The blocks of the shipped robustness studies (``robustness`` on the paper arm,
``panda-robustness`` on the Panda), from their committed tables (docsgen.studies).

Per sweep and controller: the median over the draws and the worst draw (the largest
value) of the final errors and of the peaks from the disturbance start on; the
null-space error of a row is its largest tracked joint's. Draw by draw, the PID's peak
over the observer's (every draw runs with both controllers: the same plant, loads and
noise).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .studies import results
from .tables import sci, sig, table

ARMS = {"paper arm": "robustness", "Panda": "panda-robustness"}
SWEEPS = ("nominal", "plant", "tip_force", "joint_torque", "noise", "combined")
#: The sweeps whose draws disturb the loop (the ratios are taken over these).
DISTURBING = ("tip_force", "joint_torque", "noise", "combined")


def _joints(rows: pd.DataFrame, prefix: str) -> pd.Series:
    """The largest entry of a per-joint metric group (``final_joint_error_rad.``, ...)."""
    return rows[[c for c in rows.columns if c.startswith(prefix)]].max(axis=1)


#: name -> how a row's value is read.
METRICS = {
    "final position": lambda r: r["final_work_error_m"],
    "peak position": lambda r: r["peak_work_deviation_after_disturbance_m"],
    "final orientation": lambda r: r["final_orientation_error_rad"],
    "peak orientation": lambda r: r["peak_orientation_deviation_after_disturbance_rad"],
    "final null-space": lambda r: _joints(r, "final_joint_error_rad."),
    "peak null-space": lambda r: _joints(r, "peak_joint_deviation_after_disturbance_rad."),
    "peak after reach": lambda r: r["peak_work_deviation_after_reach_m"],
    "rms null-space": lambda r: r["rms_null_error_rad"],
}


def pairs(study: str, sweep: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The PID's and the observer's rows of ``sweep``, draw by draw (checked: the same
    parameters in both)."""
    rows = results(study)
    rows = rows[rows["sweep"] == sweep].sort_values("run")
    pid, nso = rows[rows["controller"] == "pid"], rows[rows["controller"] == "nso"]
    params = list(rows.columns[3:list(rows.columns).index("outcome")])
    a, b = pid[params].reset_index(drop=True), nso[params].reset_index(drop=True)
    if len(a) != len(b) or not a.equals(b):
        raise ValueError(f"{study}: the {sweep} draws of the two controllers differ")
    return pid.reset_index(drop=True), nso.reset_index(drop=True)


def _cell(values: pd.Series, fmt=sci) -> str:
    """``median (worst)``, or the value of a single run."""
    v = values.to_numpy(float)
    return fmt(v[0]) if len(v) == 1 else f"{fmt(np.median(v))} ({fmt(v.max())})"


def _settled(rows: pd.DataFrame) -> str:
    return f"{int((rows['outcome'] == 'settled').sum())}/{len(rows)}"


def _arm_table(study: str, metrics: list[str]) -> str:
    out = []
    for sweep in SWEEPS:
        pid, nso = pairs(study, sweep)
        row = [sweep, f"{_settled(pid)} / {_settled(nso)}"]
        row += [f"{_cell(METRICS[m](pid))} / {_cell(METRICS[m](nso))}" for m in metrics]
        out.append(row)
    units = {m: "rad" if "orientation" in m or "null" in m else "m" for m in metrics}
    return table(["sweep", "settled", *(f"{m}, {units[m]}" for m in metrics)], out)


def paper_table() -> str:
    """studies.md: the paper arm's robustness table (PID / observer)."""
    return _arm_table("robustness", ["final position", "peak position", "final null-space",
                                     "peak null-space"])


def panda_table() -> str:
    """studies.md: the Panda's robustness table (PID / observer)."""
    return _arm_table("panda-robustness", ["final position", "peak position", "final orientation",
                                           "peak orientation", "final null-space", "peak null-space"])


def _mm(v: float) -> str:
    return sig(1e3 * v, 2)


def summary() -> str:
    """study-results.md: both arms side by side (medians, the worst draw in brackets)."""
    lines = [("settled", None, None), ("tip force: peak position error, mm", "tip_force", "peak position"),
             ("tip force: peak null-space error, rad", "tip_force", "peak null-space"),
             ("tip force: final position error, m", "tip_force", "final position"),
             ("joint torque: peak position error, mm", "joint_torque", "peak position"),
             ("joint torque: peak null-space error, rad", "joint_torque", "peak null-space"),
             ("noise: final position error, m", "noise", "final position"),
             ("combined: peak position error, mm", "combined", "peak position"),
             ("combined: peak null-space error, rad", "combined", "peak null-space")]
    rows = []
    for label, sweep, metric in lines:
        row = [label]
        for study in ARMS.values():
            if sweep is None:
                every = results(study)
                row.append(" / ".join(_settled(every[every["controller"] == k]) for k in ("pid", "nso")))
                continue
            fmt = _mm if "mm" in label else sci
            pid, nso = pairs(study, sweep)
            row.append(f"{_cell(METRICS[metric](pid), fmt)} / {_cell(METRICS[metric](nso), fmt)}")
        rows.append(row)
    return table(["PID / observer", *ARMS], rows)


def _ratios(study: str, sweep: str, metric: str) -> np.ndarray:
    pid, nso = pairs(study, sweep)
    return (METRICS[metric](pid) / METRICS[metric](nso)).to_numpy(float)


def _spread(r: np.ndarray) -> str:
    lo, hi = np.percentile(r, [5, 95])
    return f"{sig(np.median(r), 3)} ({sig(lo, 3)}-{sig(hi, 3)})"


def ratios() -> str:
    """studies.md: per draw, the PID's peak over the observer's: median (5th-95th percentile)."""
    rows = []
    for arm, study in ARMS.items():
        for sweep in DISTURBING:
            pos, null = _ratios(study, sweep, "peak position"), _ratios(study, sweep, "peak null-space")
            rows.append([arm, sweep, _spread(pos), _spread(null), f"{int((null > 1).sum())}/{len(null)}"])
    return table(["arm", "sweep", "peak position, PID / observer", "peak null-space, PID / observer",
                  "draws with the PID's null-space peak larger"], rows)


def plant_effect() -> str:
    """studies.md, inline: the largest change the plant errors make to the peak error after
    the reach time and to the RMS null-space error, against the nominal run (%)."""
    parts = []
    for arm, study in ARMS.items():
        change = []
        for metric in ("peak after reach", "rms null-space"):
            for plant, nominal in zip(pairs(study, "plant"), pairs(study, "nominal")):
                ref = float(METRICS[metric](nominal).iloc[0])
                change.append(100 * np.abs(METRICS[metric](plant).to_numpy(float) / ref - 1).max())
        parts.append(f"{sig(max(change[:2]), 2)} % ({arm}; RMS null-space error {sig(max(change[2:]), 2)} %)")
    return "at most " + " and ".join(parts)

