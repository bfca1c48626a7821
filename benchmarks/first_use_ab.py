"""A never-seen URDF's first ``Robot.from_urdf`` (derive + generate + compile), side by side.

``python -m benchmarks.first_use_ab [--joints 7 6] [--rounds 1] [--base DIR] [--base-python EXE]``

Each case is a seeded random chain of tests/urdf_gen.py, loaded in a new process with
an empty cache (``NSCTRL_CACHE_DIR``). With ``--base DIR`` (a checkout of another
revision, e.g. ``git archive main | tar -x -C DIR``) the same cases also run with DIR
first on ``PYTHONPATH``, interleaved with this tree's, so both see the same load; with
``--base-python EXE`` the base runs under that interpreter instead (another checkout's
own virtual environment, e.g. ``/work/main/.venv/bin/python``: its editable install
maps ``nsctrl.derive`` to that checkout's ``derive/`` too).
Prints the wall time, the CPU time of the process and its compilers (user + sys of
the waited-for children: what the first use costs on an idle machine with one core)
and the step times of the progress lines.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import nsctrl
robot = nsctrl.Robot.from_urdf(sys.argv[1], tip="tip")
print(json.dumps({"s": time.perf_counter() - t0, "model_id": robot.model_id, "file": nsctrl.__file__}))
"""


def run_case(urdf: Path, base: str | None, python: str = sys.executable) -> dict:
    cache = tempfile.mkdtemp(prefix="nsctrl-first-")
    env = {**os.environ, "NSCTRL_CACHE_DIR": cache, "PYTHONDONTWRITEBYTECODE": "1"}
    if base and python == sys.executable:
        env["PYTHONPATH"] = base
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run([python, "-c", CHILD, str(urdf)], capture_output=True, text=True,
                         env=env, cwd=base or REPO, timeout=3600)
    wall = time.perf_counter() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(["rm", "-rf", cache])
    if res.returncode:
        raise RuntimeError(res.stderr[-1500:])
    d = json.loads(res.stdout.strip().splitlines()[-1])
    steps = re.findall(r"([A-Za-z][A-Za-z ]*?) in ([0-9.]+) s", res.stderr)
    return {"wall_s": wall, "cpu_s": (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime),
            "steps": steps, "file": d["file"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.first_use_ab")
    ap.add_argument("--joints", nargs="*", type=int, default=[7, 6])
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--base")
    ap.add_argument("--base-python", default=sys.executable)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO / "tests"))
    from urdf_gen import random_chain_urdf

    with tempfile.TemporaryDirectory() as tmp:
        for n in args.joints:
            for r in range(args.rounds):
                urdf = Path(tmp) / f"random{n}_{r}.urdf"
                urdf.write_text(random_chain_urdf(np.random.default_rng(7000 + 10 * n + r), n))
                for label, base in (("this tree", None), ("base", args.base)):
                    if label == "base" and not base:
                        continue
                    d = run_case(urdf, base, args.base_python if base else sys.executable)
                    print(f"{n} joints, round {r}, {label}: wall {d['wall_s']:.1f} s, CPU {d['cpu_s']:.1f} s; "
                          + "; ".join(f"{k} {v} s" for k, v in d["steps"]) + f" ({d['file']})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
