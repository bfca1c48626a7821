"""(a)-(e) The paper arm: nsctrl.simulate, the NumPy + Pinocchio loop, MuJoCo's rollout, the
generated controller in C and from Python, model calls next to Pinocchio's; the targets."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from benchmarks.common import (
    CONTROLLERS,
    fmt,
    log,
    med,
    paper,
    table,
    time_calls,
    trajectory_states,
)
from benchmarks.harness import Harness

NAME = "planar"

TARGETS = {  # the targets
    "speedup_vs_numpy": 100.0,      # (a) at least 100x faster per period than (b)
    "ratio_vs_mujoco": 0.3,         # (a) at most 0.3x MuJoCo's bare plant step (c)
    "step_python_us": 3.0,          # Controller.step from Python
    "controller_c_ns": 300.0,       # the generated controller in C
    "orchestration": 0.5,           # Python-level orchestration over the pure-C time
}


def bench_simulate(sc, trials: int) -> dict:
    from nsctrl.simulation import simulate

    simulate(dataclasses.replace(sc, duration=0.01), progress=False)  # build/load, warm
    loop, e2e = [], []
    for _ in range(trials):
        t0 = time.perf_counter()
        r = simulate(sc, progress=False)
        e2e.append((time.perf_counter() - t0) / sc.n_periods)
        loop.append(r.wall_time / sc.n_periods)
    return {"periods": sc.n_periods, "trials": trials,
            "e2e_us": 1e6 * med(e2e), "loop_us": 1e6 * med(loop),
            "e2e_trials_us": [1e6 * x for x in e2e], "loop_trials_us": [1e6 * x for x in loop]}


# ---------------------------------------------------------------------------------------
# (b) NumPy + Pinocchio
# ---------------------------------------------------------------------------------------
def bench_baseline(sc, periods: int, trials: int) -> dict:
    from benchmarks.baseline import BaselineLoop
    from nsctrl.simulation import simulate

    loop = BaselineLoop(sc)
    loop.run(min(periods, 200))  # warm
    per = []
    for _ in range(trials):
        out = loop.run(periods)
        per.append(out["wall_time"] / periods)
    ref = simulate(dataclasses.replace(sc, duration=periods * sc.Ts), progress=False)
    diff = max(float(np.max(np.abs(out[k] - getattr(ref, k))) / np.max(np.abs(getattr(ref, k))))
               for k in ("q", "dq", "tau"))
    return {"periods": periods, "trials": trials, "us": 1e6 * med(per),
            "trials_us": [1e6 * x for x in per], "max_rel_diff_vs_nsctrl": diff}


# ---------------------------------------------------------------------------------------
# (c) MuJoCo
# ---------------------------------------------------------------------------------------
def bench_mujoco(sc, steps: int, trials: int) -> dict | None:
    try:
        from benchmarks import mujoco_arm

        per = mujoco_arm.rollout_per_step(sc.robot, sc.q0, steps, trials, timestep=sc.Ts / sc.substeps)
    except ImportError as exc:
        log(f"MuJoCo not available ({exc}); (c) skipped: pip install '.[bench]'")
        return None
    return {"steps": steps, "trials": trials, "us": 1e6 * med(per), "trials_us": [1e6 * x for x in per]}


# ---------------------------------------------------------------------------------------


def bench_python_calls(calls: int, trials: int) -> dict:
    import pinocchio as pin

    from benchmarks.baseline import pinocchio_arm
    from nsctrl.controller import Controller
    from nsctrl.model import Robot

    out = {}
    sc = paper("pid")
    robot = Robot(sc.robot)
    states = trajectory_states(sc)
    for kind in CONTROLLERS:
        ctrl = Controller(paper(kind), robot)
        out[f"step_{kind}_us"] = 1e6 * time_calls(ctrl.step, [(q, dq) for q, dq, _ in states], calls,
                                                  trials, setup=ctrl.reset)
    model, data = pinocchio_arm(sc.robot)
    tip = model.getFrameId("tip")
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    qs = [(q,) for q, _, _ in states]
    md = [(model, data, q) for q, _, _ in states]
    pairs = {  # name: (nsctrl, its args, pinocchio, its args, what): both called directly
        "R": (robot.R, qs, pin.crba, md, "crba"),
        "g": (robot.g, qs, pin.computeGeneralizedGravity, md, "computeGeneralizedGravity"),
        "J": (robot.J, qs, pin.computeFrameJacobian, [(model, data, q, tip, lwa) for q, _, _ in states],
              "computeFrameJacobian (tip, LOCAL_WORLD_ALIGNED)"),
        "forward_dynamics": (robot.forward_dynamics, [(q, dq, tau) for q, dq, tau in states], pin.aba,
                             [(model, data, q, dq, tau) for q, dq, tau in states], "aba"),
    }
    for name, (f, fin, g, gin, pname) in pairs.items():
        out[f"model_{name}_us"] = 1e6 * time_calls(f, fin, calls, trials)
        out[f"pin_{name}_us"] = 1e6 * time_calls(g, gin, calls, trials)
        out[f"pin_{name}_name"] = pname
    out["pin_aba_us"] = out["pin_forward_dynamics_us"]  # pinocchio.aba, as the baseline's plant calls it
    return out


# ---------------------------------------------------------------------------------------


def run(cfg: dict, ctx, R: dict) -> dict:
    """(a)-(e) on the paper scenario, the C harness of paper/pid and paper/nso, the ratios."""
    out = {"simulate": {}, "baseline": {}}
    for kind in CONTROLLERS:
        log(f"(a) nsctrl.simulate paper/{kind}")
        out["simulate"][kind] = bench_simulate(paper(kind, duration=cfg["simulate_duration_s"]),
                                               cfg["simulate_trials"])
    for kind in CONTROLLERS:
        log(f"(b) NumPy + Pinocchio baseline paper/{kind}")
        out["baseline"][kind] = bench_baseline(paper(kind), cfg["baseline_periods"], cfg["baseline_trials"])
    log("(c) MuJoCo rollout")
    out["mujoco"] = bench_mujoco(paper(), cfg["mujoco_steps"], cfg["mujoco_trials"])
    log("(d), (e) calls from Python")
    out["python"] = bench_python_calls(cfg["python_calls"], cfg["python_trials"])
    harness = ctx.harness()
    log(f"compiling the C harness ({', '.join(f'n={n}' for n in cfg['harness_sizes'])}) in {harness.dir}")
    harness.precompile(cfg["harness_sizes"])
    log(f"(d) C harness paper/{', '.join(CONTROLLERS)}, interleaved rounds")
    out["c"] = Harness.interleaved({kind: harness.executable(paper(kind), f"paper-{kind}")
                                    for kind in CONTROLLERS}, cfg["harness_periods"],
                                   cfg["harness_rounds"])
    out["ratios"], out["targets"] = ratios_and_targets(out)
    return out


def ratios_and_targets(R: dict) -> tuple[dict, list[dict]]:
    """The issue's targets as ratios of this run, each with its value per controller."""
    ratios, targets = {}, []
    for kind in CONTROLLERS:
        a, b, c = R["simulate"][kind], R["baseline"][kind], R["c"][kind]
        mj = R["mujoco"]["us"] if R["mujoco"] else None
        ratios[kind] = {
            "speedup_vs_numpy": b["us"] / a["e2e_us"],
            "speedup_vs_numpy_loop_only": b["us"] / a["loop_us"],
            "ratio_vs_mujoco": a["e2e_us"] / mj if mj else None,
            "ratio_vs_mujoco_loop_only": a["loop_us"] / mj if mj else None,
            "orchestration": a["e2e_us"] / (c["loop_ns"] / 1e3) - 1,
            "orchestration_loop_only": a["loop_us"] / (c["loop_ns"] / 1e3) - 1,
            "step_python_us": R["python"][f"step_{kind}_us"],
            "controller_c_ns": c["controller_ns"],
            "step_python_vs_pin_aba": R["python"][f"step_{kind}_us"] / R["python"]["pin_aba_us"],
        }
    spec = [("speedup_vs_numpy", ">=", "closed loop per period vs NumPy+Pinocchio (b)", "x"),
            ("ratio_vs_mujoco", "<=", "closed loop per period / MuJoCo bare plant step (c)", "x"),
            ("step_python_us", "<=", "Controller.step from Python", " us"),
            ("controller_c_ns", "<=", "generated controller in C, per call", " ns"),
            ("orchestration", "<=", "Python orchestration over the pure-C loop", "")]
    for key, op, what, unit in spec:
        vals = {k: ratios[k][key] for k in CONTROLLERS}
        if any(v is None for v in vals.values()):
            met = None
        elif op == ">=":
            met = all(v >= TARGETS[key] for v in vals.values())
        else:
            met = all(v <= TARGETS[key] for v in vals.values())
        targets.append({"target": key, "what": what, "op": op, "limit": TARGETS[key], "unit": unit,
                        "values": vals, "met": met})
    return ratios, targets


