"""(f) The Panda (URDF): model calls vs Pinocchio, RK4 in C vs MuJoCo, operation counts,
the chapter's controllers closed loop against MuJoCo and the NumPy + Pinocchio loop."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.callgrind import op_counts
from benchmarks.common import (
    CONTROLLERS,
    PANDA_Q0,
    REPO,
    fmt,
    log,
    med,
    table,
    time_calls,
    trajectory_states,
)
from benchmarks.first_use import bench_derive, bench_first_use
from benchmarks.harness import Harness, bench_rk4_c

PANDA_CALLS = ("R", "g", "h", "J", "fk", "pose", "forward_dynamics")
PANDA_SIZES = ("R", "h", "qdd", "rk4", "S", "J")
PANDA_TARGETS = {  # the targets for URDF arms
    "call_vs_pinocchio": 1.0,     # each Panda model call from Python no slower than Pinocchio's
    "rk4_vs_mujoco": 0.15,        # the Panda's RK4 step in C <= 0.15 x MuJoCo's step (issue 19)
    "first_from_urdf_s": 8.0,     # a new 7-joint URDF's first from_urdf, derive + compile (issue 19)
    "cached_from_urdf_s": 0.1,    # a cached one, in a new process
    "derive_all_s": 40.0,         # python -m derive for every shipped robot (issue 19)
    # the chapter's controllers on the Panda (panda-pose, panda-position; pid and nso)
    "loop_vs_mujoco": 0.2,        # a closed-loop period of nsctrl.simulate <= 0.2 x MuJoCo's step (issue 19)
    "baseline_over_loop": 1 / 25,  # >= 25 x faster than NumPy + Pinocchio (as loop / baseline <= 1/25)
    "controller_c_us": 0.5,       # the generated controller alone in C (issue 19)
    "controller_step_us": 3.0,    # Controller.step from Python
}
PANDA_SCENARIOS = ("panda-pose", "panda-position")



def pinocchio_panda():
    """Pinocchio's Panda from the same URDF: the fingers locked at zero (buildReducedModel),
    gravity (0, 0, -9.81); returns (model, data, frame id of panda_link8)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(REPO / "nsctrl" / "robots" / "panda.urdf"))
    lock = [full.getJointId(name) for name in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81]), np.zeros(3))
    return model, model.createData(), model.getFrameId("panda_link8", pin.BODY)


def bench_panda_calls(calls: int, trials: int) -> dict:
    """Each Panda model call from Python next to Pinocchio's, called directly (no lambda),
    at 1,000 seeded states in the joint limits; and the largest relative difference of the
    values (the two compute the same arm)."""
    import pinocchio as pin

    from nsctrl.model import Robot

    robot = Robot.panda()
    model, data, tip = pinocchio_panda()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    rng = np.random.default_rng(0)
    lim = robot.limits
    states = [(rng.uniform(lim.lower, lim.upper), rng.uniform(-2, 2, 7), rng.uniform(-20, 20, 7))
              for _ in range(1000)]
    qs = [(q,) for q, _, _ in states]
    pairs = {  # name: (nsctrl, its args, pinocchio, its args, what)
        "R": (robot.R, qs, pin.crba, [(model, data, q) for q, in qs], "crba (upper triangle)"),
        "g": (robot.g, qs, pin.computeGeneralizedGravity, [(model, data, q) for q, in qs],
              "computeGeneralizedGravity"),
        "h": (robot.h, [(q, dq) for q, dq, _ in states], pin.nonLinearEffects,
              [(model, data, q, dq) for q, dq, _ in states], "nonLinearEffects"),
        "J": (robot.J, qs, pin.computeFrameJacobian, [(model, data, q, tip, lwa) for q, in qs],
              "computeFrameJacobian (panda_link8, LOCAL_WORLD_ALIGNED)"),
        "fk": (robot.fk, qs, pin.framesForwardKinematics, [(model, data, q) for q, in qs],
               "framesForwardKinematics (oMf not read)"),
        "pose": (robot.pose, qs, pin.framesForwardKinematics, [(model, data, q) for q, in qs],
                 "framesForwardKinematics (oMf not read)"),
        "forward_dynamics": (robot.forward_dynamics, states, pin.aba,
                             [(model, data, q, dq, tau) for q, dq, tau in states], "aba"),
    }
    out = {"states": len(states), "calls": calls, "trials": trials}
    for name, (f, fin, g, gin, what) in pairs.items():
        out[f"model_{name}_us"] = 1e6 * time_calls(f, fin, calls, trials)
        out[f"pin_{name}_us"] = 1e6 * time_calls(g, gin, calls, trials)
        out[f"pin_{name}_name"] = what
        out[f"ratio_{name}"] = out[f"model_{name}_us"] / out[f"pin_{name}_us"]

    def fkr(q):  # framesForwardKinematics and reading the tip's transform, as a caller would
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[tip].homogeneous

    out["pin_pose_read_us"] = 1e6 * time_calls(fkr, qs, calls, trials)
    diff = 0.0
    for q, dq, tau in states[:50]:
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        for mine, ref in ((robot.R(q), M), (robot.forward_dynamics(q, dq, tau), pin.aba(model, data, q, dq, tau)),
                          (robot.pose(q), fkr(q))):
            diff = max(diff, float(np.max(np.abs(mine - ref)) / np.max(np.abs(ref))))
    out["max_rel_diff_vs_nsctrl"] = diff
    return out




