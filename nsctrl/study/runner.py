"""One task of a study in a worker: its runs, one after the other, each a row.

A row holds the run's index, its outcome, the rule that decided it and the reason
with the numbers behind it (``outcome.envelope_ratio``, ``outcome.torque_ratio``,
...: nsctrl.study.outcome, by the study's ``[outcome]`` rules), the time it reached
and the flattened metrics of ``metrics.json`` (nsctrl.metrics.compute_metrics, with
the settling bands widened to the run's noise floor), and with a ``[check]`` the
verdicts of Assumptions 1-4 and the DOB limits (nsctrl.analysis, as nsctrl.check
computes them). The outcome is computed here, from the whole Result, before it is
reduced to a row.

The metrics of a run that did not reach its end are left empty: final errors of a
divergence are no result. The parameters of a row are added by the study's own
process (they are the design's); the workers send back only what they computed.
"""

from __future__ import annotations

import math
import time

from .outcome import NUMBERS, OUTCOMES, Verdict, classify, signals_of
from .plan import Base

__all__ = ["run_task", "CHECK_COLUMNS", "OUTCOMES", "metric_dtype"]

#: The metrics that are no numbers (nsctrl.metrics, an arm with joint limits): the joint
#: names of ``closest_limit_joint`` and ``limit_side.<joint>``, and the flag ``left_limits``.
TEXT_METRICS = ("closest_limit_joint", "limit_side.")
FLAG_METRICS = ("left_limits",)


def metric_dtype(column: str) -> str:
    """The pandas dtype of a metric column, by its name alone (every part of a study gets
    the same dtypes, whichever runs its task holds)."""
    if column in FLAG_METRICS:
        return "boolean"
    if any(column == m or (m.endswith(".") and column.startswith(m)) for m in TEXT_METRICS):
        return "string"
    return "float64"

#: The check columns and their pandas dtypes.
CHECK_COLUMNS = {
    "check.assumption1": "boolean", "check.assumption2": "boolean",
    "check.assumption3": "boolean", "check.assumption4": "boolean",
    "check.proposition1": "boolean",
    "check.alpha_min": "float64", "check.alpha_max_torque": "float64",
    "check.alpha_max_acceleration": "float64",
    "check.dob_observer_limit_rad_s": "float64", "check.dob_loop_limit_rad_s": "float64",
    "check.dob_observer_ratio": "float64", "check.dob_loop_ratio": "float64",
}


def _ratio(g_dis: float, limit: float | None) -> float:
    """g_dis / limit: below 1 where the limit predicts stability."""
    if limit is None:
        return math.nan
    return g_dis / limit if limit > 0 else math.inf


def _check(base: Base, sc, result) -> dict:
    """Assumptions 1-4 and both DOB limits for the run's scenario (nsctrl.analysis)."""
    from ..analysis import analyse_scenario, region_from_result

    if base.region is not None:
        region, how = base.region, "the base run"
    else:
        region, how = region_from_result(result, base.check.configurations), "the run"
    a = analyse_scenario(sc, region, f"configurations of {how}", controller=sc.controller)
    row = dict.fromkeys(CHECK_COLUMNS, math.nan)
    row.update({k: None for k, t in CHECK_COLUMNS.items() if t == "boolean"})
    if a.assumptions is not None:
        for k, cond in a.assumptions.items():
            row[f"check.assumption{k}"] = cond.holds
        held = [cond.holds for cond in a.assumptions.values()]
        row["check.proposition1"] = None if None in held else all(held)
        row["check.alpha_min"] = a.alpha.lo
        row["check.alpha_max_torque"] = a.alpha.hi_torque
        row["check.alpha_max_acceleration"] = a.alpha.hi_acceleration
    g_dis = sc.dob.g_dis
    row["check.dob_observer_limit_rad_s"] = a.dob.max_stable_g_dis
    row["check.dob_loop_limit_rad_s"] = math.nan if a.dob_loop_limit is None else a.dob_loop_limit
    row["check.dob_observer_ratio"] = _ratio(g_dis, a.dob.max_stable_g_dis)
    row["check.dob_loop_ratio"] = _ratio(g_dis, a.dob_loop_limit)
    return row


def _judge(base: Base, sc, result) -> tuple[Verdict, dict]:
    """The verdict of a run that reached its end (nsctrl.study.outcome) and its metrics, the
    settling bands as wide as the verdict's."""
    from ..metrics import compute_metrics, robot_of

    robot = robot_of(result)
    sig = signals_of(result, base.rules, robot=robot)
    effort = getattr(getattr(robot, "limits", None), "effort", None)
    verdict = classify(sig, base.rules, base.nominal_peak(result.controller), effort)
    floors = {name: float(f) for name, f in zip(sig.names, sig.floor) if f > 0}
    return verdict, compute_metrics(result, robot, floors=floors)


def run_one(base: Base, index: int, sc) -> dict:
    """The row of run ``index``, scenario ``sc`` (without its parameters)."""
    from ..spec.reader import flatten
    from ..simulation import SimulationError, simulate

    row = {"run": index}
    try:
        result = simulate(sc, progress=False)
    except SimulationError as exc:
        result = exc.result
        stopped = " stopped at t = " in str(exc)
        verdict = Verdict("stopped" if stopped else "diverged", "simulator", str(exc),
                          dict.fromkeys(NUMBERS, math.nan))
        metrics = {}
    else:
        verdict, metrics = _judge(base, sc, result)
    row.update(outcome=verdict.outcome, rule=verdict.rule, reason=verdict.reason)
    row["t_end_s"] = float(result.t[-1]) if result is not None and len(result.t) else 0.0
    row.update({f"outcome.{k}": float(v) for k, v in verdict.numbers.items()})
    for key, value in flatten(metrics).items():
        if key != "controller":
            if metric_dtype(key) != "float64":
                row[key] = value
            else:
                row[key] = math.nan if value is None else float(value)
    if base.check is not None:
        row.update(_check(base, sc, result))
    return row


def run_task(base: Base, work) -> tuple[list[dict], float]:
    """The rows of ``work``, (index, Scenario) pairs, and the seconds they took."""
    t0 = time.perf_counter()
    rows = [run_one(base, index, sc) for index, sc in work]
    return rows, time.perf_counter() - t0


# --------------------------------------------------------------------------
# The local pool's workers: the Base arrives once, when a worker starts
# --------------------------------------------------------------------------

_BASE: Base | None = None


def init_worker(base: Base, robots: tuple) -> None:
    """Pool initializer: keep the Base, load the robots' libraries (nsctrl.Robot, once per
    worker, not per run); SIGINT is left to the parent
    (which ends the workers itself: a Ctrl-C at a terminal reaches the whole group), SIGTERM
    ends a worker (a forked one would otherwise have inherited the CLI's handler)."""
    import signal

    from ..model import Robot

    global _BASE
    _BASE = base
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for spec in robots:
        Robot(spec)


def run_task_in_pool(work) -> tuple[list[dict], float]:
    return run_task(_BASE, work)
