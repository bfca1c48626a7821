"""One generated controller step alone in C, for variants of its derivation (A/B timing).

``python -m benchmarks.law_variants [--law pid_pose ...] [--rounds 7] [--calls 200000]``

The Panda's symbolic model is built once; for each variant (functions of the derivation
replaced for the variant's generation, see VARIANTS: the resolution of
derive/controllers.py with the condition estimate the laws had before, or the limit term
of derive/limits.py left out) the
``<law>_step`` function is generated alone, compiled at the build's hot level (-O3) with a small driver that
calls it ``calls`` times on the panda scenario's state and parameters, and the
executables are run in interleaved rounds; medians of ns per call are printed, with
the largest difference of the outputs from the first variant. The driver times with
the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID), so time the process spends waiting
for a core on a loaded machine is not counted.

``--harness`` adds, in the same interleaved rounds, the suite's C harness for each law
(benchmarks/harness.c: the law as generated into the shipped library, replayed over the
inputs of a closed-loop run of panda-pose / panda-position, the same clock; its fastest
chunk ``controller_best_ns``, the suite's figure, and its median chunk ``controller_ns``),
so the two timings of the laws can be compared side by side.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from nsctrl.derive import controllers, limits
from nsctrl.derive.codegen import Generator
from nsctrl.derive.pipeline import symbolic_model

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "law.h"
static double in[7][512], out[3][512], w[20000];
static casadi_int iw[1000];
int main(int argc, char **argv) {
  long calls = atol(argv[1]);
  FILE *f = fopen(argv[2], "r");
  for (int i = 0; i < 7; i++) { int n; if (fscanf(f, "%d", &n) != 1) return 2;
    for (int k = 0; k < n; k++) if (fscanf(f, "%lf", &in[i][k]) != 1) return 2; }
  const double *arg[64] = {in[0], in[1], in[2], in[3], in[4], in[5], in[6]};  /* t q dq s r p c */
  double *res[64] = {out[0], out[1], out[2]};
  double acc = 0, best = 1e30;
  for (int r = 0; r < 20; r++) {
    struct timespec a, b;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
    for (long i = 0; i < calls / 20; i++) { LAW(arg, res, iw, w, 0); acc += out[0][0]; in[1][0] += 1e-12; }
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
    double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / (calls / 20);
    if (ns < best) best = ns;
  }
  printf("%.3f %.17g", best, acc);
  for (int k = 0; k < 7; k++) printf(" %.17g", out[0][k]);
  printf("\n");
  return 0;
}
"""


def variant_iterations():
    """The estimate the laws had before kappa_F (issue 19): cond_2 by the Rayleigh quotients
    after 5 power and 5 inverse iterations from the all-ones vector (unnormalised, scaled
    by 1/tr and tr), through a factorisation of A + 1e-15 tr I, then the damped or undamped
    factorisation of A for the solve, dividing by the pivots at each use."""
    def resolution(J, JJT, cond_max, damping):
        m = JJT.shape[0]
        if m == 2:
            return ORIGINAL[controllers, "resolution"](J, JJT, cond_max, damping)
        tr = sum(JJT[i, i] for i in range(m))
        inv_tr = 1 / tr
        factor = controllers.ldl_factor(JJT + 1e-15 * tr * ca.SX.eye(m))
        x = y = ca.SX.ones(m)
        for _ in range(5):
            x = ca.mtimes(JJT, x) * inv_tr
            y = controllers.ldl_apply(factor, y) * tr
        lam_max = ca.mtimes([x.T, JJT, x]) / ca.dot(x, x)
        lam_min = ca.mtimes([y.T, JJT, y]) / ca.dot(y, y)
        cond = lam_max / ca.fmax(lam_min, 1e-300 * lam_max)
        lam2 = ca.if_else(cond > cond_max, damping ** 2, 0)
        return controllers.resolve(J, JJT, lam2), cond
    return {(controllers, "resolution"): resolution}


def variant_without_limits():
    """The laws without the joint-limit term of docs/interpretation.md section 7: dU_L/dq
    = 0 and the integrator's gate 1 (what the term costs: issue 17's <= 5 % of a period)."""
    return {(limits, "gradient"): lambda q, C: ca.SX.zeros(q.shape[0]),
            (limits, "integrator_gate"): lambda q, C: 1}


#: name -> the replacements {(module, attribute): function} of that variant's derivation
VARIANTS = {"current": lambda: {}, "iterations": variant_iterations,
            "without_limits": variant_without_limits}


def generator():
    from nsctrl.derive.__main__ import chain_of

    gen = Generator(symbolic_model(chain_of("panda")), "urdf7_bench")
    M, sx = gen.model, gen.sx
    gen.R, gen.g, gen.f, gen.J = sx(M.R), sx(M.g), sx(M.f), sx(M.J)
    return gen


