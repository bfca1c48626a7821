"""The blocks of the shipped ``stability-map`` study (the paper arm's null-space PID over
K_P x K_I and g_dis x K_D), from its committed table (docsgen.studies).

The *edge* of a column of a map is where its runs stop settling or converging as the
swept value grows: the last settled run, the last settled or converging one, the first
unstable, diverged or stopped one, the first diverged one; beside it, the last value where
Assumptions 3-4 hold and the first where the linearised whole-loop DOB limit falls below
the run's g_dis (``check.dob_loop_ratio`` > 1).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

import nsctrl

from .studies import counts, results, value
from .tables import table

#: A run that neither settled nor is still converging (the far side of a map's edge).
LOST = ("unstable", "diverged", "stopped")

KP, KI, KD, GDIS = ("controllers.pid.K_P[0]", "controllers.pid.K_I[0]", "controllers.pid.K_D[0]",
                    "dob.g_dis")


def map_counts() -> str:
    """study-results.md, inline: the outcomes of all of stability-map's runs."""
    return counts(results("stability-map"))


def gains_counts() -> str:
    """studies.md, inline: the outcomes of the K_P x K_I sweep."""
    return counts(_sweep("stability-map", "gains"))


def observer_counts() -> str:
    """studies.md, inline: the outcomes of the g_dis x K_D sweep."""
    return counts(_sweep("stability-map", "observer"))


def _sweep(study: str, sweep: str) -> pd.DataFrame:
    return results(study)[results(study)["sweep"] == sweep]


def _first(col: pd.DataFrame, key: str, mask) -> float | None:
    """The lowest ``key`` of the rows ``mask`` selects (None: none)."""
    picked = col.loc[np.asarray(mask, bool), key]
    return float(picked.min()) if len(picked) else None


def _last(col: pd.DataFrame, key: str, mask) -> float | None:
    picked = col.loc[np.asarray(mask, bool), key]
    return float(picked.max()) if len(picked) else None


def _holds34(col: pd.DataFrame) -> np.ndarray:
    return (col["check.assumption3"].fillna(False) & col["check.assumption4"].fillna(False)).to_numpy(bool)


def edge(col: pd.DataFrame, key: str) -> dict:
    """The simulated edge of one column of a map along ``key`` (ascending)."""
    out = col["outcome"]
    return {
        "settled": _last(col, key, out == "settled"),
        "held": _last(col, key, out.isin(("settled", "converging"))),
        "lost": _first(col, key, out.isin(LOST)),
        "diverged": _first(col, key, out == "diverged"),
        "unstable_loop": _first(col, key, col["check.dob_loop_ratio"] > 1),
        "holds34": _last(col, key, _holds34(col)),
    }


def _columns(sweep: str, across: str, along: str):
    """(value of ``across``, that column sorted along ``along``) of a map sweep."""
    rows = _sweep("stability-map", sweep)
    return [(v, col.sort_values(along)) for v, col in rows.groupby(across)]


def gains_edge() -> str:
    """studies.md: per K_P column of the K_P x K_I map, where the runs stop settling and
    where the conditions stop, as ratios K_I / K_P (the grid's, to three digits)."""
    rows = []
    for kp, col in _columns("gains", KP, KI):
        e = edge(col, KI)
        ratio = (lambda v: "-" if v is None else value(v / kp))
        rows.append([value(kp), ratio(e["settled"]), ratio(e["held"]), ratio(e["lost"]),
                     ratio(e["diverged"]), ratio(e["holds34"]), ratio(e["unstable_loop"])])
    return table(["K_P", "settled up to", "settled or converging up to", "unstable or worse from",
                  "diverged from", "Assumptions 3-4 hold up to",
                  "whole-loop DOB limit below g_dis from"], rows)


def _agreement(sweep: str, across: str, along: str) -> str:
    """Per column of a map, the first cell the linearised whole loop calls unstable against
    the first unstable-or-worse cell, in grid steps, as :func:`offsets_text` words it."""
    offsets = []
    for _v, col in _columns(sweep, across, along):
        e = edge(col, along)
        if e["lost"] is None or e["unstable_loop"] is None:
            continue
        grid = col[along].to_numpy()
        offsets.append(int(np.searchsorted(grid, e["unstable_loop"]) - np.searchsorted(grid, e["lost"])))
    return offsets_text(offsets)


