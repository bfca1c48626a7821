"""The Franka torque loop's timing against franka-sim (docs/franka.md, benchmarks/README.md).

    python -m benchmarks.franka [--seconds 60] [--host 127.0.0.2] [--out FILE.json]

Side by side, against one franka-sim server (both enforce flags on, bound to ``--host``):

* a bare pylibfranka torque loop: the state to NumPy (q, dq), zero Torques, GC off;
* the same bare loop sending a precomputed swing of joint 3 (:func:`swing`): the server's
  plant moves, as under a controller, with nothing computed in the loop (whether a lost
  cycle is the client's or the moving plant's);
* nsctrl's loop (:func:`nsctrl.franka.loop.run`): the fr3-null-sweep controller (null-space
  observer), its parameter table held at its last row past the scenario's 20 s, the torque
  limiter, the guards, the recording.

The bare loop and nsctrl's run twice, in the order bare, nsctrl, bare, nsctrl: first with the
loop's core left to idle between the states, then with it kept awake (``[franka]
keep_core_awake``, nsctrl's default: :func:`nsctrl.franka.loop.core_awake`, a SCHED_IDLE
spinner on the loop's core), so that each added median compares the two loops under the same
conditions. Each runs ``--seconds`` of robot time. On a machine of two or more cores the
loops run on the last core and franka-sim on the others (:func:`split_cores`): on the robot
the FCI runs on its own computer, and here the simulator's physics between two states
would otherwise run on the loop's core and evict its caches, for both loops alike.
Reported per loop: compute time per cycle (readOnce returning -> writeOnce called; median,
p99, p99.9, max, us), libfranka's Durations (cycles longer than 1 ms, lost cycles), the
command success rate (min) and a reflex that ended a loop early (``fault``, e.g. the
comm-constraint violation of a loaded machine); and nsctrl's added median. ``cycles`` are
the states a loop answered: a bare loop answers ``--seconds`` x 1000 however many cycles it
lost, nsctrl's loop follows the robot's time, so each lost cycle is one state fewer. Timings
on a shared machine are noisy: the two loops run back to back in one process, and the
figures to compare are the ratios of one run.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def stats(compute_us, duration_ms, success) -> dict:
    c, d = np.asarray(compute_us), np.asarray(duration_ms)[1:]
    r = np.rint(d).astype(int)
    return {"cycles": int(len(c)), "compute_us": {
        "median": float(np.median(c)), "p99": float(np.percentile(c, 99)),
        "p99.9": float(np.percentile(c, 99.9)), "max": float(np.max(c))},
        "durations_over_1ms": int(np.sum(r > 1)), "lost_cycles": int(np.sum(np.maximum(r - 1, 0))),
        "success_min": float(np.min(success))}


def swing(cycles: int, amplitude: float = 3.0, hz: float = 0.5) -> np.ndarray:
    """The moving bare loop's torques (cycles, 7), N m: ``amplitude sin(2 pi hz t)`` on joint 3
    (index 2), zero elsewhere, t = k ms; it starts from zero and changes by at most
    2 pi hz amplitude = 9.4 N m/s (the FCI allows 1000), and swings joint 3 by a few tenths
    of a radian against the plant's armature, damping and friction."""
    tau = np.zeros((cycles, 7))
    tau[:, 2] = amplitude * np.sin(2 * np.pi * hz * 1e-3 * np.arange(cycles))
    return tau


def bare_loop(host: str, cycles: int, torques: np.ndarray | None = None) -> dict:
    """The state to NumPy, precomputed Torques (zero, or the rows of ``torques``: the plant
    moves as it does under a controller, with no computation in the loop), GC off."""
    import pylibfranka as franka

    robot = franka.Robot(host, franka.RealtimeConfig.kIgnore)
    control = robot.start_torque_control()
    comp, dur, succ, q3 = np.zeros(cycles), np.zeros(cycles), np.zeros(cycles), np.zeros(cycles)
    rows = [[0.0] * 7] * cycles if torques is None else [list(map(float, r)) for r in torques]
    clock = time.perf_counter_ns
    gc.disable()
    k, fault = 0, None
    try:
        for k in range(cycles):
            state, duration = control.readOnce()
            t0 = clock()
            q, dq = np.asarray(state.q, float), np.asarray(state.dq, float)  # noqa: F841
            cmd = franka.Torques(rows[k])
            cmd.motion_finished = k == cycles - 1
            comp[k] = (clock() - t0) * 1e-3
            control.writeOnce(cmd)
            dur[k], succ[k] = duration.to_sec() * 1e3, state.control_command_success_rate
            q3[k] = q[2]
        k = cycles
    except franka.ControlException as exc:  # reported, not hidden: the cycles up to it count
        fault = str(exc)
    finally:
        gc.enable()
    m = max(k, 2)
    return {**stats(comp[:m], dur[:m], succ[:m]), "fault": fault,
            "joint3_travel_rad": float(np.ptp(q3[:m]))}


