"""Where the time goes: a callgrind profile of the generated functions (C harness) and, in a
full run, of nsctrl.simulate's extension (benchmarks/callgrind.py)."""

from __future__ import annotations

from benchmarks.callgrind import profile_extension, profile_generated
from benchmarks.common import CONTROLLERS, fmt, log, paper, table
from benchmarks.sections import planar

NAME = "profile"


def run(cfg: dict, ctx, R: dict) -> dict:
    if ctx.args.no_profile:
        return {"profile": None}
    if not R.get("c"):
        log("profile: needs the planar section's C harness timings; skipped")
        return {"profile": None}
    log("callgrind profile of the generated functions")
    out = {"profile": profile_generated(ctx.harness(), {k: paper(k) for k in CONTROLLERS}, R["c"],
                                        cfg["profile_periods"])}
    if not ctx.quick:
        log("callgrind of nsctrl.simulate (the extension's loop)")
        out["profile_extension"] = profile_extension(cfg["profile_periods"])
    return out


def report(R: dict) -> None:
    """Instruction counts per call, the arithmetic bound, the budget of the 100x target."""
    C, S, B = R.get("c"), R.get("simulate"), R.get("baseline")
    TARGETS = planar.TARGETS
    prof = R.get("profile")
    if prof:
        t = C["pid"]
        print(f"\nWhere the time goes: callgrind, instructions (Ir) per call of the generated functions "
              f"(C harness);\n  ops = scalar floating-point operations in the generated C (div included), "
              f"bound = ops / {t['fp_ops_per_ns']:.1f} ops/ns (this machine's peak scalar mul+add rate)\n"
              f"  + sin/cos pairs x {t['sincos_ns']:.1f} ns (libm sincos, measured)")
        rows = []
        for kind, fns in prof.items():
            for name, row in fns.items():
                if name.endswith("_step") and not name.startswith(kind):
                    continue
                if kind == "nso" and not name.endswith("_step"):
                    continue
                o = row["ops"]
                rows.append([name, fmt(row["ir_per_call"]), fmt(row["libm_ir_per_call"]), row["flops"],
                             o.get("div", 0), f"{o.get('sin', 0)}/{o.get('cos', 0)}", o.get("sqrt", 0),
                             fmt(row.get("bound_ns")), fmt(row.get("measured_ns"))])
        print(table(rows, ["function", "Ir/call", "of which libm", "ops", "div", "sin/cos", "sqrt",
                           "bound ns", "measured ns"]))
        pid = prof["pid"]
        if "pid_step" in pid and "rk4" in pid:
            per_period = pid["pid_step"]["ir_per_call"] + pid["rk4"]["ir_per_call"]
            ns_per_ir = C["pid"]["loop_ns"] / per_period
            budget_ns = B["pid"]["us"] * 1e3 / TARGETS["speedup_vs_numpy"]
            overhead = S["pid"]["e2e_us"] * 1e3 - C["pid"]["loop_ns"]
            print(f"  per period (pid): {per_period:,.0f} Ir in the generated code "
                  f"({100 * pid['rk4']['ir_per_call'] / per_period:.0f} % plant RK4 = 4 x qdd, "
                  f"{100 * pid['pid_step']['ir_per_call'] / per_period:.0f} % controller), "
                  f"{C['pid']['loop_ns']:.0f} ns in C ({1 / ns_per_ir:.1f} Ir/ns).")
            ext_loop = 1e3 * S["pid"]["loop_us"] - C["pid"]["loop_ns"]
            py = 1e3 * (S["pid"]["e2e_us"] - S["pid"]["loop_us"])
            print(f"  The 100x target needs <= {budget_ns:.0f} ns per period end to end; nsctrl adds "
                  f"{overhead:.0f} ns to the C harness ({ext_loop:.0f} ns in the extension's C loop, "
                  f"{py:.0f} ns in simulate's Python:\n  setup and the Result), so the generated code would have to cost <= "
                  f"{max(budget_ns - overhead, 0):.0f} ns = {max(budget_ns - overhead, 0) / ns_per_ir:,.0f} Ir "
                  f"per period (now {per_period:,.0f}).")
    ext = R.get("profile_extension")
    if ext and prof:
        pid = prof["pid"]
        h = ext["helper_calls_per_period"]
        hs = ", ".join(f"{k} {v['calls_per_period']:.0f} calls/{v['ir_per_period']:.0f} Ir" for k, v in h.items())
        print(f"  In the extension (nsctrl.simulate, -fPIC -shared): {ext['loop_ir_per_period']:,.0f} Ir per "
              f"period = pid_step {ext['pid_step_ir_per_call']:,.0f} + rk4 {ext['rk4_ir_per_call']:,.0f} + loop "
              f"bookkeeping {ext['bookkeeping_ir_per_period']:,.0f}\n  (C harness: "
              f"{pid['pid_step']['ir_per_call']:,.0f} + {pid['rk4']['ir_per_call']:,.0f}); the difference is "
              f"CasADi's helpers, not inlined under -fPIC: {hs or '-'}.")
