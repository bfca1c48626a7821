"""A new URDF's first Robot.from_urdf and a cached one (new processes), and python -m
derive for every shipped robot."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.common import REPO, log, med

_FIRST_USE_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import nsctrl
if sys.argv[3] == "imported":  # the modules from_urdf imports on first use, imported first
    import nsctrl.spec.urdf, nsctrl.model
t1 = time.perf_counter()
robot = nsctrl.Robot.from_urdf(sys.argv[1], tip=sys.argv[2])
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "from_urdf_s": t2 - t1, "model_id": robot.model_id}))
"""
_STEP = re.compile(r"^nsctrl: .*?: (?:\d+ )?([A-Za-z][A-Za-z ]*?) in ([0-9.]+) s")


def _from_urdf_in_child(path: Path, tip: str, cache: Path, imported: bool = False) -> dict:
    """``nsctrl.Robot.from_urdf`` in a new process (``imported``: its modules imported before
    the clock starts; otherwise their first import, numpy included, is part of the call)."""
    env = {**os.environ, "NSCTRL_CACHE_DIR": str(cache)}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _FIRST_USE_CHILD, str(path), tip,
                          "imported" if imported else "lazy"], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=900)
    wall = time.perf_counter() - t0
    if res.returncode:
        raise RuntimeError(f"from_urdf({path}) failed: {res.stderr.strip()[-800:]}")
    d = json.loads(res.stdout.strip().splitlines()[-1])
    steps = {}
    for line in res.stderr.splitlines():
        m = _STEP.match(line)
        if m:
            steps[m[1]] = float(m[2])
    d.update(process_wall_s=wall, steps=steps, progress_lines=sum(ln.startswith("nsctrl:")
                                                                    for ln in res.stderr.splitlines()))
    return d


def bench_first_use(workdir: Path, cached_trials: int = 3) -> list[dict]:
    """``Robot.from_urdf`` in a new process with an empty cache (each case its own), then
    again in new processes with that cache, ``cached_trials`` times each way: the call
    right after ``import nsctrl`` (the modules it imports on first use, numpy, the URDF
    parser and nsctrl's, are part of it) and the call alone (those modules imported
    first). The progress lines' step times of the first use are kept.

    Cases: a fresh seeded random 7-joint chain (tests/urdf_gen.py), the shipped Panda (its
    generated C is package data: only compiled) and the Panda with another flange offset
    (a new kinematic structure: derived, generated and compiled)."""
    if str(REPO / "tests") not in sys.path:
        sys.path.insert(0, str(REPO / "tests"))
    from urdf_gen import random_chain_urdf

    panda = REPO / "nsctrl" / "robots" / "panda.urdf"
    text = panda.read_text()
    flange = '<origin rpy="0 0 0" xyz="0 0 0.107"/>'
    assert text.count(flange) == 1
    variant, rand = workdir / "panda_flange_0.2.urdf", workdir / "random7.urdf"
    variant.write_text(text.replace(flange, '<origin rpy="0 0 0" xyz="0 0 0.2"/>'))
    rand.write_text(random_chain_urdf(np.random.default_rng(7007), 7))
    cases = [("random 7-joint chain (seed 7007)", rand, "tip"), ("Panda (shipped)", panda, "panda_link8"),
             ("Panda, flange at 0.2 m (new)", variant, "panda_link8")]
    out = []
    for label, path, tip in cases:
        cache = Path(tempfile.mkdtemp(prefix="cache-", dir=workdir))
        log(f"first use: {label}, empty cache")
        first = _from_urdf_in_child(path, tip, cache)
        lazy = [_from_urdf_in_child(path, tip, cache) for _ in range(cached_trials)]
        alone = [_from_urdf_in_child(path, tip, cache, imported=True) for _ in range(cached_trials)]
        out.append({"case": label, "urdf": path.name, "model_id": first["model_id"],
                    "derived": "generated" in first["steps"], "first": first,
                    "first_from_urdf_s": first["from_urdf_s"],
                    "cached_from_urdf_s": med([c["from_urdf_s"] for c in alone]),
                    "cached_trials_s": [c["from_urdf_s"] for c in alone],
                    "cached_with_imports_s": med([c["from_urdf_s"] for c in lazy]),
                    "cached_with_imports_trials_s": [c["from_urdf_s"] for c in lazy],
                    "cached_progress_lines": max(c["progress_lines"] for c in lazy + alone)})
    return out


_DERIVED = re.compile(r"^(\S+) -> (\S+): (.*); ([0-9.]+) s in all$")


def bench_derive(robots=None) -> dict:
    """Wall time of ``python -m derive`` (PYTHONHASHSEED=0, as ``make derive``) into a
    temporary directory, and each robot's step times from its output."""
    with tempfile.TemporaryDirectory(prefix="nsctrl-derive-") as tmp:
        cmd = [sys.executable, "-m", "derive", "--out", tmp, *(["--robot", *robots] if robots else [])]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=1800,
                             env={**os.environ, "PYTHONHASHSEED": "0"})
        wall = time.perf_counter() - t0
    if res.returncode:
        raise RuntimeError(f"python -m derive failed: {res.stderr.strip()[-800:]}")
    per = {}
    for line in res.stdout.splitlines():
        m = _DERIVED.match(line)
        if m:
            steps = {}
            for part in m[3].split("; "):
                sm = re.match(r"(?:\d+ )?(.*?) in ([0-9.]+) s", part)
                if sm:
                    steps[sm[1]] = float(sm[2])
            per[m[1]] = {"model_id": m[2], "total_s": float(m[4]), "steps": steps}
    generic = re.search(r"^generic: .*\(([0-9.]+) s\)$", res.stdout, re.M)
    return {"robots": robots or "all shipped", "wall_s": wall, "per_robot": per,
            "generic_proofs_s": float(generic[1]) if generic else None, "jobs": 2}
