"""Speed of moving commands (issue 16), run by ``python -m benchmarks.trajectory`` and by
``make bench`` (section (t)):

* the closed loop (``simulate``) with a trajectory against the same scenario with a
  constant command (the path removed: the command held at its first point), same robot,
  same controller, rounds interleaved side by side, medians; in a full run also the
  instructions of the compiled loop (callgrind, independent of the machine's load) with
  the path and with the held command, and those of the command's evaluation in it
  (``nsctrl_command_eval``, nsctrl/csrc/command.c);
* ``Controller.step`` on the Panda: with a constant command, with an online target moving
  (Ruckig advancing every period), and with ``set_target`` before every period (Ruckig
  replanning every period: the worst case), CPU time per call, medians;
* ``Controller.step`` on the Panda along sampled paths of 10, 1,000 and 100,000 segments
  (the command table opened once by the Controller, ``nsctrl/csrc/command.c``), against the
  same step with the table re-opened (validated) at every call, as before the handle: CPU
  time of the thread per call, the sizes interleaved in every round, medians.
"""

from __future__ import annotations

import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks.callgrind import annotated_callgrind, parse_callgrind
from benchmarks.common import HERE, script_main
from nsctrl import Controller, Robot, load_scenario, simulate
from nsctrl.trajectory.command import resolve
from nsctrl.trajectory.spec import Trajectory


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


_CHILD = ("import dataclasses; from nsctrl import Robot, load_scenario, simulate; "
          "from benchmarks.trajectory import held; "
          "sc = dataclasses.replace(load_scenario({name!r}, controller={kind!r}), duration={seconds!r}); "
          "simulate(held(sc, Robot(sc.robot)) if {held} else sc, progress=False)")


def loop_instructions(name: str, kind: str, seconds: float) -> dict | None:
    """Instructions (callgrind Ir) of the compiled loop (``nsctrl_simulate``) over ``seconds``
    of the scenario with its path and with the held command, and of the command's
    evaluation inside it; None without valgrind."""
    if not shutil.which("valgrind"):
        return None
    ir = {}
    for case in ("path", "held"):
        with tempfile.TemporaryDirectory(prefix="nsctrl-bench-cg-") as tmp:
            code = _CHILD.format(name=name, kind=kind, seconds=seconds, held=case == "held")
            ann = annotated_callgrind(Path(tmp) / "callgrind.out",
                                      ["--toggle-collect=nsctrl_simulate", sys.executable, "-c", code],
                                      f"callgrind of {name}/{kind}", cwd=HERE.parent)
        funcs = parse_callgrind(ann or "")
        if "nsctrl_simulate" not in funcs:
            return None
        ir[case] = (funcs["nsctrl_simulate"]["ir"], funcs.get("nsctrl_command_eval", {"ir": 0})["ir"])
    n = int(round(seconds / load_scenario(name).Ts)) + 1  # instants 0 .. N, each evaluated
    return {"scenario": name, "controller": kind, "instants": n, "path_ir": ir["path"][0],
            "held_ir": ir["held"][0], "command_ir_per_period": ir["path"][1] / n,
            "command_share": ir["path"][1] / ir["path"][0], "overhead": ir["path"][0] / ir["held"][0] - 1}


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


def long_path(segments: int):
    """panda-circle with its path replaced by a sampled circle (radius 0.05 m in the y-z
    plane, relative, orientation held) of ``segments`` segments over the same duration."""
    sc = load_scenario("panda-circle", controller="pid")
    t = np.linspace(0.0, sc.duration, segments + 1)
    a = 2 * np.pi * t / sc.duration
    pts = np.column_stack([np.zeros_like(a), 0.05 * np.sin(a), 0.05 * (np.cos(a) - 1)])
    path = Trajectory("sampled", tuple(t), tuple(map(tuple, pts)), relative=True,
                      source=f"bench: {segments} segments")
    return replace(sc, work=replace(sc.work, path=path))


def _per_call_reopened(ctrl, q, dq, calls: int) -> float:
    """Thread CPU time per call of the step as it was before the command handle: the table
    opened and validated by ``Library.command`` at every call, then the law's period."""
    lib, table, tt, r = ctrl.model.lib, ctrl.command.table, np.zeros(1), ctrl.command.r0.copy()
    s = ctrl.s.copy()
    t0 = time.thread_time()
    for k in range(calls):
        tt[0] = k * ctrl.Ts
        lib.command(command=table, t=tt, r=r)
        _tau, s, _y = ctrl.period(q, dq, s, tt[0], r)
    return (time.thread_time() - t0) / calls


