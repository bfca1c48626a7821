"""(w) Writing long runs: the paper scenario for 600 s (6 M periods) and 3600 s through
``python -m nsctrl.sim`` and ``nsctrl.simulate``, each case in a fresh process: the
simulation's own time, the time spent writing (the chunks of a stored run, the npz, the CSV
when asked), their ratio, the metrics' time, peak RSS and the output sizes (issue 19:
writing <= simulating, a 1-hour run <= 400 MB)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import HERE, fmt, log, table
from benchmarks.machine import peak_rss

NAME = "longrun"

#: Targets: writing / simulating, and the peak RSS of the 1-hour CLI run, MB (1e6 bytes).
WRITE_RATIO_MAX, HOUR_RSS_MAX_MB = 1.0, 400.0


def _toml(path: Path, seconds: float) -> Path:
    """The shipped paper scenario with another duration."""
    from nsctrl.spec.reader import data_dir

    text = (data_dir("scenarios") / "paper.toml").read_text()
    path.write_text(text.replace("duration = 10.0", f"duration = {seconds!r}", 1)
                    .replace('name = "paper"', f'name = "paper-{seconds:g}s"', 1))
    return path


def longrun_child(mode: str, seconds: float, chunk_rows: int, csv: str) -> None:
    """In a fresh process: one case, timed by parts; prints one JSON line."""
    from nsctrl import sim
    from nsctrl.spec import load_scenario

    work = Path(tempfile.mkdtemp(prefix="nsctrl-longrun-"))
    toml = _toml(work / "paper.toml", seconds)
    times = {"simulate": 0.0, "loop": 0.0, "chunks": 0.0, "metrics": 0.0, "save": 0.0}

    def timed(key, f):
        def wrapped(*a, **kw):
            t0 = time.perf_counter()
            try:
                return f(*a, **kw)
            finally:
                times[key] += time.perf_counter() - t0
        return wrapped

    out = {"mode": mode, "seconds": seconds, "chunk_rows": chunk_rows, "csv": csv}
    t0 = time.perf_counter()
    if mode == "cli":
        real = sim.simulate

        def simulate(*a, **kw):
            r = timed("simulate", real)(*a, **kw)
            times["loop"] += r.wall_time
            times["chunks"] += 0.0 if r.store is None else r.store.write_s
            return r
        sim.simulate, sim.run_metrics = simulate, timed("metrics", sim.run_metrics)
        sim.save_result = timed("save", sim.save_result)
        code = sim.main([str(toml), "--controller", "pid", "--no-plots", "--quiet", "--out",
                         str(work / "out"), "--csv", csv, "--chunk-rows", str(chunk_rows)])
        assert code == 0, code
        out["files"] = {p.name: p.stat().st_size for p in (work / "out").iterdir()}
    else:  # api: nsctrl.simulate in memory, api-store: to a store
        from nsctrl import simulate

        sc = load_scenario(str(toml), controller="pid")
        kw = {"store": work / "store", "chunk_rows": chunk_rows} if mode == "api-store" else {}
        r = timed("simulate", simulate)(sc, progress=False, **kw)
        times["loop"] = r.wall_time
        times["chunks"] = 0.0 if r.store is None else r.store.write_s
        out["files"] = {"store": r.store.nbytes()} if r.store is not None else {}
    out["wall_s"] = time.perf_counter() - t0
    out.update(times, peak_rss=peak_rss()[0])
    if mode != "cli":
        out["metrics"] = None  # not computed
    subprocess.run(["rm", "-rf", str(work)], check=False)
    print(json.dumps(out))


def _case(mode: str, seconds: float, chunk_rows: int, csv: str = "auto") -> dict:
    cmd = [sys.executable, "-m", "benchmarks", "--longrun-child", mode, repr(seconds),
           str(chunk_rows), csv]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=HERE.parent, timeout=1800)
    if res.returncode:
        raise RuntimeError(f"long run {mode} {seconds} s failed: {res.stderr.strip()[-500:]}")
    d = json.loads(res.stdout.strip().splitlines()[-1])
    d["write_s"] = d["chunks"] + d["save"]
    d["write_ratio"] = d["write_s"] / d["loop"] if d["loop"] else None
    return d


def run(cfg: dict, ctx, R: dict) -> dict:
    """The cases of the mode (quick: a short run in small chunks, the code exercised). The
    CLI without its CSV (``--csv no``, what ``auto`` does for a 600 s run), then with it."""
    seconds, hour, chunk = cfg["longrun_seconds"], cfg["longrun_hour_seconds"], cfg["longrun_chunk_rows"]
    cases = [("cli", seconds, chunk, "no"), ("api", seconds, chunk, "no"),
             ("api-store", seconds, chunk, "no")]
    if hour:  # the 600 s run's CSV (--csv auto: not for 600,001 rows), the 1-hour run
        cases += [("cli", seconds, chunk, "yes"), ("cli", hour, chunk, "no"),
                  ("api-store", hour, chunk, "no")]
    log(f"long runs of paper/pid in subprocesses: {len(cases)} cases of {seconds:g}"
        + (f" and {hour:g} s" if hour else " s"))
    rows = [_case(*c) for c in cases]
    targets = [{"what": f"write / simulate, cli {d['seconds']:g} s", "value": d["write_ratio"],
                "limit": WRITE_RATIO_MAX, "met": d["write_ratio"] <= WRITE_RATIO_MAX}
               for d in rows if d["mode"] == "cli" and d["csv"] == "no"]
    targets += [{"what": f"peak RSS, cli {d['seconds']:g} s, MB", "value": d["peak_rss"] / 1e6,
                 "limit": HOUR_RSS_MAX_MB, "met": d["peak_rss"] / 1e6 <= HOUR_RSS_MAX_MB}
                for d in rows if d["mode"] == "cli" and d["seconds"] == hour]
    return {NAME: {"cases": rows, "targets": targets}}


def report(R: dict) -> None:
    """The long-run table and its targets."""
    print("\n(w) Long runs (paper/pid, a fresh process each; write = chunks to disk + npz/csv)")
    rows = []
    for d in R[NAME]["cases"]:
        files = ", ".join(f"{k} {v / 1e6:.0f} MB" for k, v in d["files"].items() if v > 1e5)
        rows.append([d["mode"] + (" --csv yes" if d["csv"] == "yes" else ""), f"{d['seconds']:g} s",
                     fmt(d["loop"], " s"), fmt(d["write_s"], " s"), fmt(d["write_ratio"], "x"),
                     fmt(d["metrics"], " s"), fmt(d["wall_s"], " s"), f"{d['peak_rss'] / 1e6:.0f} MB",
                     files or "-"])
    print(table(rows, ["case", "duration", "simulate (loop)", "write", "write/sim", "metrics",
                       "total", "peak RSS", "outputs"]))
    for t in R[NAME]["targets"]:
        print(f"  target {t['what']}: {t['value']:.3g} (limit {t['limit']:g}): "
              f"{'met' if t['met'] else 'MISSED'}")
