"""Scaling with the number of links n = 2..7 (table and plot)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.common import arm_scenario, fmt, log, table
from benchmarks.harness import Harness
from benchmarks.sections import planar


def plot_scaling(rows, path: Path, refs=()) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = [r["n"] for r in rows]
    fig, ax = plt.subplots(figsize=(7.0, 5.6), dpi=120)
    series = [("simulate_e2e_ns", "nsctrl.simulate end to end, per period", "o:"),
              ("simulate_loop_ns", "nsctrl.simulate (C loop), per period", "o-"),
              ("c_loop_ns", "C harness: controller + plant, per period", "s-"),
              ("c_plant_ns", "C harness: plant RK4 step", "^--"),
              ("c_controller_ns", "C harness: controller step", "v--")]
    for key, label, style in series:
        pts = [(r["n"], r[key]) for r in rows if r.get(key)]
        if pts:
            ax.plot(*zip(*pts), style, label=label)
    for label, value, style in refs:
        ax.plot([4], [value], style, markersize=10, label=label)
    ax.set_xlabel("links n")
    ax.set_ylabel("ns")
    ax.set_xticks(ns)
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("nsctrl cost per control period vs number of links (null-space PID)")
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


NAME = "scaling"


def run(cfg: dict, ctx, R: dict) -> dict:
    """nsctrl.simulate for n = 2..7 and the C harness for cfg["harness_sizes"]; the plot."""
    harness, sizes = ctx.harness(), cfg["harness_sizes"]
    harness.precompile(sizes)
    rows = []
    for n in range(2, 8):
        log(f"scaling n={n}")
        sc = arm_scenario(n, cfg["scaling_duration_s"])
        s = planar.bench_simulate(sc, cfg["scaling_trials"])
        row = {"n": n, "g_dis": sc.dob.g_dis, "simulate_loop_ns": 1e3 * s["loop_us"],
               "simulate_e2e_ns": 1e3 * s["e2e_us"]}
        if n in sizes:
            reuse = n == 4 and R.get("c")  # the paper arm's harness run of the planar section
            c = R["c"]["pid"] if reuse else Harness.run(harness.executable(sc, f"n{n}"), 20000, 2)
            row.update(c_loop_ns=c["loop_ns"], c_controller_ns=c["controller_ns"],
                       c_plant_ns=c["plant_ns"], c_qdd_ns=c["qdd_ns"])
        rows.append(row)
    refs = []
    if R.get("baseline"):
        refs.append(("(b) NumPy+Pinocchio / 100: the 100x target (n = 4)",
                     1e3 * R["baseline"]["pid"]["us"] / 100, "k*"))
    if R.get("mujoco"):
        refs.append(("(c) MuJoCo bare plant step (n = 4)", 1e3 * R["mujoco"]["us"], "kP"))
    plot_scaling(rows, ctx.args.plot, refs)
    return {"scaling": rows}


def report(R: dict) -> None:
    """The scaling table and the growth exponents."""
    print("\nScaling with the number of links (null-space PID; ns per period, controller and plant per call)")
    rows = [[r["n"], fmt(r["simulate_e2e_ns"]), fmt(r["simulate_loop_ns"]), fmt(r.get("c_loop_ns")),
             fmt(r.get("c_controller_ns")), fmt(r.get("c_plant_ns")), fmt(r.get("c_qdd_ns"))] for r in R["scaling"]]
    print(table(rows, ["n", "simulate e2e", "simulate loop", "C loop", "C controller", "C plant RK4", "C qdd"]))
    ns = np.array([r["n"] for r in R["scaling"]], float)
    loop = np.array([r["simulate_loop_ns"] for r in R["scaling"]])
    p = np.polyfit(np.log(ns), np.log(loop), 1)[0]
    R["scaling_exponent"] = {"simulate_loop": float(p)}
    line = f"  growth over n = 2..7: simulate loop ~ n^{p:.2f}"
    for key, label in (("c_plant_ns", "C plant"), ("c_controller_ns", "C controller")):
        pts = [(r["n"], r[key]) for r in R["scaling"] if r.get(key)]
        if len(pts) > 2:
            e = float(np.polyfit(np.log([x for x, _ in pts]), np.log([y for _, y in pts]), 1)[0])
            R["scaling_exponent"][key] = e
            line += f", {label} ~ n^{e:.2f}"
    print(line)