def bench_panda_mujoco(steps: int, trials: int) -> dict | None:
    try:
        from benchmarks import mujoco_arm

        per = mujoco_arm.rollout_model_per_step(mujoco_arm.panda_model(), PANDA_Q0, steps, trials)
    except ImportError as exc:
        log(f"MuJoCo not available ({exc}); the Panda rollout skipped: pip install '.[bench]'")
        return None
    return {"steps": steps, "trials": trials, "us": 1e6 * med(per), "trials_us": [1e6 * x for x in per],
            "q0": list(PANDA_Q0)}


def panda_sizes() -> dict:
    """Operation counts of the Panda's generated functions (from the shipped C)."""
    from nsctrl import build
    from nsctrl.model import Robot

    robot = Robot.panda()
    prefix = robot.manifest["prefix"]
    ops = op_counts((build.model_dir(robot.model_id) / f"{prefix}.c").read_text(), prefix)
    out = {}
    for name, o in ops.items():
        out[name] = dict(o, flops=sum(o.get(k, 0) for k in ("mul", "add", "div", "neg", "minmax")))
    return out



def baseline_breakdown(loop, states, calls: int, trials: int) -> dict:
    """Where a period of the NumPy + Pinocchio loop goes: its kinematics (``loop._task``:
    computeJointJacobians, updateFramePlacement, getFrameJacobian, log3) and its plant's
    4 x substeps ``pinocchio.aba`` calls, each timed alone on trajectory states; the rest
    of the period is the law's NumPy and the RK4's vector arithmetic."""
    import pinocchio as pin

    n, m = loop.n, len(loop.sc.work.K_P)
    loop.pose = loop.sc.work.task == "pose"
    loop.x_cmd = np.asarray(loop.sc.work.x_cmd, float)
    loop.R_cmd = np.array(loop.sc.work.R_cmd()) if loop.pose else None
    J6, e = np.empty((6, n)), np.empty(m)
    kin = time_calls(loop._task, [(q, J6, e) for q, _, _ in states], calls, trials)
    aba = time_calls(pin.aba, [(loop.model, loop.data, q, dq, tau) for q, dq, tau in states], calls, trials)
    return {"kinematics_us": 1e6 * kin, "plant_aba_us": 1e6 * 4 * loop.sc.substeps * aba}


