"""Where the time goes: callgrind instruction counts of the generated functions (C harness
and the extension) and operation counts of the generated C."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.common import HERE, log
from benchmarks.harness import Harness

_LIBM = ("sin", "cos", "sincos", "sqrt", "fmin", "fmax", "tan", "atan2", "exp", "log", "pow")


def _is_libm(fn: str) -> bool:
    base = fn.split(".")[0].lstrip("_")
    for suffix in ("_fma", "_avx2", "_sse2", "_sse41", "_fma4"):
        base = base.replace(suffix, "")
    return base in _LIBM


_LINE = re.compile(r"^\s*([\d,]+)\s+\([\s\d.]+%\)\s+([*>])\s+(.*?)(?:\s+\(([\d,]+)x\))?\s+\[(.*)\]\s*$")


def annotated_callgrind(out: Path, args: list[str], what: str, cwd=None) -> str | None:
    """``valgrind --tool=callgrind`` of ``args`` into ``out``, then its ``callgrind_annotate
    --inclusive=yes --tree=calling`` text; None (and a log line) if valgrind failed."""
    res = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *args],
                         capture_output=True, text=True, timeout=600, cwd=cwd)
    if res.returncode:
        log(f"{what} failed: {res.stderr.strip()[-300:]}")
        return None
    return subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=calling", str(out)],
                          capture_output=True, text=True).stdout


def parse_callgrind(text: str) -> dict:
    """Inclusive Ir and callees (Ir, calls) per function from ``callgrind_annotate
    --inclusive=yes --tree=calling``."""
    funcs, cur = {}, None
    for line in text.splitlines():
        m = _LINE.match(line)
        if not m:
            continue
        ir, mark, name, calls = int(m[1].replace(",", "")), m[2], m[3], m[4]
        name = name.rsplit(":", 1)[-1]
        if mark == "*":
            cur = funcs.setdefault(name, {"ir": ir, "callees": {}})
        elif cur is not None:
            c = cur["callees"].setdefault(name, [0, 0])
            c[0] += ir
            c[1] += int(calls.replace(",", "")) if calls else 0
    return funcs


def op_counts(c_source: str, prefix: str) -> dict:
    """Static operation counts per exported generated function (inclusive of the generated
    functions it calls): mul, add (add/sub), div, neg, sin, cos, sqrt, minmax, select/compare.
    A conditional dispatch (``casadi_to_int`` of a selector, then one call per branch, as the
    RK4 step's choice between its rigid and its friction form) counts the branch it takes
    for a selector of 0 (the last call: the rigid arm's)."""
    bodies, exported = {}, {}
    for m in re.finditer(r"static int casadi_f(\d+)\(const casadi_real\*\* arg.*?\{\n(.*?)\n\}\n",
                         c_source, re.S):
        bodies[int(m[1])] = m[2].splitlines()
    for m in re.finditer(rf"CASADI_SYMBOL_EXPORT int {prefix}_(\w+)\(const casadi_real\*\* arg[^{{]*\{{\s*"
                         r"return casadi_f(\d+)\(", c_source):
        exported[m[1]] = int(m[2])
    memo: dict[int, dict] = {}

    def count(fid: int) -> dict:
        if fid in memo:
            return memo[fid]
        ops = dict.fromkeys(("mul", "add", "div", "neg", "sin", "cos", "sqrt", "minmax", "cmp"), 0)
        body = bodies.get(fid, [])
        if any("casadi_to_int" in line for line in body):
            branch = [int(m[1]) for line in body if (m := re.search(r"casadi_f(\d+)\(arg\+1", line))]
            memo[fid] = dict(count(branch[-1])) if branch else ops
            return memo[fid]
        for raw in body:
            line = raw.strip()
            mult = 1
            m = re.match(r"for \(i=0,[^;]*; i<(\d+); \+\+i\) (.*)$", line)
            if m:
                mult, line = int(m[1]), m[2]
            call = re.search(r"casadi_f(\d+)\(arg1", line)
            if call:
                for k, v in count(int(call[1])).items():
                    ops[k] += v * mult
                continue
            if "casadi_copy" in line or "casadi_clear" in line or line.startswith(("if (res[", "casadi_real",
                                                                                    "const", "return")):
                continue
            if "?" in line and "arg[" in line:  # an input load
                continue
            if "=" not in line:
                continue
            lhs, rhs = line.split("=", 1)
            rhs = re.sub(r"\(\*[a-z]+\+\+\)|\*[a-z]+\+\+", "X", rhs)          # *cs++ operands
            rhs = re.sub(r"\b\d+\.?\d*(?:e[-+]?\d+)?", "N", rhs)              # literals
            fn_counts = {k: len(re.findall(rf"\b{k}\(", rhs)) for k in ("sin", "cos", "sqrt")}
            for k, v in fn_counts.items():
                ops[k] += v * mult
            ops["mul"] += len(re.findall(r"casadi_sq\(", rhs)) * mult
            ops["minmax"] += len(re.findall(r"fm(?:in|ax)\(", rhs)) * mult
            ops["cmp"] += (rhs.count("?") + len(re.findall(r"[<>]=?|==|!=|!", rhs))) * mult
            ops["neg"] += len(re.findall(r"\(-[A-Za-z_X]", rhs)) * mult
            body = re.sub(r"\(-(?=[A-Za-z_X])", "(", rhs)
            ops["mul"] += body.count("*") * mult
            ops["div"] += body.count("/") * mult
            ops["add"] += (body.count("+") + body.count("-")) * mult
            if lhs.rstrip().endswith(("+", "-")):
                ops["add"] += mult
            elif lhs.rstrip().endswith("*"):
                ops["mul"] += mult
        memo[fid] = ops
        return ops

    return {name: count(fid) for name, fid in exported.items()}


def profile_generated(harness: Harness, scenarios: dict, timing: dict, periods: int) -> dict | None:
    """Callgrind instructions per call of the generated functions in the C harness."""
    if not (shutil.which("valgrind") and shutil.which("callgrind_annotate")):
        log("valgrind/callgrind_annotate not found: profile skipped (apt-get install valgrind)")
        return None
    from nsctrl import build

    out = {}
    for kind, sc in scenarios.items():
        exe = harness.executable(sc, f"profile-{kind}")
        cg = exe.parent / "callgrind.out"
        ann = annotated_callgrind(cg, [str(exe), str(periods), "1", "profile"], "callgrind")
        if ann is None:
            return None
        funcs = parse_callgrind(ann)
        total_calls: dict[str, int] = {}
        for f in funcs.values():
            for name, (_, n_calls) in f["callees"].items():
                total_calls[name] = total_calls.get(name, 0) + n_calls
        man = build.manifest(build.planar_id(sc.n))
        prefix = man["prefix"]
        source = (build.generated_dir() / f"{prefix}.c").read_text()
        ops = op_counts(source, prefix)
        calls = {f"{kind}_step": periods, "rk4": periods * sc.substeps, "fk": periods, "J": periods,
                 "R": periods, "h": periods, "qdd": periods}
        rows = {}
        for short, ncalls in calls.items():
            # the planar laws are <kind>_position_step in the generated C
            f = funcs.get(f"{prefix}_{short.replace('_step', '_position_step')}")
            if f is None:
                continue
            libm = sum(ir for name, (ir, _) in f["callees"].items() if _is_libm(name))
            # libm called from a (non-inlined) generated helper, e.g. the qdd clone under rk4:
            # its share of the helper's libm cost, by the calls that come from this function
            for name, (ir, n_from_here) in f["callees"].items():
                if not _is_libm(name) and name in funcs and total_calls.get(name):
                    helper_libm = sum(i for nm, (i, _) in funcs[name]["callees"].items() if _is_libm(nm))
                    libm += helper_libm * n_from_here / total_calls[name]
            o = ops.get(short, {})
            flops = sum(o.get(k, 0) for k in ("mul", "add", "div", "neg", "minmax"))
            rows[short] = {"calls": ncalls, "ir_per_call": f["ir"] / ncalls,
                           "libm_ir_per_call": libm / ncalls, "ops": o, "flops": flops,
                           "transcendental": o.get("sin", 0) + o.get("cos", 0)}
        out[kind] = rows
        t = timing.get(kind, {})
        rate, sincos = t.get("fp_ops_per_ns"), t.get("sincos_ns")
        for short, row in rows.items():
            if rate and sincos:
                pairs = row["transcendental"] / 2
                # each division is also counted at the rate (its throughput is lower: a floor)
                row["bound_ns"] = row["flops"] / rate + pairs * sincos
        measured = {f"{kind}_step": t.get("controller_ns"), "rk4": t.get("plant_ns"), "qdd": t.get("qdd_ns")}
        for short, ns in measured.items():
            if short in rows and ns:
                rows[short]["measured_ns"] = ns
    return out


# ---------------------------------------------------------------------------------------
# memory of a long run (subprocess)


def profile_extension(periods: int) -> dict | None:
    """Callgrind of nsctrl.simulate itself (the compiled extension, as Python loads it):
    instructions per period of its C loop and of the generated functions in it."""
    if not shutil.which("valgrind"):
        return None
    from nsctrl import build

    prefix = build.manifest(build.planar_id(4))["prefix"]
    with tempfile.TemporaryDirectory(prefix="nsctrl-bench-cg-") as tmp:
        out = Path(tmp) / "callgrind.out"
        code = ("import dataclasses; from nsctrl.spec import load_scenario; "
                "from nsctrl.simulation import simulate; "
                f"simulate(dataclasses.replace(load_scenario('paper'), duration={periods} * 1e-4), "
                "progress=False)")
        ann = annotated_callgrind(out, ["--toggle-collect=nsctrl_simulate", sys.executable, "-c", code],
                                  "callgrind of the extension", cwd=HERE.parent)
        if ann is None:
            return None
    funcs = parse_callgrind(ann)
    loop = funcs.get("nsctrl_simulate")
    if not loop:
        return None
    n = periods + 1  # instants 0..N (the last one evaluates the controller only)
    step, rk4 = funcs.get(f"{prefix}_pid_position_step", {}), funcs.get(f"{prefix}_rk4", {})
    helpers = {}  # CasADi's helper functions called (not inlined) from the generated code
    for f in (step, rk4, *(funcs.get(name, {}) for name in rk4.get("callees", {}))):
        for name, (ir, calls) in f.get("callees", {}).items():
            short = name.replace(prefix + "_", "")
            if short in ("sq", "fmin", "fmax", "copy", "clear", "dot"):
                h = helpers.setdefault(short, {"calls_per_period": 0.0, "ir_per_period": 0.0})
                h["calls_per_period"] += calls / periods
                h["ir_per_period"] += ir / periods
    return {"periods": periods, "loop_ir_per_period": loop["ir"] / n,
            "pid_step_ir_per_call": step.get("ir", 0) / n, "rk4_ir_per_call": rk4.get("ir", 0) / periods,
            "bookkeeping_ir_per_period": (loop["ir"] - step.get("ir", 0) - rk4.get("ir", 0)) / n,
            "helper_calls_per_period": helpers}


# ---------------------------------------------------------------------------------------
# (f) the Panda: model calls vs Pinocchio, RK4 in C vs MuJoCo, first use, derive, sizes