def nsctrl_loop(host: str, cycles: int, awake: bool = True) -> dict:
    """nsctrl's loop with the fr3-null-sweep observer controller, ``cycles`` long, its core
    kept awake or not (``awake``)."""
    from nsctrl.franka import commands, loop, preflight, robot
    from nsctrl.franka.table import load
    from nsctrl.model import Robot

    scenario, spec = load("fr3-null-sweep", controller="nso")
    model = Robot(scenario.robot).with_gravity(0.0)
    arm = robot.connect(host, "ignore")
    tg = commands.targets(scenario, spec, model, arm.read_once().q)
    run = commands.check_targets(scenario, spec, model, tg)
    C = commands.parameter_table(run, spec, model, tg)
    Rt = commands.command_table(run, spec, model, tg)
    C, Rt = (np.vstack([X, np.repeat(X[-1:], max(0, cycles - len(X)), axis=0)])[:cycles]
             for X in (C, Rt))
    law = loop.make_law(model, run.law, C, Rt, tg.q0, run.Ts)
    rec = preflight.recorder_for(run, model, cycles)
    fault = None
    with loop.realtime_priority(), loop.core_awake(law.lib, awake):
        control = arm.start_torque_control()
        try:
            loop.run(robot.RobotIO(control), law, preflight.limiter_for(run, spec, model),
                     preflight.guards_for(spec, model), rec, loop.Stop())
        except Exception as exc:  # noqa: BLE001 - a reflex: reported with the cycles before it
            if not robot.is_fault(exc):
                raise
            fault = str(exc)
    a = rec.arrays()
    return {**stats(a["compute_us"], a["duration_ms"], a["success"]), "fault": fault,
            "joint3_travel_rad": float(np.ptp(a["q"][:, 2]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.franka", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--host", default="127.0.0.2", help="a loopback address (default 127.0.0.2)")
    ap.add_argument("--out", help="JSON file")
    args = ap.parse_args(argv)
    from nsctrl.franka import simserver
    from nsctrl.spec import load_scenario

    cycles = int(args.seconds * 1000)
    plant = load_scenario("fr3-pose").plant
    mjcf = simserver.write_mjcf(Path(tempfile.mkdtemp(prefix="nsctrl-bench-")) / "fr3.xml",
                                plant.armature, plant.damping, plant.friction)
    out = {}
    from nsctrl.franka.loop import core_awake
    from nsctrl.model import Robot

    lib = Robot.fr3().lib
    loop_core, server_cores = split_cores()
    if loop_core is not None:  # the loops on one core, franka-sim on the others
        os.sched_setaffinity(0, {loop_core})
    out["cores"] = {"loop": loop_core, "franka_sim": sorted(server_cores) if server_cores else None}
    with simserver.FrankaSim(args.host, mjcf, cpus=server_cores):
        for awake, tag in ((False, ""), (True, "_awake")):
            with loop_priority(), core_awake(lib, awake):
                out["bare" + tag] = bare_loop(args.host, cycles)
            out["nsctrl" + tag] = nsctrl_loop(args.host, cycles, awake)
            out["added_median_us" + tag] = (out["nsctrl" + tag]["compute_us"]["median"]
                                            - out["bare" + tag]["compute_us"]["median"])
        with loop_priority():  # the same plant motion as a controller's, nothing computed
            out["bare_moving"] = bare_loop(args.host, cycles, swing(cycles))
    text = json.dumps(out, indent=2)
    print(text)
    if args.out:
        Path(args.out).write_text(text + "\n")
    return 0


def split_cores() -> tuple[int | None, set[int] | None]:
    """The loop's core and franka-sim's: the last core this process may use for the loops
    (each loop's thread, and the spinner of a core kept awake), the others for the server,
    so that the simulator's physics and network threads do not run on the loop's core
    between two states, as on the robot, whose FCI runs on its own computer. (None, None)
    with a single core."""
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return None, None
    return cores[-1], set(cores[:-1])


def loop_priority():
    from nsctrl.franka.loop import realtime_priority

    return realtime_priority()


if __name__ == "__main__":
    sys.exit(main())