def bench_path_step(calls: int, rounds: int, sizes=(10, 1000, 100000)) -> dict:
    """Controller.step on sampled paths of the given numbers of segments (:func:`long_path`),
    and the same periods with the table re-opened at every call, thread CPU time per call,
    medians of ``rounds`` rounds with the sizes interleaved in each."""
    scs = {n: long_path(n) for n in sizes}
    robot = Robot(scs[sizes[0]].robot)
    q, dq = np.array(scs[sizes[0]].q0, float), np.zeros(robot.n)
    ctrls = {n: Controller(sc, robot) for n, sc in scs.items()}
    out = {n: {"step": [], "reopened": []} for n in sizes}
    for _ in range(rounds):
        for n, ctrl in ctrls.items():
            ctrl.reset()
            t0 = time.thread_time()
            for _k in range(calls):
                ctrl.step(q, dq)
            out[n]["step"].append((time.thread_time() - t0) / calls)
            ctrl.reset()
            out[n]["reopened"].append(_per_call_reopened(ctrl, q, dq, calls))
    return {"calls": calls, "rounds": rounds,
            "sizes": [{"segments": n, "step_us": 1e6 * statistics.median(out[n]["step"]),
                       "reopened_us": 1e6 * statistics.median(out[n]["reopened"])} for n in sizes]}


def run(quick: bool = False) -> dict:
    rounds = 3 if quick else 7
    loops = [bench_loop(name, kind, rounds, 4.0 if quick else None)
             for name in ("paper-circle", "panda-circle") for kind in ("pid", "nso")]
    instr = [] if quick else [loop_instructions(name, "pid", seconds)
                              for name, seconds in (("paper-circle", 3.0), ("panda-circle", 2.0))]
    return {"loops": loops, "step": bench_step(2000 if quick else 20000, rounds),
            "path_step": bench_path_step(500 if quick else 5000, rounds),
            "instructions": [i for i in instr if i is not None]}


def report(R: dict) -> None:
    print("(t) moving commands: closed loop with a trajectory vs the same scenario with a constant "
          "command (medians, rounds interleaved)")
    for r in R["loops"]:
        print(f"    {r['scenario']:13s} {r['controller']}: {r['periods']} periods, trajectory "
              f"{r['trajectory_s']:.3f} s, constant {r['constant_s']:.3f} s: "
              f"{100 * r['overhead']:+.1f} % (target <= 10 %)")
    for i in R.get("instructions", []):
        n = i["instants"]
        print(f"    {i['scenario']:13s} {i['controller']}: callgrind over {n} instants: the compiled "
              f"loop {i['path_ir'] / n:.0f} instructions per period with the path, "
              f"{i['held_ir'] / n:.0f} held: {100 * i['overhead']:+.1f} %; the command's evaluation "
              f"{i['command_ir_per_period']:.0f} ({100 * i['command_share']:.1f} %)")
    s = R["step"]
    print(f"    Controller.step on the Panda (CPU time per call, medians of {s['rounds']} x "
          f"{s['calls']} calls): {s['step_us']:.2f} us with a constant command; "
          f"{s['moving_us']:.2f} us with an online target moving (Ruckig every period, targets at "
          f"100 Hz): +{s['added_moving_us']:.2f} us (target <= 3 us); {s['replan_us']:.2f} us with "
          f"set_target every period (replanning): +{s['added_replan_us']:.2f} us")
    p = R.get("path_step")
    if p:
        print(f"    Controller.step on the Panda along sampled paths (thread CPU time per call, "
              f"medians of {p['rounds']} x {p['calls']} calls, sizes interleaved): the table opened "
              f"once against re-opened at every call")
        for z in p["sizes"]:
            print(f"      {z['segments']:7d} segments: {z['step_us']:8.2f} us, re-opened "
                  f"{z['reopened_us']:9.2f} us")


def main(argv=None) -> int:
    return script_main("python -m benchmarks.trajectory", __doc__, run, report, argv)


if __name__ == "__main__":
    raise SystemExit(main())