def bench_panda_control(harness, trials: int, baseline_periods: int, calls: int,
                        duration: float | None = None, rounds: int = 5) -> dict:
    """The chapter's controllers on the Panda, per period: nsctrl.simulate end to end (the
    whole call) and its C loop alone, the C harness (controller alone, closed loop), the
    NumPy + Pinocchio loop of the same law (benchmarks/baseline_spatial.py) with its cost
    broken down, and Controller.step from Python on 1,000 states of the run. The four laws'
    harnesses run side by side first (``rounds`` interleaved rounds, thread CPU time)."""
    import dataclasses
    import time

    from benchmarks.baseline_spatial import SpatialBaselineLoop
    from nsctrl import Controller, load_scenario, simulate

    out = {}
    scenarios = {}
    for name in PANDA_SCENARIOS:
        for kind in CONTROLLERS:
            sc = load_scenario(name, controller=kind)
            scenarios[name, kind] = sc if duration is None else dataclasses.replace(sc, duration=duration)
    # the four laws' C harness side by side: interleaved rounds, thread CPU time, the medians
    # over the rounds of each run's fastest chunk (the controller's median chunk: c_controller_median_us)
    C = Harness.interleaved({key: harness.executable(sc, "-".join(key)) for key, sc in scenarios.items()},
                            20000, rounds)
    for (name, kind), sc in scenarios.items():
        simulate(sc)  # warm
        walls, loops = [], []
        for _ in range(trials):
            t0 = time.perf_counter()
            loops.append(simulate(sc).wall_time)
            walls.append(time.perf_counter() - t0)
        c = C[name, kind]
        loop = SpatialBaselineLoop(sc)
        base = [loop.run(baseline_periods)["wall_time"] for _ in range(trials)]
        states = trajectory_states(sc)
        ctrl = Controller(sc)
        step = time_calls(ctrl.step, [(q, dq) for q, dq, _ in states], calls, trials, setup=ctrl.reset)
        out[f"{name}/{kind}"] = {
            "periods": sc.n_periods, "simulate_us": 1e6 * med(walls) / sc.n_periods,
            "simulate_loop_us": 1e6 * med(loops) / sc.n_periods,
            "c_loop_us": c["loop_best_ns"] / 1e3, "c_controller_us": c["controller_best_ns"] / 1e3,
            "c_plant_us": c["plant_best_ns"] / 1e3, "c_controller_median_us": c["controller_ns"] / 1e3,
            "baseline_us": 1e6 * med(base) / baseline_periods,
            "baseline_breakdown": baseline_breakdown(loop, states, calls, trials),
            "controller_step_us": 1e6 * step}
    return out


def panda_targets(P: dict) -> list[dict]:
    """The URDF targets of this run: each a value, its limit and whether it is met."""
    rows = []

    def add(key, what, value, unit):
        limit = PANDA_TARGETS[key]
        rows.append({"target": key, "what": what, "value": value, "limit": limit, "unit": unit,
                     "met": None if value is None else value <= limit})

    calls = P.get("calls")
    for name in PANDA_CALLS:
        add("call_vs_pinocchio", f"Robot.{name} / Pinocchio's {calls[f'pin_{name}_name'].split()[0]}",
            calls[f"ratio_{name}"] if calls else None, "x")
    mj, c = P.get("mujoco"), P.get("rk4_c")
    add("rk4_vs_mujoco", "Panda RK4 step in C / MuJoCo rollout step",
        c["rk4_ns"] / (1e3 * mj["us"]) if mj and c else None, "x")
    for case in P.get("first_use") or []:
        if case["derived"]:
            add("first_from_urdf_s", f"first from_urdf, {case['case']}", case["first_from_urdf_s"], " s")
    for case in P.get("first_use") or []:
        add("cached_from_urdf_s", f"cached from_urdf call, {case['case']}", case["cached_from_urdf_s"], " s")
        add("cached_from_urdf_s", f"cached, with the imports it triggers, {case['case']}",
            case["cached_with_imports_s"], " s")
    d = P.get("derive")
    if d and d["robots"] == "all shipped":
        add("derive_all_s", "python -m derive, every shipped robot", d["wall_s"], " s")
    for case, r in (P.get("control") or {}).items():
        add("loop_vs_mujoco", f"{case}: nsctrl.simulate period / MuJoCo step",
            r["simulate_us"] / mj["us"] if mj else None, "x")
        add("baseline_over_loop", f"{case}: nsctrl.simulate / NumPy + Pinocchio period",
            r["simulate_us"] / r["baseline_us"], "x")
        add("controller_c_us", f"{case}: generated controller alone in C", r["c_controller_us"], " us")
        add("controller_step_us", f"{case}: Controller.step from Python", r["controller_step_us"], " us")
    return rows


