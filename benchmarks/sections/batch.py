"""Throughput of nsctrl.simulate_batch against single runs, bitwise equal results."""

from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np

from benchmarks.common import CONTROLLERS, log, med, paper


def bench_batch(count: int, duration: float, trials: int) -> dict:
    """Single runs one after the other vs simulate_batch, alternating, ``trials`` times each."""
    from nsctrl.batch import simulate_batch
    from nsctrl.simulation import simulate

    scenarios = []
    for i in range(count):  # a gain sweep: work-space K_P x (1 .. 1.35), K_D x sqrt of it, both controllers
        kind = CONTROLLERS[i % 2]
        sc = paper(kind, duration=duration)
        k = 1.0 + 0.05 * (i // 2)
        work = dataclasses.replace(sc.work, K_P=tuple(k * v for v in sc.work.K_P),
                                   K_D=tuple(math.sqrt(k) * v for v in sc.work.K_D))
        scenarios.append(dataclasses.replace(sc, work=work))
    periods = sum(sc.n_periods for sc in scenarios)
    simulate(dataclasses.replace(scenarios[0], duration=0.01), progress=False)
    t_single, t_batch, same, loop_single, loop_batch = [], [], True, [], []
    for trial in range(trials):
        t0 = time.perf_counter()
        singles = [simulate(sc, progress=False) for sc in scenarios]
        t_single.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        batch = simulate_batch(scenarios, progress=trial == trials - 1)
        t_batch.append(time.perf_counter() - t0)
        # the C loop's own time per period, in this process and in the workers
        loop_single += [r.wall_time / sc.n_periods for r, sc in zip(singles, scenarios)]
        loop_batch += [r.wall_time / sc.n_periods for r, sc in zip(batch, scenarios)]
        same &= all(np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau) and
                    np.array_equal(a.state, b.state) for a, b in zip(singles, batch))
        del singles, batch
    ts, tb = med(t_single), med(t_batch)
    return {"scenarios": count, "periods": periods, "workers": min(os.cpu_count() or 1, count),
            "trials": trials, "single_s": ts, "batch_s": tb, "single_trials_s": t_single,
            "batch_trials_s": t_batch, "single_periods_per_s": periods / ts,
            "batch_periods_per_s": periods / tb, "speedup": ts / tb, "bitwise_equal": bool(same),
            "loop_us_per_period_single": 1e6 * med(loop_single),
            "loop_us_per_period_in_workers": 1e6 * med(loop_batch)}


NAME = "batch"


def run(cfg: dict, ctx, R: dict) -> dict:
    log(f"batch: {cfg['batch_scenarios']} scenarios x {cfg['batch_duration_s']:g} s")
    return {"batch": bench_batch(cfg["batch_scenarios"], cfg["batch_duration_s"], cfg["batch_trials"])}


def report(R: dict) -> None:
    """Single runs against simulate_batch."""
    b = R["batch"]
    print(f"\nBatch (median of {b['trials']}): {b['scenarios']} scenarios, {b['periods']:,} periods; single runs "
          f"{b['single_periods_per_s'] / 1e6:.2f} M periods/s, simulate_batch on {b['workers']} workers "
          f"{b['batch_periods_per_s'] / 1e6:.2f} M periods/s ({b['speedup']:.2f}x); "
          f"bitwise equal: {b['bitwise_equal']}\n  (the C loop per period: {b['loop_us_per_period_single']:.3f} us in "
          f"single runs, {b['loop_us_per_period_in_workers']:.3f} us in the workers)")
