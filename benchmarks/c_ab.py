"""The Panda's generated laws and RK4 step in C, this tree against another, side by side.

``python -m benchmarks.c_ab --base DIR --base-python EXE [--rounds 5] [--periods 20000]``

For this tree and for the checkout DIR with its interpreter EXE (its own virtual
environment, e.g. ``/work/main`` and ``/work/main/.venv/bin/python``), a child process
in that checkout compiles its benchmarks/harness.c (the section (f) harness of
``make bench``) for the four
Panda scenarios (panda-pose, panda-position x pid, nso) against that tree's generated C;
the eight executables then run in interleaved rounds. Prints, per scenario, the medians
over the rounds of the controller alone, the plant's RK4 step (per period) and the
closed-loop period in C (ns), and the ratio of this tree's to the other's.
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
CHILD = r"""
import json, sys
from pathlib import Path
from benchmarks.harness import Harness
from nsctrl import load_scenario
h, out = Harness(Path(sys.argv[1])), {}
for case in json.loads(sys.argv[2]):
    out["/".join(case)] = str(h.executable(load_scenario(case[0], controller=case[1]), "-".join(case)))
print(json.dumps(out))
"""


def executables(python: str, tree: Path, workdir: Path) -> dict[str, str]:
    """The harness executables of CASES built in the checkout ``tree`` by its ``python``."""
    workdir.mkdir(parents=True)
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    res = subprocess.run([python, "-c", CHILD, str(workdir), json.dumps(CASES)], cwd=tree,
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
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="nsctrl-c-ab-") as tmp:
        trees = {"this tree": executables(sys.executable, REPO, Path(tmp) / "this"),
                 "base": executables(args.base_python, args.base, Path(tmp) / "base")}
        runs = {(t, c): [] for t in trees for c in trees[t]}
        for _ in range(args.rounds):
            for (tree, case), rs in runs.items():
                rs.append(Harness.run(Path(trees[tree][case]), args.periods, 3))
    print(f"ns, medians of {args.rounds} interleaved rounds ({args.periods} periods x 3 each)")
    for case in trees["this tree"]:
        med = {t: {k: statistics.median(r[k] for r in runs[t, case]) for k in KEYS} for t in trees}
        print(f"{case:22s} " + "  ".join(
            f"{k.removesuffix('_ns')} {med['base'][k]:7.1f} -> {med['this tree'][k]:7.1f} "
            f"({med['this tree'][k] / med['base'][k]:.2f}x)" for k in KEYS), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
