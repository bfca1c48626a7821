"""The Panda's generated laws and RK4 step in C, this tree against another, side by side.

``python -m benchmarks.c_ab --base DIR --base-python EXE [--rounds 5] [--periods 20000]``

For this tree and for the checkout DIR with its interpreter EXE (its own virtual
environment, e.g. ``/work/main`` and ``/work/main/.venv/bin/python``), a child process
in that checkout compiles its benchmarks/harness.c (the section (f) harness of
``make bench``) for the four
Panda scenarios (panda-pose, panda-position x pid, nso) against that tree's generated C;
with ``--planar``, the null-space PID of the planar arms of 4 (the chapter's) and 7 links
(``benchmarks.common.arm_scenario``) as well; with ``--rk4``, the Panda's RK4 step and its
forward dynamics alone (benchmarks/rk4_timing.c, ``bench_rk4_c``: zero torque from the
ready pose). The executables then run in interleaved rounds. Prints, per case, the medians
over the rounds of the controller alone, the plant's RK4 step (per period) and the
closed-loop period in C (ns) (``rk4``: the step and ``qdd``), and the ratio of this
tree's to the other's. With ``--simulate``, the same cases (not ``rk4``) through
``nsctrl.simulate`` end to end as well (wall time per period of the whole call, as section
(f)'s ``simulate_us``): a child process per tree and round runs each case once (after one
warm run), the trees in turn. With ``--mujoco``, MuJoCo's rollout of the bare Panda
(section (f)'s reference step, wall clock, 20,000 steps) once a round as well, and each
tree's RK4 step and nsctrl.simulate period as a ratio to its median (the issue's targets).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.harness import Harness

REPO = Path(__file__).resolve().parent.parent
CASES = [(name, kind) for name in ("panda-pose", "panda-position") for kind in ("pid", "nso")]
KEYS = ("controller_ns", "plant_ns", "loop_ns")
RK4_KEYS = ("rk4_ns", "qdd_ns")
CHILD = r"""
import json, sys
from pathlib import Path
from benchmarks.common import arm_scenario
from benchmarks.harness import Harness, bench_rk4_c
from nsctrl import load_scenario
from nsctrl.model import Robot
h, out = Harness(Path(sys.argv[1])), {}
for case in json.loads(sys.argv[2]):
    if case[0] == "rk4":
        work = Path(sys.argv[1]) / "rk4"
        work.mkdir()
        bench_rk4_c(Robot.panda(), work, 1000, 1)
        out["panda/rk4"] = str(work / "rk4_timing")
        continue
    sc = (arm_scenario(int(case[0].removeprefix("planar")), 1.0) if case[0].startswith("planar")
          else load_scenario(case[0], controller=case[1]))
    out["/".join(case)] = str(h.executable(sc, "-".join(case)))
print(json.dumps(out))
"""


SIM_CHILD = r"""
import dataclasses, json, sys, time
from benchmarks.common import arm_scenario
from nsctrl import load_scenario, simulate
out = {}
for case in json.loads(sys.argv[1]):
    sc = (arm_scenario(int(case[0].removeprefix("planar")), 1.0) if case[0].startswith("planar")
          else load_scenario(case[0], controller=case[1]))
    sc = dataclasses.replace(sc, duration=float(sys.argv[2]))
    simulate(sc)  # warm: the library loaded, the caches filled
    t0 = time.perf_counter()
    simulate(sc)
    out["/".join(case)] = 1e9 * (time.perf_counter() - t0) / sc.n_periods
