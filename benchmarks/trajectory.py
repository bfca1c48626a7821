"""Speed of moving commands (issue 16), run by ``python -m benchmarks.trajectory`` and by
``make bench`` (section (t)):

* the closed loop (``simulate``) with a trajectory against the same scenario with a
  constant command (the path removed: the command held at its first point), same robot,
  same controller, rounds interleaved side by side, medians;
* ``Controller.step`` on the Panda: with a constant command, with an online target moving
  (Ruckig advancing every period), and with ``set_target`` before every period (Ruckig
  replanning every period: the worst case), CPU time per call, medians.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from benchmarks.common import script_main
from nsctrl import Controller, Robot, load_scenario, simulate
from nsctrl.trajectory.command import resolve


def held(sc, robot):
    """The scenario with its path removed: the command held at the path's first point."""
    sc = resolve(sc, robot)
    path = sc.work.path
    rpy = sc.work.rpy
    if path.rotation is not None:
        from nsctrl.spec import matrix_rpy
        from nsctrl.trajectory import so3

        rpy = matrix_rpy(so3.exp(np.asarray(path.rotation[0])).tolist())
    return replace(sc, work=replace(sc.work, path=None, x_cmd=tuple(path.points[0]), rpy=rpy))


def bench_loop(name: str, kind: str, rounds: int, duration: float | None) -> dict:
    """Median wall time of simulate() with the path and with the held command."""
    sc = load_scenario(name, controller=kind)
    if duration is not None:
        sc = replace(sc, duration=duration)
    robot = Robot(sc.robot)
    const = held(sc, robot)
    simulate(sc), simulate(const)  # compile and warm up
    t_path, t_const = [], []
    for _ in range(rounds):
        t_const.append(simulate(const).wall_time)
        t_path.append(simulate(sc).wall_time)
    a, b = statistics.median(t_path), statistics.median(t_const)
    return {"scenario": name, "controller": kind, "periods": sc.n_periods, "rounds": rounds,
            "trajectory_s": a, "constant_s": b, "overhead": a / b - 1}


def _per_call(ctrl, q, dq, calls: int, before=None) -> float:
    """CPU time per call of ctrl.step (with before(k) ahead of each), s: process time, which
    counts this process's CPU only (the machine is shared)."""
    t0 = time.process_time()
    if before is None:
        for _k in range(calls):
            ctrl.step(q, dq)
    else:
        for k in range(calls):
            before(k)
            ctrl.step(q, dq)
    return (time.process_time() - t0) / calls


def bench_step(calls: int, rounds: int) -> dict:
    """Controller.step on the Panda (panda-circle, pose task), CPU time per call: with the
    constant command; with an online target moving (Ruckig advancing every period, a new
    position target every 100 periods, 100 Hz at 10 kHz); with set_target(position) before
    every period (Ruckig replanning every period)."""
    sc = load_scenario("panda-circle", controller="pid")
    robot = Robot(sc.robot)
    const = held(sc, robot)
    q, dq = np.array(sc.q0, float), np.zeros(sc.n)
    x0 = robot.fk(q)
    targets = x0 + np.random.default_rng(0).uniform(-0.05, 0.05, (calls, 3))
    out = {"alone": [], "moving": [], "replan": []}
    for _ in range(rounds):
        ctrl = Controller(const, robot)  # the same per-call overhead of the loop as below
        out["alone"].append(_per_call(ctrl, q, dq, calls, lambda k: k % 100 == 0 and None))
        ctrl = Controller(const, robot)
        ctrl.set_target(targets[0])
        out["moving"].append(_per_call(
            ctrl, q, dq, calls, lambda k: k % 100 == 0 and ctrl.set_target(targets[k])))
        ctrl = Controller(const, robot)
        out["replan"].append(_per_call(ctrl, q, dq, calls, lambda k: ctrl.set_target(targets[k])))
    a, b, c = (1e6 * statistics.median(out[k]) for k in ("alone", "moving", "replan"))
    return {"calls": calls, "rounds": rounds, "step_us": a, "moving_us": b, "replan_us": c,
            "added_moving_us": b - a, "added_replan_us": c - a}


def run(quick: bool = False) -> dict:
    rounds = 3 if quick else 7
    loops = [bench_loop(name, kind, rounds, 4.0 if quick else None)
             for name in ("paper-circle", "panda-circle") for kind in ("pid", "nso")]
    return {"loops": loops, "step": bench_step(2000 if quick else 20000, rounds)}


def report(R: dict) -> None:
    print("(t) moving commands: closed loop with a trajectory vs the same scenario with a constant "
          "command (medians, rounds interleaved)")
    for r in R["loops"]:
        print(f"    {r['scenario']:13s} {r['controller']}: {r['periods']} periods, trajectory "
              f"{r['trajectory_s']:.3f} s, constant {r['constant_s']:.3f} s: "
              f"{100 * r['overhead']:+.1f} % (target <= 10 %)")
    s = R["step"]
    print(f"    Controller.step on the Panda (CPU time per call, medians of {s['rounds']} x "
          f"{s['calls']} calls): {s['step_us']:.2f} us with a constant command; "
          f"{s['moving_us']:.2f} us with an online target moving (Ruckig every period, targets at "
          f"100 Hz): +{s['added_moving_us']:.2f} us (target <= 3 us); {s['replan_us']:.2f} us with "
          f"set_target every period (replanning): +{s['added_replan_us']:.2f} us")


def main(argv=None) -> int:
    return script_main("python -m benchmarks.trajectory", __doc__, run, report, argv)


if __name__ == "__main__":
    raise SystemExit(main())
