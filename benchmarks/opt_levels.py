"""Run time of the generated hot functions against the -O level they are compiled at.

``python -m benchmarks.opt_levels [--opt=-O1 --opt=-O3 ...] [--rounds 5] [--periods 20000]
[--scenario panda-pose:pid ...]``

For each scenario the C harness (benchmarks/harness.c) is built once per -O level
(the model's generated C compiled at that level, the harness itself at -O3), then
the executables are run in interleaved rounds (every level once per round, so that
the machine's load hits them alike) and the medians over rounds are printed: the
controller alone, the plant's RK4 step alone and the closed loop, ns per call/period.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.harness import HARNESS_C, HARNESS_CFLAGS, Harness
from nsctrl import build, load_scenario
from nsctrl.export import c_header
from nsctrl.construction import model_id_of

KEYS = ("controller_ns", "plant_ns", "loop_ns")


def executable(sc, opt: str, work: Path, tag: str) -> Path:
    """The harness of scenario ``sc`` with the generated C compiled at ``opt``."""
    mid = model_id_of(sc.robot)
    sub = work / tag
    sub.mkdir()
    (sub / "scenario.h").write_text(c_header(sc, "python -m benchmarks.opt_levels"))
    prefix = build.manifest(mid)["prefix"]
    fns = {"FK": "fk", "J": "J", "R": "R", "H": "h", "QDD": "qdd"}
    obj = sub / "gen.o"
    gen = build.model_dir(mid)
    steps = [[*build.compiler(), *HARNESS_CFLAGS, opt, "-c", str(gen / f"{prefix}.c"), "-o", str(obj)],
             [*build.compiler(), *HARNESS_CFLAGS, f"-I{sub}", f"-I{gen}", f"-I{build.csrc_dir()}",
              '-DNSCTRL_SCENARIO="scenario.h"',
              *(f"-DNSCTRL_{k}={prefix}_{v}" for k, v in fns.items()), str(HARNESS_C), str(obj),
              "-lm", "-o", str(sub / "harness")]]
    for cmd in steps:
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode:
            raise RuntimeError(f"{shlex.join(cmd)} failed:\n{res.stderr}")
    return sub / "harness"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.opt_levels")
    ap.add_argument("--opt", action="append", help="a level, e.g. --opt=-O1 (repeat; default -O1 -O2 -O3)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--periods", type=int, default=20000)
    ap.add_argument("--scenario", nargs="*", default=["panda-pose:pid", "panda-pose:nso",
                                                      "panda-position:pid", "panda-position:nso"])
    args = ap.parse_args(argv)
    args.opt = args.opt or ["-O1", "-O2", "-O3"]
    with tempfile.TemporaryDirectory(prefix="nsctrl-opt-") as tmp:
        exes = {}
        for case in args.scenario:
            name, kind = case.split(":")
            sc = load_scenario(name, controller=kind)
            for opt in args.opt:
                exes[case, opt] = executable(sc, opt, Path(tmp), f"{name}-{kind}{opt}")
        runs = {k: [] for k in exes}
        for _ in range(args.rounds):
            for k, exe in exes.items():
                runs[k].append(Harness.run(exe, args.periods, 1))
        print(f"medians of {args.rounds} interleaved rounds, ns per call or period")
        print(f"{'case':24s} {'opt':4s} " + " ".join(f"{k:>14s}" for k in KEYS))
        for (case, opt), rs in runs.items():
            print(f"{case:24s} {opt:4s} " + " ".join(f"{statistics.median(r[k] for r in rs):14.1f}"
                                                  for k in KEYS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
