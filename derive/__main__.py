"""``python -m derive [--robot NAME ...] [--out DIR] [--jobs N]``: derive, prove, check, generate C.

For every shipped robot (the planar arms of 2 to 7 links and the URDF robots of
``nsctrl/robots``) the pipeline of :mod:`derive.pipeline` runs in a process pool:
symbolic model, proofs (planar) and numeric checks (all), CasADi C named by the
model id; the proofs for a generic symmetric R(q) are one more job of the pool. Any
failed identity stops with exit code 1.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from nsctrl.spec.planar import MAX_JOINTS, MIN_JOINTS
from nsctrl.spec.robot import load_robot

from .codegen import ROOT
from .identities import IdentityError, check_all_generic
from .pipeline import chain_for, generate_robot

INIT = '''"""Generated C of nsctrl (package data). Regenerate with `make derive`; never edit."""
'''
ROBOTS = ROOT / "nsctrl" / "robots"
# URDF robots shipped with generated code: their robot files in nsctrl/robots (URDF, base, tip)
URDF_ROBOTS = ("panda", "fr3")
SHIPPED = [*(f"planar{n}" for n in range(MAX_JOINTS, MIN_JOINTS - 1, -1)), *URDF_ROBOTS]
GENERIC = "generic"  # the job of the proofs for a generic symmetric R(q)
# CPU seconds of each job, measured (docs/performance.md): the pool takes the longest first,
# so that the last job to start is a short one and both processes finish together
COST = {"planar7": 9.0, "panda": 7.5, "fr3": 7.5, "planar6": 4.5, GENERIC: 3.0, "planar5": 2.2,
        "planar4": 1.0, "planar3": 0.4, "planar2": 0.2}


def chain_of(name: str):
    """The symbolic chain of a shipped robot: ``planar<n>`` or a robot file's URDF chain."""
    if name in URDF_ROBOTS:
        return chain_for(load_robot(ROBOTS / f"{name}.toml").kinematics())
    return chain_for(int(name.removeprefix("planar")))


def one(name: str, out: str) -> tuple[str, float, str, list[str]]:
    t0 = time.perf_counter()
    steps = []
    man = generate_robot(chain_of(name), Path(out), log=steps.append)
    return name, time.perf_counter() - t0, man["model_id"], steps


def timed_generic() -> tuple[list[str], float]:
    """The identities proven for a generic symmetric R(q), and the time they took."""
    t0 = time.perf_counter()
    return check_all_generic(), time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m derive", description=__doc__.splitlines()[0])
    ap.add_argument("--robot", nargs="*", default=SHIPPED, choices=SHIPPED)
    ap.add_argument("--out", default=str(ROOT / "generated"))
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "__init__.py").write_text(INIT)
    order = sorted([*args.robot, GENERIC], key=lambda r: -COST[r])  # longest first
    try:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            jobs = [ex.submit(timed_generic) if name == GENERIC else ex.submit(one, name, args.out)
                    for name in order]
            generic = jobs[order.index(GENERIC)]
            for job in jobs:
                if job is generic:
                    proven, dt = job.result()
                    print(f"generic: {len(proven)} identities proven for a symbolic symmetric R(q), "
                          f"n = {MIN_JOINTS}..{MAX_JOINTS} ({dt:.1f} s)", flush=True)
                    continue
                name, dt, mid, steps = job.result()
                print(f"{name} -> {mid}: {'; '.join(steps)}; {dt:.1f} s in all", flush=True)
    except IdentityError as exc:
        print(f"derive: FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"derive: all done in {time.perf_counter() - t0:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
