"""(l) The joint-limit term's cost against the closed loop's period (benchmarks/limits.py)."""

from __future__ import annotations

from benchmarks import limits
from benchmarks.common import log

NAME = "limits"


def run(cfg: dict, ctx, R: dict) -> dict:
    log("the joint-limit term: the laws with and without it, the period (benchmarks/limits.py)")
    return {"limits": limits.run(ctx.quick)}


def report(R: dict) -> None:
    if R.get("limits"):
        limits.report(R["limits"])