print(json.dumps(out))
"""


def simulate_round(python: str, tree: Path, cases, duration: float) -> dict[str, float]:
    """ns per period of nsctrl.simulate for each case, one run each, in the checkout ``tree``."""
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    res = subprocess.run([python, "-c", SIM_CHILD, json.dumps(cases), str(duration)], cwd=tree,
                         capture_output=True, text=True, env=env, timeout=3600)
    if res.returncode:
        raise RuntimeError(res.stderr[-1500:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def mujoco_step(steps: int) -> float:
    """Seconds per step of MuJoCo's rollout of the bare Panda (section (f)'s reference)."""
    from benchmarks import mujoco_arm
    from benchmarks.common import PANDA_Q0

    return mujoco_arm.rollout_model_per_step(mujoco_arm.panda_model(), PANDA_Q0, steps, 1)[0]


def executables(python: str, tree: Path, workdir: Path, cases) -> dict[str, str]:
    """The harness executables of ``cases`` built in the checkout ``tree`` by its ``python``."""
    workdir.mkdir(parents=True)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    res = subprocess.run([python, "-c", CHILD, str(workdir), json.dumps(cases)], cwd=tree,
                         capture_output=True, text=True, env=env, timeout=3600)
    if res.returncode:
        raise RuntimeError(res.stderr[-1500:])
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.c_ab")
    ap.add_argument("--base", required=True, type=Path)
    ap.add_argument("--base-python", required=True)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--periods", type=int, default=20000)
    ap.add_argument("--planar", action="store_true", help="the planar arms of 4 and 7 links too")
    ap.add_argument("--rk4", action="store_true", help="the Panda's RK4 step and forward dynamics too")
    ap.add_argument("--simulate", action="store_true", help="nsctrl.simulate end to end too")
    ap.add_argument("--duration", type=float, default=2.0, help="seconds simulated a run (--simulate)")
    ap.add_argument("--mujoco", action="store_true", help="MuJoCo's bare Panda step each round, the ratios to it")
    args = ap.parse_args(argv)
    cases = [*CASES, *([("planar4", "nso"), ("planar7", "nso")] if args.planar else []),
             *([("rk4", "")] if args.rk4 else [])]
    with tempfile.TemporaryDirectory(prefix="nsctrl-c-ab-") as tmp:
        trees = {"this tree": executables(sys.executable, REPO, Path(tmp) / "this", cases),
                 "base": executables(args.base_python, args.base, Path(tmp) / "base", cases)}
        runs = {(t, c): [] for c in trees["this tree"] for t in trees}  # case by case, the trees in turn
        sims, mj = {t: [] for t in trees}, []
        pythons = {"this tree": (sys.executable, REPO), "base": (args.base_python, args.base)}
        sim_cases = [c for c in cases if c[0] != "rk4"]
        for _ in range(args.rounds):
            for (tree, case), rs in runs.items():
                rs.append(Harness.run(Path(trees[tree][case]), args.periods, 3))
            for tree in trees if args.simulate else ():
                sims[tree].append(simulate_round(*pythons[tree], sim_cases, args.duration))
            if args.mujoco:
                mj.append(1e9 * mujoco_step(20000))
    print(f"ns, medians of {args.rounds} interleaved rounds ({args.periods} periods x 3 each)")
    for case in trees["this tree"]:
        keys = RK4_KEYS if case.endswith("/rk4") else KEYS
        med = {t: {k: statistics.median(r[k] for r in runs[t, case]) for k in keys} for t in trees}
        print(f"{case:22s} " + "  ".join(
            f"{k.removesuffix('_ns')} {med['base'][k]:7.1f} -> {med['this tree'][k]:7.1f} "
            f"({med['this tree'][k] / med['base'][k]:.2f}x)" for k in keys), flush=True)
    if mj:
        m = statistics.median(mj)
        print(f"MuJoCo's bare Panda step: {m:.1f} ns (median of {len(mj)} rounds, wall clock)")
        for case in (c for c in trees["this tree"] if c.endswith("/rk4")):
            print(f"{case:22s} rk4 / MuJoCo " + "  ".join(
                f"{t} {statistics.median(r['rk4_ns'] for r in runs[t, case]) / m:.3f}x" for t in trees))
        for case in sims["base"][0] if sims["base"] else ():
            print(f"{case:22s} simulate / MuJoCo " + "  ".join(
                f"{t} {statistics.median(r[case] for r in sims[t]) / m:.3f}x" for t in trees))
    if args.simulate:
        print(f"nsctrl.simulate, ns per period (wall, {args.duration:g} s simulated), medians of "
              f"{args.rounds} interleaved rounds")
        for case in sims["base"][0]:
            med = {t: statistics.median(r[case] for r in sims[t]) for t in trees}
            print(f"{case:22s} simulate {med['base']:7.1f} -> {med['this tree']:7.1f} "
                  f"({med['this tree'] / med['base']:.2f}x)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