def gains_agreement() -> str:
    """studies.md, inline: how the whole-loop DOB limit predicts the K_P x K_I edge."""
    return _agreement("gains", KP, KI)


def offsets_text(offsets: list[int]) -> str:
    """``to the cell in 11 of the 13 columns ..., one cell early in 1, ...``: where a column's
    first cell the linearised whole loop calls unstable lies against its simulated edge."""
    n = len(offsets)
    text = f"to the cell in {offsets.count(0)} of the {n} columns with an edge on the grid"
    named = {-1: "one cell early (below the simulated edge)", 1: "one cell late"}
    for k, words in named.items():
        if offsets.count(k):
            text += f", {words} in {offsets.count(k)}"
    other = n - sum(offsets.count(k) for k in (0, -1, 1))
    return text + (f", further off in {other}" if other else "")


def observer_edge() -> str:
    """studies.md: per K_D of the g_dis x K_D map, both DOB limits and where the runs stop
    settling (rad/s). The whole-loop limit is the largest the column's checks found (a
    check at a g_dis where the linearised loop is unstable reports 0:
    nsctrl.analysis.margins.sampled_loop_limit), beside the first g_dis it calls unstable."""
    rows = []
    for kd, col in _columns("observer", KD, GDIS):
        e = edge(col, GDIS)
        loop = float(col["check.dob_loop_limit_rad_s"].max())
        alone = float(col["check.dob_observer_limit_rad_s"].max())
        show = (lambda v: "-" if v is None else value(v))
        rows.append([value(kd), value(loop), show(e["unstable_loop"]), value(alone), show(e["settled"]),
                     show(e["held"]), show(e["lost"]), show(e["diverged"]),
                     "yes" if _holds34(col).all() else "no"])
    return table(["K_D", "whole-loop DOB limit", "the linearised loop unstable from", "observer-alone limit",
                  "settled up to", "settled or converging up to", "unstable or worse from", "diverged from",
                  "Assumptions 3-4"], rows)


def observer_agreement() -> str:
    """studies.md, inline: the g_dis x K_D edge against the linearised whole loop's."""
    return _agreement("observer", KD, GDIS)


def gains_conditions() -> str:
    """studies.md, inline: the line below which Assumptions 3-4 hold on the K_P x K_I map,
    K_I = 7/8 alpha_max K_P (alpha_max: for the torque-level loop (23), and with J_vn = I)."""
    rows = _sweep("stability-map", "gains")
    torque = 7 / 8 * float(rows["check.alpha_max_torque"].max())
    accel = 7 / 8 * float(rows["check.alpha_max_acceleration"].max())
    return f"K_I = {value(torque)} K_P (J_vn = I: {value(accel)} K_P)"


def gains_gap() -> str:
    """studies.md, inline: how far beyond the last cell where Assumptions 3-4 hold the runs
    turn unstable, as a factor in K_I over the columns that have both."""
    gaps = []
    for _kp, col in _columns("gains", KP, KI):
        e = edge(col, KI)
        if e["lost"] is not None and e["holds34"] is not None:
            gaps.append(e["lost"] / e["holds34"])
    return f"a factor {value(min(gaps))}-{value(max(gaps))} in K_I"


def observer_bound() -> str:
    """studies.md, inline: Ts g_dis rho(J_n R^-1) over the base run at the paper scenario's
    g_dis, 2 g_dis / (its limit), and for a plant 30 % lighter (the limit scales with the
    plant's inertia)."""
    g_dis = nsctrl.load_scenario("paper").dob.g_dis
    limit = float(_sweep("stability-map", "observer")["check.dob_observer_limit_rad_s"].max())
    return (f"{2 * g_dis / limit:.2f} over the paper run) scales with the inverse of the plant's "
            f"inertia: a plant 30 % lighter everywhere gives about {2 * g_dis / (0.7 * limit):.2f}")
