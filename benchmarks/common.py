"""Shared pieces of the benchmark sections: logging, medians, the scenarios, timing of
Python calls, and the text tables of the report."""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONTROLLERS = ("pid", "nso")
PANDA_Q0 = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)  # "ready" pose


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def med(xs) -> float:
    return float(statistics.median(xs))


# ---------------------------------------------------------------------------------------
# machine
# ---------------------------------------------------------------------------------------


def paper(controller: str = "pid", **changes):
    from nsctrl.spec import load_scenario

    sc = load_scenario("paper", controller=controller)
    return dataclasses.replace(sc, **changes) if changes else sc


def arm_scenario(n: int, duration: float):
    """The paper scenario for an n-link arm: n = 4 is the paper's; otherwise the same reach
    (sum of lengths) in n equal links, masses interpolated from Table 1's, I = m l^2 / 12,
    q(0) = (pi/3, -pi/6, pi/6, ...), the null-space PID on the first and the last joint
    (damping only for n = 2, which has no null space), g_dis lowered if the joint
    observer's sampling margin at q(0) would exceed 0.5 (stable below 2; the margin
    grows along the run, and 1 is not enough for n = 6)."""
    from nsctrl.spec import NullCommand, PIDGains, robot_from_dict
    from nsctrl.controller import nominal_inertia
    from nsctrl.model import Robot
    from nsctrl.dob import dob_margin

    base = paper("pid", duration=duration)
    if n == 4:
        return base
    spec0 = base.robot
    total = float(sum(spec0.lengths))
    lengths = [total / n] * n
    masses = list(np.interp(np.linspace(0, 1, n), np.linspace(0, 1, 4), spec0.masses))
    inertias = [m * l * l / 12 for m, l in zip(masses, lengths)]
    spec = robot_from_dict({"name": f"planar-{n}", "lengths": lengths, "masses": masses,
                            "inertias": inertias, "gravity": spec0.gravity}, file=f"<bench n={n}>")
    q0 = tuple([math.pi / 3] + [(-1) ** i * math.pi / 6 for i in range(1, n)])
    q_fin = list(q0)
    q_fin[0] = math.pi / 8
    q_fin[-1] = math.pi / 12
    on = [1.0 if (n > 2 and i in (0, n - 1)) else 0.0 for i in range(n)]
    gains = PIDGains(K_P=tuple(1000.0 * v for v in on), K_I=tuple(2500.0 * v for v in on),
                     K_D=(60.0,) * n)
    sc = dataclasses.replace(base, name=f"paper-n{n}", path=None, robot=spec, q0=q0, dq0=(0.0,) * n,
                             null=NullCommand(q_cmd=tuple(q_fin), blend_time=base.null.blend_time),
                             controllers=(("pid", gains),), controller="pid")
    robot = Robot(spec)
    margin = dob_margin(robot, nominal_inertia(sc, robot), sc.Ts, sc.dob.g_dis, q0).margin
    if margin > 0.5:
        sc = dataclasses.replace(sc, dob=dataclasses.replace(sc.dob, g_dis=sc.dob.g_dis * 0.5 / margin))
    return sc


def time_calls(f, inputs, calls: int, trials: int, setup=None) -> float:
    """Median seconds per call of f(*args), args cycling through ``inputs``; includes the
    Python loop (~30 ns a call), as a caller pays it."""
    seq = [inputs[i % len(inputs)] for i in range(calls)]
    out = []
    for _ in range(trials):
        if setup:
            setup()
        t0 = time.perf_counter()
        for a in seq:
            f(*a)
        out.append((time.perf_counter() - t0) / calls)
    return med(out)


def trajectory_states(sc, k: int = 1000):
    """(q, dq, tau) at k instants of the scenario's run (the states a loop sees)."""
    from nsctrl.simulation import simulate

    r = simulate(dataclasses.replace(sc, duration=min(sc.duration, 2.0)), progress=False)
    idx = np.linspace(0, len(r.t) - 1, k).astype(int)
    return [(np.ascontiguousarray(r.q[i]), np.ascontiguousarray(r.dq[i]),
             np.ascontiguousarray(r.tau[i])) for i in idx]



def fmt(x, unit="", digits=3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if abs(x) >= 100:
        s = f"{x:,.0f}"
    elif abs(x) >= 10:
        s = f"{x:.1f}"
    else:
        s = f"{x:.{digits}g}" if abs(x) < 1 else f"{x:.2f}"
    return s + unit


def table(rows, header=None) -> str:
    rows = [header] + rows if header else rows
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for j, r in enumerate(rows):
        cells = [str(c).ljust(widths[i]) if i == 0 else str(c).rjust(widths[i]) for i, c in enumerate(r)]
        lines.append("  " + "  ".join(cells))
        if header and j == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def script_main(prog: str, doc: str, run, report, argv=None) -> int:
    """The command line of a section's own script (``python -m benchmarks.<name> [--quick]
    [--out JSON]``): ``run(quick) -> dict`` measured, ``report(R)`` printed, the JSON written."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog=prog, description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", help="JSON output")
    args = ap.parse_args(argv)
    R = run(args.quick)
    report(R)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(R, f, indent=1)
    return 0
