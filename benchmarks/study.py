"""The study executors against ``simulate_batch`` on the same runs (``python -m benchmarks``).

A study of the paper scenario (both controllers x 40 values of dob.g_dis in 100-500 rad/s
x 25 of work.K_P[0] in 300-500 1/s^2 = 2,000 runs, all stable (``runs`` / 80 values of
work.K_P[0] for another size); shortened to
``duration`` s per run so that the comparison stays a couple of minutes) is run, in
each trial and one after the other:

- the same runs by hand, the baseline the targets compare with: a process pool of the same
  workers (``concurrent.futures``, fork) mapping ``simulate`` + ``compute_metrics`` over the
  study's own scenarios (built before the clock starts), one metrics dict back per run:
  the same amount of data as the study's one row per run;
- ``simulate_batch`` on those scenarios, for reference (it pickles the full Results back
  through the pool, 100x the data of a row, and computes no metrics);
- ``nsctrl.study.run`` on the local executor (2 workers), end to end: every run built
  and validated, run in tasks, metrics computed, parts written, the table assembled
  and written (results.parquet, results.csv, study.json);
- the same through a Dask ``LocalCluster`` of 2 single-threaded worker processes,
  started before the clock (its start-up is reported on its own).

The pool, simulate_batch and the local executor alternate, trial by trial; the Dask trials
come after them. Throughput = runs (or sampling periods) / wall time; the ratios are
medians of the trials over the pool's median (and, as before the baseline was made fair,
over simulate_batch's); the targets are the issue's: local >= 0.90, Dask >= 0.70. The CPU time per run (this process, the pools' workers, the cluster's
workers) is printed next to it: unlike the wall time it does not depend on what
else the machine runs. The three tables are checked to be bitwise equal (the study's) and the
metrics of a sample of runs against the batch's Results.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

TARGETS = {"local": 0.90, "dask": 0.70}

STUDY = """
name = "bench-study"
scenario = "paper"
controllers = ["pid", "nso"]
[set]
duration = {duration!r}
[sweeps.grid]
axes = [
  {{ field = "dob.g_dis", grid = {{ start = 100.0, stop = 500.0, num = 40 }} }},
  {{ field = "work.K_P[0]", grid = {{ start = 300.0, stop = 500.0, num = {num} }} }},
]
"""


def _median(xs):
    return statistics.median(xs)


def _cpu_s(client=None) -> float:
    """CPU seconds of this process and its reaped children (the pools' workers), and with a
    Dask ``client`` those of its workers (asked with ``client.run``)."""
    import resource

    def own() -> float:
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime

    reaped = resource.getrusage(resource.RUSAGE_CHILDREN)
    total = own() + reaped.ru_utime + reaped.ru_stime
    if client is not None:
        total += sum(client.run(own).values())
    return total


def _timed(times: dict, cpu: dict, kind: str, f, client=None):
    t0, c0 = time.perf_counter(), _cpu_s(client)
    out = f()
    times[kind].append(time.perf_counter() - t0)
    cpu[kind].append(_cpu_s(client) - c0)
    return out


def _metrics_row(sc) -> dict:
    """In a pool worker: one run and its metrics (what the study keeps of a run)."""
    from nsctrl.metrics import compute_metrics
    from nsctrl.simulation import simulate

    return compute_metrics(simulate(sc, progress=False))


def pool_metrics(scenarios, workers: int) -> list[dict]:
    """The study's runs by hand: a fork process pool of ``workers`` mapping simulate +
    compute_metrics over ``scenarios`` in chunks (4 per worker), one metrics dict back each."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    chunk = max(1, len(scenarios) // (4 * workers))
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(_metrics_row, scenarios, chunksize=chunk))