def report(R: dict) -> None:
    """The tables of (a)-(e) and the targets."""
    S, B, C, P = R["simulate"], R["baseline"], R["c"], R["python"]
    mj = R["mujoco"]
    print("\n(a)-(e) The paper arm, per period = one Ts = 0.1 ms of the paper scenario")
    rows = [
        ["(a) nsctrl.simulate, per period (end to end)", fmt(S["pid"]["e2e_us"], " us"), fmt(S["nso"]["e2e_us"], " us")],
        ["    the C loop alone (Result.wall_time)", fmt(S["pid"]["loop_us"], " us"), fmt(S["nso"]["loop_us"], " us")],
        ["(b) NumPy + Pinocchio aba closed loop, per period", fmt(B["pid"]["us"], " us"), fmt(B["nso"]["us"], " us")],
        ["    of which the plant's 4 pinocchio.aba calls (timed alone)", fmt(4 * P["pin_aba_us"], " us"), "(same)"],
        ["    of which the law and the RK4's NumPy (the rest)", fmt(B["pid"]["us"] - 4 * P["pin_aba_us"], " us"),
         fmt(B["nso"]["us"] - 4 * P["pin_aba_us"], " us")],
        ["    (same trajectory as (a): max rel. difference)", fmt(B["pid"]["max_rel_diff_vs_nsctrl"]),
         fmt(B["nso"]["max_rel_diff_vs_nsctrl"])],
        ["(c) MuJoCo rollout, bare plant (RK4), per step", fmt(mj["us"], " us") if mj else "-", "(same)"],
        ["(d) controller alone, C harness, per call", fmt(C["pid"]["controller_ns"], " ns"), fmt(C["nso"]["controller_ns"], " ns")],
        ["    plant alone (RK4 step), C harness", fmt(C["pid"]["plant_ns"], " ns"), fmt(C["nso"]["plant_ns"], " ns")],
        ["    controller + plant, C harness, per period", fmt(C["pid"]["loop_ns"], " ns"), fmt(C["nso"]["loop_ns"], " ns")],
        ["    Controller.step from Python, per call", fmt(P["step_pid_us"], " us"), fmt(P["step_nso_us"], " us")],
        ["    pinocchio.aba from Python, per call", fmt(P["pin_aba_us"], " us"), "(same)"],
    ]
    print(table(rows, ["item", "pid", "nso"]))
    rows = [[f"{name}", fmt(P[f"model_{name}_us"], " us"), fmt(P[f"pin_{name}_us"], " us"), P[f"pin_{name}_name"]]
            for name in ("R", "g", "J", "forward_dynamics")]
    print("\n(e) model calls from Python, per call")
    print(table(rows, ["Robot.", "nsctrl", "pinocchio", "pinocchio function"]))

    print("\nTargets (ratios of this run; both controllers must meet them)")
    rows = []
    for t in R["targets"]:
        v = t["values"]
        met = {True: "met", False: "MISSED", None: "n/a"}[t["met"]]
        rows.append([t["what"], fmt(v["pid"], t["unit"]), fmt(v["nso"], t["unit"]),
                     f"{t['op']} {fmt(t['limit'], t['unit'])}", met])
    print(table(rows, ["target", "pid", "nso", "limit", ""]))
    r = R["ratios"]
    print(f"  (loop only, without Python setup and result: vs (b) {fmt(r['pid']['speedup_vs_numpy_loop_only'], 'x')}"
          f" / {fmt(r['nso']['speedup_vs_numpy_loop_only'], 'x')}, vs (c) "
          f"{fmt(r['pid']['ratio_vs_mujoco_loop_only'], 'x')} / {fmt(r['nso']['ratio_vs_mujoco_loop_only'], 'x')},"
          f" orchestration {fmt(100 * r['pid']['orchestration_loop_only'], ' %')} / "
          f"{fmt(100 * r['nso']['orchestration_loop_only'], ' %')})")