NAME = "panda"


def run(cfg: dict, ctx, R: dict) -> dict:
    """(f): model calls, RK4 in C vs MuJoCo, sizes, the controllers; first use and derive in a full run."""
    from nsctrl.model import Robot

    quick, P = ctx.quick, {}
    log("(f) the Panda: model calls from Python vs Pinocchio")
    P["calls"] = bench_panda_calls(cfg["python_calls"], cfg["python_trials"])
    log("(f) the Panda: MuJoCo rollout of the bare Panda (RK4)")
    P["mujoco"] = bench_panda_mujoco(cfg["mujoco_steps"], cfg["mujoco_trials"])
    work = Path(tempfile.mkdtemp(prefix="nsctrl-bench-panda-"))
    try:
        log("(f) the Panda: its RK4 step in C (benchmarks/rk4_timing.c)")
        P["rk4_c"] = bench_rk4_c(Robot.panda(), work, cfg["mujoco_steps"], cfg["harness_repeats"])
        P["sizes"] = panda_sizes()
        log("(f) the Panda: the chapter's controllers, closed loop (nsctrl, C harness, NumPy + Pinocchio)")
        P["control"] = bench_panda_control(Harness(work), cfg["simulate_trials"],
                                           cfg["panda_baseline_periods"], cfg["python_calls"],
                                           cfg["panda_duration_s"], cfg["harness_rounds"])
        if quick:
            log("(f) quick run: first use and python -m derive skipped")
            P["first_use"], P["derive"] = None, None
        else:
            P["first_use"] = bench_first_use(work)
            log("(f) python -m derive, every shipped robot (a few minutes)")
            P["derive"] = bench_derive()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    P["targets"] = panda_targets(P)
    return {"panda": P}


