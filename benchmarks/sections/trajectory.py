"""(t) Moving commands: a trajectory against the same scenario with a constant command, and
an online target (Ruckig) in Controller.step (benchmarks/trajectory.py)."""

from __future__ import annotations

from benchmarks import trajectory
from benchmarks.common import log

NAME = "trajectory"


def run(cfg: dict, ctx, R: dict) -> dict:
    log("moving commands: trajectories and online targets (benchmarks/trajectory.py)")
    return {"trajectory": trajectory.run(ctx.quick)}


def report(R: dict) -> None:
    if R.get("trajectory"):
        trajectory.report(R["trajectory"])