def inputs(law: str) -> list[np.ndarray]:
    from nsctrl import Controller, load_scenario

    task, kind = law.split("_")[1], law.split("_")[0]
    sc = load_scenario(f"panda-{task}", controller=kind)
    ctrl = Controller(sc)
    q = np.array(sc.q0) + 0.05
    dq = np.full(sc.n, 0.1)
    ctrl.reset(q, dq)
    return [np.array([0.01]), q, dq, np.asarray(ctrl.s, float), np.asarray(ctrl.r, float),
            np.asarray(ctrl.model.p, float), np.asarray(ctrl.c, float)]


ORIGINAL = {(controllers, "resolution"): controllers.resolution,
            (limits, "gradient"): limits.gradient,
            (limits, "integrator_gate"): limits.integrator_gate}


def _compile(gen, law: str, name: str, tmp: Path) -> Path:
    """``<law>_step`` of variant ``name`` generated alone and compiled with the driver."""
    replaced = VARIANTS[name]()
    try:
        for (module, attr), fn in replaced.items():
            setattr(module, attr, fn)
        kind, task = law.split("_")
        before = len(gen.functions)
        controllers.add_controller(gen, kind, task)
        f = gen.functions[before]
    finally:
        for (module, attr) in replaced:
            setattr(module, attr, ORIGINAL[module, attr])
    d = tmp / f"{law}-{name}"
    d.mkdir()
    cg = ca.CodeGenerator("law.c", {"with_header": True})
    cg.add(f)
    cg.generate(str(d) + "/")
    (d / "driver.c").write_text(DRIVER)
    subprocess.run(["cc", "-O3", "-fno-math-errno", "-std=c99", f"-DLAW={f.name()}",
                    f"-I{d}", str(d / "driver.c"), str(d / "law.c"), "-lm", "-o", str(d / "x")],
                   check=True)
    return d / "x"


def harness_exes(laws, tmp: Path) -> dict:
    """The C harness (benchmarks/harness.py) of each law on its Panda scenario."""
    from benchmarks.harness import Harness
    from nsctrl import load_scenario

    h = Harness(tmp)
    return {law: h.executable(load_scenario(f"panda-{law.split('_')[1]}", controller=law.split("_")[0]),
                              f"harness-{law}") for law in laws}


def measure(laws, variants, rounds: int = 7, calls: int = 200000, harness: bool = False) -> dict:
    """{(law, variant): (median ns per call, max |tau - tau of the first variant|)} over
    ``rounds`` interleaved rounds (each the best of 20 chunks of ``calls`` / 20 calls); with
    ``harness`` also (law, "harness") and (law, "harness-median"): (the median over the rounds
    of the C harness's fastest chunk, controller_best_ns, or of its median chunk,
    controller_ns; NaN), run in the same rounds."""
    from benchmarks.harness import Harness

    gen = generator()
    exes = {}
    with tempfile.TemporaryDirectory(prefix="nsctrl-law-") as tmp:
        hexes = harness_exes(laws, Path(tmp)) if harness else {}
        hruns = {law: [] for law in hexes}
        for law in laws:
            data = Path(tmp) / f"{law}.txt"
            data.write_text("\n".join(f"{v.size} " + " ".join(repr(float(x)) for x in v)
                                      for v in inputs(law)) + "\n")
            for name in variants:
                exes[law, name] = (_compile(gen, law, name, Path(tmp)), data)
        runs = {k: [] for k in exes}
        for _ in range(rounds):
            for law in laws:  # each law's variants, then its harness
                for name in variants:
                    exe, data = exes[law, name]
                    out = subprocess.run([str(exe), str(calls), str(data)], capture_output=True,
                                         text=True, check=True).stdout.split()
                    runs[law, name].append((float(out[0]), np.array([float(v) for v in out[2:]])))
                if harness:
                    hruns[law].append(Harness.run(hexes[law], 20000, 1))
    res = {(law, name): (statistics.median(r[0] for r in rs),
                         float(np.max(np.abs(rs[0][1] - runs[law, variants[0]][0][1]))))
           for (law, name), rs in runs.items()}
    for law, rs in hruns.items():
        res[law, "harness"] = (statistics.median(r["controller_best_ns"] for r in rs), float("nan"))
        res[law, "harness-median"] = (statistics.median(r["controller_ns"] for r in rs), float("nan"))
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.law_variants")
    ap.add_argument("--law", nargs="*", default=["pid_pose", "nso_pose", "pid_position", "nso_position"])
    ap.add_argument("--variant", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--calls", type=int, default=200000)
    ap.add_argument("--harness", action="store_true",
                    help="also the suite's C harness of each law (controller_ns), same rounds")
    args = ap.parse_args(argv)
    res = measure(args.law, args.variant, args.rounds, args.calls, args.harness)
    print(f"ns per call, median over {args.rounds} interleaved rounds of the best of 20 chunks")
    for (law, name), (ns, diff) in res.items():
        note = {"harness": "(benchmarks/harness.c, fastest chunk)",
                "harness-median": "(benchmarks/harness.c, median chunk)"}
        print(f"{law:14s} {name:14s} {ns:9.1f} ns  " + note.get(name, f"max|tau - tau_ref| {diff:.3g}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
