"""The generated blocks: each a function of fresh runs of the shipped scenarios, registered
in :data:`SCENARIO_TABLES` under the name its markers use (docsgen.registry joins them with the
studies' blocks).

Numbers are printed to the digits the docs quote: errors in scientific notation to two
significant digits, times, lengths and torques to three (docsgen.compare explains how a
fresh run is compared with them). Each scenario runs once per process (:func:`runs`).
"""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np

import nsctrl
from nsctrl.metrics import compute_metrics

KINDS = ("pid", "nso")


@cache
def runs(name: str, observer: bool = True) -> dict:
    """{controller: (Result, metrics)} of the shipped scenario ``name`` (work-space observer on
    or off), simulated once per process."""
    out = {}
    for kind in KINDS:
        sc = nsctrl.load_scenario(name, controller=kind)
        if not observer:
            sc = dataclasses.replace(sc, work=dataclasses.replace(sc.work, observer=False))
        r = nsctrl.simulate(sc, progress=False)
        out[kind] = (r, compute_metrics(r))
    return out


def sig(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits, trailing zeros kept (``1.00``, ``15.3``, ``141``)."""
    return f"{value:#.{digits}g}".rstrip(".")


def sci(value: float) -> str:
    """Two significant digits in scientific notation without exponent padding (``3.2e-6``)."""
    mantissa, exponent = f"{value:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    rule = "|" + "---|" * len(header)
    lines = ["|" + "".join(f" {c} |" if c else " |" for c in cells) for cells in (header, *rows)]
    return "\n".join([lines[0], rule, *lines[1:]])


def joint_names(r) -> list[str]:
    """The joint names of a run's robot (q1, q2, ... where it names none)."""
    n = r.q.shape[1]
    names = getattr(r.scenario.robot, "joint_names", None)
    return list(names) if names is not None and len(names) == n else [f"q{j + 1}" for j in range(n)]


def _peak_torque(r, m: dict, fraction: bool) -> str:
    """``141 N m (t = 0)`` or ``87 N m, joint 4 (100 %, t = 0)``."""
    k, j = np.unravel_index(np.argmax(np.abs(r.tau)), r.tau.shape)
    value, t = sig(float(np.abs(r.tau[k, j]))), sig(float(r.t[k])) if r.t[k] else "0"
    if not fraction:
        return f"{value} N m (t = {t})"
    share = sig(100 * m["peak_tau_fraction"][joint_names(r)[j]])
    return f"{value} N m, joint {j + 1} ({share} %, t = {t})"


def paper_metrics() -> str:
    """README: the paper scenario's metrics table, both controllers."""
    cols = runs("paper")
    rows = [["final work-space error"], ["final q1 / q4 error"],
            ["peak work-space deviation after first reaching x_cmd"], ["2 % settling time x / y"],
            ["2 % settling time q1 / q4"], ["RMS null-space error"], ["peak torque"]]
    for kind in KINDS:
        r, m = cols[kind]
        e, s = m["final_joint_error_rad"], m["settling_time_s"]
        rows[0].append(f"{sci(m['final_work_error_m'])} m")
        rows[1].append(f"{sci(e['q1'])} / {sci(e['q4'])} rad")
        rows[2].append(f"{sig(1e3 * m['peak_work_deviation_after_reach_m'])} mm")
        rows[3].append(f"{sig(s['x'])} / {sig(s['y'])} s")
        rows[4].append(f"{sig(s['q1'])} / {sig(s['q4'])} s")
        rows[5].append(f"{sig(m['rms_null_error_rad'], 2)} rad")
        rows[6].append(_peak_torque(r, m, fraction=False))
    return table(["metric", "null-space PID", "null-space observer"], rows)


def paper_without_observer() -> str:
    """README, inline: the paper arm's work-space error after 0.5 s without the observer."""
    def peak(cols, kind):
        r = cols[kind][0]
        return 1e3 * np.linalg.norm(r.x - r.x_cmd, axis=1)[r.t > 0.5].max()

    off, on = runs("paper", observer=False), runs("paper")
    return (f"{sig(peak(off, 'pid'))} mm (PID) and {sig(peak(off, 'nso'))} mm (observer) instead "
            f"of {sig(peak(on, 'pid'))} and {sig(peak(on, 'nso'))} mm")


def paper_peaks_rounded() -> str:
    """README, inline: the paper scenario's peak work-space deviations after reaching x_cmd, in
    whole mm."""
    peak = {kind: 1e3 * runs("paper")[kind][1]["peak_work_deviation_after_reach_m"] for kind in KINDS}
    return f"within {peak['pid']:.0f} mm with the PID,\n{peak['nso']:.0f} mm with the observer"


def _joints(r, values: dict, unit: str, digits=None) -> str:
    """``q3 1.4e-5 rad`` or ``q1, q3, q5, q7: 1.9e-3, 1.6e-3, 2.6e-4, 3.2e-4 rad`` (1-based)."""
    names = joint_names(r)
    fmt = sci if digits is None else (lambda v: sig(v, digits))
    labels = [f"q{names.index(k) + 1}" for k in values]
    nums = [fmt(v) for v in values.values()]
    if len(labels) == 1:
        return f"{labels[0]} {nums[0]} {unit}"
    return f"{', '.join(labels)}: {', '.join(nums)} {unit}"


def _panda_column(r, m: dict) -> list[str]:
    s, pose = m["settling_time_s"], "final_orientation_error_rad" in m
    names = joint_names(r)
    tracked = {k: s[k] for k in m["final_joint_error_rad"]}
    closest = m["closest_limit_joint"]
    reach = sig(m["reach_time_s"], 2)
    return [
        f"{sci(m['final_work_error_m'])} m",
        f"{sci(m['final_orientation_error_rad'])} rad" if pose else "(free)",
        _joints(r, m["final_joint_error_rad"], "rad"),
        f"{reach} / {sig(m['orientation_reach_time_s'], 2)} s" if pose else f"{reach} s",
        f"{sig(1e3 * m['peak_work_deviation_after_reach_m'], 2)} mm",
        f"{sig(1e3 * m['peak_orientation_deviation_after_reach_rad'])} mrad" if pose else "",
        " / ".join(sig(s[a]) for a in "xyz") + " s",
        " / ".join(sig(s[a]) for a in ("rx", "ry", "rz")) + " s" if pose else "",
        _joints(r, tracked, "s", digits=3),
        f"{sig(m['rms_null_error_rad'], 2)} rad",
        _peak_torque(r, m, fraction=True),
        f"joint {names.index(closest) + 1}, {sig(m['closest_limit_margin_rad'], 2)} rad from its "
        f"{m['limit_side'][closest]}",
        "yes" if m["left_limits"] else "no",
    ]


def panda_metrics() -> str:
    """README: the Panda scenarios' metrics table, both controllers."""
    labels = ["final position error", "final orientation error", "final null-space joint errors",
              "reach time (2 %), position / orientation", "peak position error after reach",
              "peak orientation error after reach", "2 % settling x / y / z",
              "2 % settling rx / ry / rz", "2 % settling of the null-space joints",
              "RMS null-space error", "peak torque (fraction of its limit)",
              "closest approach to a joint limit", "a joint left its range"]
    columns = [_panda_column(*runs(name)[kind]) for name in ("panda-pose", "panda-position")
               for kind in KINDS]
    rows = [[label, *(c[i] for c in columns)] for i, label in enumerate(labels)]
    return table(["metric", "pose, PID", "pose, observer", "position, PID", "position, observer"], rows)


#: name (as in the markers) -> the function writing the block, for the shipped scenarios
#: (docsgen.registry adds the studies').
SCENARIO_TABLES = {
    "paper-metrics": paper_metrics,
    "paper-without-observer": paper_without_observer,
    "paper-peaks-rounded": paper_peaks_rounded,
    "panda-metrics": panda_metrics,
}
