"""Long runs in subprocesses: time and peak memory growth of 1,000,000 periods."""

from __future__ import annotations

import dataclasses
import gc
import json
import subprocess
import sys
import time

import numpy as np

from benchmarks.common import HERE, fmt, log, paper, table
from benchmarks.machine import peak_rss


def memory_child(periods: int, every: int) -> None:
    """In a fresh process: peak RSS before and after a run of ``periods`` periods."""
    from nsctrl.simulation import simulate

    sc = paper("pid")
    sc = dataclasses.replace(sc, duration=periods * sc.Ts, record_every=every)
    simulate(dataclasses.replace(sc, duration=0.01, record_every=1), progress=False)  # load, warm
    gc.collect()
    base, source = peak_rss()
    t0 = time.perf_counter()
    r = simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    peak, _ = peak_rss()
    roots = {}
    for name in (*r.SIGNALS, "state", "points"):
        a = getattr(r, name)
        while isinstance(a.base, np.ndarray):
            a = a.base
        roots[id(a)] = a.nbytes
    # the rec arrays of simulate (t, q, dq, tau, s, y) are the bases of the views above
    print(json.dumps({"periods": periods, "record_every": every, "samples": len(r.t), "wall_s": wall,
                      "loop_s": r.wall_time, "base_rss": base, "peak_rss": peak, "rss_source": source,
                      "recorded_bytes": int(sum(roots.values()))}))


def bench_memory(cases) -> list[dict]:
    out = []
    for periods, every in cases:
        res = subprocess.run([sys.executable, "-m", "benchmarks", "--memory-child", str(periods), str(every)],
                             capture_output=True, text=True, cwd=HERE.parent, timeout=600)
        if res.returncode:
            raise RuntimeError(f"memory run failed: {res.stderr.strip()[-500:]}")
        d = json.loads(res.stdout.strip().splitlines()[-1])
        d["growth_bytes"] = d["peak_rss"] - d["base_rss"]
        d["unexplained_bytes"] = d["growth_bytes"] - d["recorded_bytes"]
        out.append(d)
    return out


# ---------------------------------------------------------------------------------------
# batch


NAME = "memory"


def run(cfg: dict, ctx, R: dict) -> dict:
    """Long runs of paper/pid in subprocesses."""
    N = cfg["long_run_periods"]
    cases = [(N, 1000), (N // 10, 1000), (N, 1)]
    log(f"long runs in subprocesses: {', '.join(f'{p:,} periods/record_every={e}' for p, e in cases)}")
    return {"memory": bench_memory(cases)}


def report(R: dict) -> None:
    """The long-run table."""
    print("\nLong runs (paper/pid, subprocess each; peak RSS growth over the process before the run)")
    rows = []
    for d in R["memory"]:
        rows.append([f"{d['periods']:,}", d["record_every"], f"{d['samples']:,}", fmt(d["wall_s"], " s"),
                     fmt(d["growth_bytes"] / 2**20, " MiB"), fmt(d["recorded_bytes"] / 2**20, " MiB"),
                     fmt(d["unexplained_bytes"] / 2**20, " MiB")])
    print(table(rows, ["periods", "record_every", "samples", "time", "RSS growth", "recorded arrays", "other"]))