def report(R: dict) -> None:
    """The tables of (f) and its targets."""
    P = R["panda"]
    c = P["calls"]
    print("\n(f) The Panda (nsctrl/robots/panda.urdf, 7 joints, tip panda_link8): model calls from Python, "
          "per call\n  (Pinocchio called directly, no lambda; fk/pose next to framesForwardKinematics without "
          f"reading oMf: with it {fmt(c['pin_pose_read_us'], ' us')};\n  values equal to "
          f"{fmt(c['max_rel_diff_vs_nsctrl'])} relative)")
    rows = [[name, fmt(c[f"model_{name}_us"], " us"), fmt(c[f"pin_{name}_us"], " us"), fmt(c[f"ratio_{name}"], "x"),
             c[f"pin_{name}_name"]] for name in PANDA_CALLS]
    print(table(rows, ["Robot.", "nsctrl", "pinocchio", "ratio", "pinocchio function"]))
    k, mj = P["rk4_c"], P["mujoco"]
    ratio = k["rk4_ns"] / (1e3 * mj["us"]) if mj else None
    print(f"\n  RK4 step in C (benchmarks/rk4_timing.c, {k['steps']:,.0f} steps of 1e-4 s from the ready pose, zero "
          f"torque): {fmt(k['rk4_ns'], ' ns')} (forward dynamics alone {fmt(k['qdd_ns'], ' ns')});\n  MuJoCo rollout "
          f"of the bare Panda (same URDF, RK4, same steps): {fmt(mj['us'] if mj else None, ' us')} per step; "
          f"nsctrl / MuJoCo = {fmt(ratio, 'x')}")
    print("\n  Expression sizes: operations in the Panda's generated C (inclusive of the functions each calls)")
    rows = []
    for name in PANDA_SIZES:
        o = P["sizes"].get(name, {})
        rows.append([name, o.get("mul"), o.get("add"), o.get("div"), o.get("neg"), o.get("sin"), o.get("cos"),
                     o.get("sqrt"), o.get("flops")])
    print(table(rows, ["function", "mul", "add", "div", "neg", "sin", "cos", "sqrt", "total"]))
    if P.get("first_use"):
        print("\n  First use of a URDF (new process, empty cache) and cached (new processes, median of 3: the "
              "call alone, its modules imported first,\n  and with the first imports it triggers)")
        rows = []
        for u in P["first_use"]:
            st = u["first"]["steps"]
            rows.append([u["case"], "derived" if u["derived"] else "compiled only", fmt(u["first_from_urdf_s"], " s"),
                         fmt(st.get("symbolic model")), fmt(st.get("CasADi functions")),
                         fmt(st.get("identities checked numerically")), fmt(st.get("C generated")),
                         fmt(st.get("compiled")), fmt(u["cached_from_urdf_s"], " s"),
                         fmt(u["cached_with_imports_s"], " s")])
        print(table(rows, ["URDF", "", "first", "symbolic", "CasADi", "checks", "C", "compile", "cached",
                           "with imports"]))
    d = P.get("derive")
    if d:
        print(f"\n  python -m derive ({d['robots']}, 2 jobs): {fmt(d['wall_s'], ' s')} wall (generic proofs "
              f"{fmt(d['generic_proofs_s'], ' s')})")
        rows = [[name, fmt(r["total_s"], " s"), "; ".join(f"{k} {v:g} s" for k, v in r["steps"].items())]
                for name, r in d["per_robot"].items()]
        print(table(rows, ["robot", "total", "steps"]))
    if P.get("control"):
        print("\n  The chapter's controllers on the Panda, per 0.1 ms period (panda-pose: 6-D pose task; "
              "panda-position: 3-D; C: the harness's thread CPU time, the four laws in interleaved "
              "rounds, medians of each run's fastest chunk)")
        rows = [[case, fmt(r["simulate_us"], " us"), fmt(r["c_loop_us"], " us"), fmt(r["c_controller_us"], " us"),
                 fmt(r["baseline_us"], " us"), fmt(r["baseline_us"] / r["simulate_us"], "x"),
                 fmt(r["simulate_us"] / mj["us"] if mj else None, "x"), fmt(r["controller_step_us"], " us")]
                for case, r in P["control"].items()]
        print(table(rows, ["scenario/controller", "simulate", "C loop", "controller (C)", "NumPy+Pinocchio",
                           "speed-up", "/ MuJoCo step", "Controller.step"]))
        print("\n  The NumPy + Pinocchio period broken down (kinematics and the plant's aba calls timed alone)")
        rows = []
        for case, r in P["control"].items():
            b = r["baseline_breakdown"]
            rest = r["baseline_us"] - b["kinematics_us"] - b["plant_aba_us"]
            rows.append([case, fmt(r["baseline_us"], " us"), fmt(b["kinematics_us"], " us"),
                         fmt(b["plant_aba_us"], " us"), fmt(rest, " us"), fmt(r["simulate_loop_us"], " us")])
        print(table(rows, ["scenario/controller", "period", "kinematics", "plant: 4 aba", "law + RK4 NumPy",
                           "nsctrl C loop alone"]))
    print("\n  Targets for URDF arms (this run)")
    rows = [[t["what"], fmt(t["value"], t["unit"]), f"<= {fmt(t['limit'], t['unit'])}",
             {True: "met", False: "MISSED", None: "n/a"}[t["met"]]] for t in P["targets"]]
    print(table(rows, ["target", "value", "limit", ""]))
