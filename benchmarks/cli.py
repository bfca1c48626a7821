"""python -m benchmarks [--quick] [--only NAME,...] [--out FILE.json] [--plot FILE.png] [--no-profile]

Runs the sections of benchmarks.sections.SECTIONS (benchmarks/README.md says what each
row means), prints the report and writes JSON (``--out``, default bench-results/bench.json).
``--quick``: a smoke run (fewer and shorter trials, the C harness for n = 4 only, no
first-use or derive timing; what CI runs: its code exercised, its numbers not judged).
``--only``: some sections (``--panda-only``: ``--only panda``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import log
from benchmarks.machine import cpu_busy, machine_info
from benchmarks.report import report
from benchmarks.sections import SECTIONS

#: The settings of each mode: (quick, full).
CONFIG = {
    "simulate_duration_s": (1.0, 10.0), "simulate_trials": (3, 7),
    "baseline_periods": (500, 3000), "baseline_trials": (3, 5),
    "mujoco_steps": (5000, 20000), "mujoco_trials": (3, 7),
    "harness_periods": (20000, 100000), "harness_repeats": (2, 3),
    "harness_rounds": (5, 7),  # interleaved rounds of the laws' harnesses (planar, Panda)
    "harness_sizes": ([4], [2, 3, 4, 5, 6, 7]),
    "python_calls": (5000, 20000), "python_trials": (3, 5),
    "scaling_duration_s": (0.2, 1.0), "scaling_trials": (2, 3),
    "long_run_periods": (100_000, 1_000_000),
    "longrun_seconds": (10.0, 600.0), "longrun_hour_seconds": (None, 3600.0),
    "longrun_chunk_rows": (2_000, 50_000),
    "batch_scenarios": (4, 16), "batch_duration_s": (1.0, 10.0), "batch_trials": (1, 3),
    "study_runs": (240, 2000), "study_duration_s": (0.5, 1.0), "study_trials": (1, 3),
    "profile_periods": (2000, 5000),
    "panda_baseline_periods": (2000, 10000),
    "panda_duration_s": (1.0, None),  # the Panda's scenarios shortened in a quick run (None: as shipped)
}


class Context:
    """What the sections share in one run: the mode, the arguments, a work directory and the
    C harness compiled in it (made at the first ``harness()``)."""

    def __init__(self, args, workdir: Path):
        self.args, self.quick, self.workdir = args, args.quick, workdir
        self._harness = None

    def harness(self):
        if self._harness is None:
            from benchmarks.harness import Harness

            self._harness = Harness(self.workdir)
        return self._harness


def parse(argv) -> argparse.Namespace:
    names = [s.NAME for s in SECTIONS]
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fast smoke run (about a minute)")
    ap.add_argument("--only", type=lambda s: s.split(","), default=None, metavar="NAME,...",
                    help=f"only these sections: {', '.join(names)}")
    ap.add_argument("--panda-only", action="store_true", help="only (f), the Panda (URDF): --only panda")
    ap.add_argument("--out", type=Path, default=Path("bench-results/bench.json"), help="JSON output")
    ap.add_argument("--plot", type=Path, default=Path("bench-results/scaling.png"), help="scaling plot")
    ap.add_argument("--no-profile", action="store_true", help="skip the callgrind profile")
    ap.add_argument("--memory-child", nargs=2, type=int, metavar=("PERIODS", "EVERY"), help=argparse.SUPPRESS)
    ap.add_argument("--longrun-child", nargs=4, metavar=("MODE", "SECONDS", "CHUNK", "CSV"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.panda_only:
        args.only = ["panda"]
    unknown = sorted(set(args.only or ()) - set(names))
    if unknown:
        ap.error(f"--only: no section {', '.join(unknown)} (sections: {', '.join(names)})")
    return args


def main(argv=None) -> int:
    args = parse(argv)
    if args.memory_child:
        from benchmarks.sections.memory import memory_child

        memory_child(*args.memory_child)
        return 0
    if args.longrun_child:
        from benchmarks.sections.longrun import longrun_child

        mode, seconds, chunk, csv = args.longrun_child
        longrun_child(mode, float(seconds), int(chunk), csv)
        return 0
    t0 = time.perf_counter()
    cfg = {"mode": "quick" if args.quick else "full"}
    cfg.update({k: v[0] if args.quick else v[1] for k, v in CONFIG.items()})
    sections = [s for s in SECTIONS if args.only is None or s.NAME in args.only]
    log(f"{cfg['mode']} run of {', '.join(s.NAME for s in sections)}; machine info")
    R = {"machine": machine_info(), "config": cfg}
    work = Path(tempfile.mkdtemp(prefix="nsctrl-bench-"))
    try:
        ctx = Context(args, work)
        for section in sections:
            R.update(section.run(cfg, ctx, R))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    R["elapsed_s"] = time.perf_counter() - t0
    R["machine"]["loadavg_at_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    R["machine"]["cpu_busy_at_end"] = cpu_busy()
    report(R, sections)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(R, indent=1, default=float) + "\n")
    print(f"\nJSON: {args.out}   ({R['elapsed_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
