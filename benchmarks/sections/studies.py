"""The study executors (local, Dask) against simulate_batch on the same runs
(benchmarks/study.py)."""

from __future__ import annotations

from benchmarks import study
from benchmarks.common import log

NAME = "study"


def run(cfg: dict, ctx, R: dict) -> dict:
    log(f"study: {cfg['study_runs']} runs x {cfg['study_duration_s']:g} s, simulate_batch / local / Dask")
    return {"study": study.bench_study(cfg["study_runs"], cfg["study_duration_s"], cfg["study_trials"])}


def report(R: dict) -> None:
    print(study.report(R["study"]))