def bench_study(runs: int = 2000, duration: float = 1.0, trials: int = 3, workers: int = 2) -> dict:
    """Time simulate_batch, the local executor and a Dask LocalCluster on the same runs.

    simulate_batch and the local executor alternate first; the Dask trials follow, so that
    the cluster's client threads are not there while the other two run (with a thread in
    the process, their pools start by forkserver instead of fork).
    """
    from nsctrl.batch import simulate_batch
    from nsctrl.metrics import compute_metrics
    from nsctrl.study import run
    from nsctrl.study.plan import prepare
    from nsctrl.study.spec import study_from_text

    num = max(1, runs // 80)  # 2 controllers x 40 g_dis x num K_P
    study = study_from_text(textwrap.dedent(STUDY.format(duration=float(duration), num=num)),
                            "bench-study.toml")
    prepared = prepare(study)
    scenarios = prepared.scenarios
    n, periods = len(scenarios), int(prepared.periods.sum())
    tmp = Path(tempfile.mkdtemp(prefix="nsctrl-bench-study-"))
    times: dict[str, list[float]] = {"pool": [], "batch": [], "local": [], "dask": []}
    cpu: dict[str, list[float]] = {"pool": [], "batch": [], "local": [], "dask": []}
    try:
        for trial in range(trials):
            rows = _timed(times, cpu, "pool", lambda: pool_metrics(scenarios, workers))
            batch = _timed(times, cpu, "batch", lambda: simulate_batch(scenarios, workers=workers,
                                                                          progress=False))
            if trial == 0:  # the study's rows are the batch's runs: a sample of them
                expected = {i: compute_metrics(batch[i])["final_work_error_m"]
                            for i in range(0, n, max(1, n // 20))}
            del batch
            local = _timed(times, cpu, "local", lambda: run(study, out=tmp / "local", workers=workers))
            shutil.rmtree(tmp / "local")
        same = all(local["final_work_error_m"][i] == v == rows[i]["final_work_error_m"]
                   for i, v in expected.items())
        breakdown = {k: local.attrs["study"]["timings"][k] for k in ("prepare_s", "run_s", "assemble_s")}
        cluster_start, dask = _dask_trials(study, trials, workers, times, cpu, tmp)
        same &= dask.equals(local)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    med = {k: _median(v) for k, v in times.items()}
    out = {"runs": n, "periods": periods, "duration_s": duration, "workers": workers, "trials": trials,
           "cluster_start_s": cluster_start, "bitwise_equal": bool(same), "checked_against_batch": len(expected),
           "trials_s": times, "median_s": med,
           "runs_per_s": {k: n / v for k, v in med.items()},
           "periods_per_s": {k: periods / v for k, v in med.items()},
           "ratio_vs_pool": {k: med["pool"] / med[k] for k in ("local", "dask", "batch")},
           "ratio_vs_batch": {k: med["batch"] / med[k] for k in ("local", "dask")},
           "cpu_ms_per_run": {k: 1e3 * _median(v) / n for k, v in cpu.items()},
           "local_breakdown_s": breakdown, "cpu_count": os.cpu_count()}
    out["targets"] = [{"target": f"study_{k}_vs_pool_of_metrics_rows", "op": ">=", "limit": lim,
                       "value": out["ratio_vs_pool"][k], "met": bool(out["ratio_vs_pool"][k] >= lim)}
                      for k, lim in TARGETS.items()]
    return out


def _dask_trials(study, trials: int, workers: int, times: dict, cpu: dict, tmp: Path):
    """The study through a LocalCluster started (and timed) once, before the trials."""
    from distributed import Client, LocalCluster

    from nsctrl.study import run

    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        client.submit(sum, [0]).result()
        start = time.perf_counter() - t0
        for _ in range(trials):
            table = _timed(times, cpu, "dask", lambda: run(study, out=tmp / "dask", client=client), client)
            shutil.rmtree(tmp / "dask")
    return start, table


def report(s: dict) -> str:
    """The study block of the benchmark's printed report."""
    rows = [("pool: simulate + metrics, a row per run", "pool"),
            ("simulate_batch (Results, no metrics)", "batch"), ("study, local executor", "local"),
            ("study, Dask LocalCluster", "dask")]
    lines = [f"\nStudies (median of {s['trials']}): {s['runs']:,} runs of the paper scenario, "
             f"{s['duration_s']:g} s each ({s['periods']:,} periods), {s['workers']} workers"]
    for label, key in rows:
        ratio = "" if key == "pool" else f"   {s['ratio_vs_pool'][key]:.2f}x the pool"
        if key in s["ratio_vs_batch"]:
            ratio += f", {s['ratio_vs_batch'][key]:.2f}x simulate_batch"
        lines.append(f"  {label:<40} {s['median_s'][key]:7.2f} s  {s['runs_per_s'][key]:7.1f} runs/s  "
                     f"{s['periods_per_s'][key] / 1e6:5.2f} M periods/s  {s['cpu_ms_per_run'][key]:5.2f} ms CPU/run"
                     f"{ratio}")
    b = s["local_breakdown_s"]
    lines.append(f"  (local study: {b['prepare_s']:.2f} s building and validating the runs, {b['run_s']:.2f} s "
                 f"running, {b['assemble_s']:.2f} s assembling; the LocalCluster took {s['cluster_start_s']:.1f} s "
                 f"to start, outside the clock; tables bitwise equal: {s['bitwise_equal']})")
    for t in s["targets"]:
        lines.append(f"  target {t['target']}: {t['value']:.2f} {t['op']} {t['limit']:.2f}: "
                     f"{'met' if t['met'] else 'MISSED'}")
    return "\n".join(lines)


if __name__ == "__main__":  # a quick look: python -m benchmarks.study
    print(report(bench_study(runs=400, duration=1.0, trials=1)))
