"""Stream targets to a running controller: Controller.set_target at 100 Hz, the law at 10 kHz.

A planner or a teleoperator sends a new flange position every 10 ms (here: the samples of
examples/figure-eight.csv, offsets from the start); the controller runs every 0.1 ms and
moves its command to each new target by a jerk-limited motion (Ruckig, under the
scenario's [work.motion_limits]). The plant is nsctrl's Panda (RK4 of (1) per period);
any other plant (MuJoCo, hardware) takes its place in `plant_step`.

    .venv/bin/python examples/stream_targets.py [--csv FILE] [--scenario panda-circle]

Prints the RMS and peak distance of the flange to the streamed targets and to the command.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from nsctrl import Controller, Robot, load_scenario

HERE = Path(__file__).resolve().parent


def read_targets(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, offsets) of a CSV with the header t,x,y,z (comments after #)."""
    rows = [ln.split("#")[0].strip() for ln in path.read_text().splitlines()]
    rows = [r for r in rows if r and not r.startswith("t,")]
    data = np.array([[float(v) for v in r.split(",")] for r in rows])
    return data[:, 0], data[:, 1:4]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", type=Path, default=HERE / "figure-eight.csv")
    ap.add_argument("--scenario", default="panda-circle", help="gains, Ts and motion limits")
    args = ap.parse_args(argv)
    sc = load_scenario(args.scenario)
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0, float), np.array(sc.dq0, float)
    start = robot.fk(q)
    t_csv, offsets = read_targets(args.csv)
    every = int(round(0.01 / sc.Ts))           # 100 Hz targets at the controller's 1 / Ts
    periods = int(round((t_csv[-1] + 1.0) / sc.Ts))
    o = ctrl.command.offsets["x_cmd"]
    to_target, to_command = [], []
    target = start
    for k in range(periods):
        if k % every == 0:                     # a new target arrives
            i = min(int(np.searchsorted(t_csv, k * sc.Ts)), len(t_csv) - 1)
            target = start + offsets[i]
            ctrl.set_target(target)            # position only: the orientation target is kept
        tau = ctrl.step(q, dq)
        x = robot.fk(q)
        to_target.append(np.linalg.norm(x - target))
        to_command.append(np.linalg.norm(x - ctrl.r[o]))
        q, dq = robot.rk4_step(q, dq, tau, sc.Ts)   # the plant: one period
    for name, e in (("streamed target", to_target), ("command", to_command)):
        e = np.array(e)
        print(f"flange to the {name}: RMS {1e3 * np.sqrt(np.mean(e**2)):.3f} mm, "
              f"peak {1e3 * e.max():.3f} mm over {periods * sc.Ts:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
