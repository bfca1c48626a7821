"""python -m benchmarks [--quick] [--out FILE.json] [--plot FILE.png] [--no-profile]

The benchmark suite of nsctrl (benchmarks/README.md says what each row means):

  (a) nsctrl's closed loop per period through ``nsctrl.simulate`` (paper scenario, pid and nso);
  (b) the same closed loop in plain NumPy with Pinocchio's ``aba`` as plant (benchmarks/baseline.py);
  (c) MuJoCo's ``rollout`` of the same arm, bare plant, RK4, same step (benchmarks/mujoco_arm.py);
  (d) the generated controller alone: in C (benchmarks/harness.c) and through ``Controller.step``,
      next to ``pinocchio.aba`` from Python;
  (e) model calls (R, g, J, forward dynamics) from Python next to Pinocchio's;
  (f) the Panda (URDF): each model call from Python next to Pinocchio's, its RK4 step in C
      (benchmarks/rk4_timing.c) next to MuJoCo's rollout of the same URDF, the operation counts of
      its generated functions, a new URDF's first ``Robot.from_urdf`` and a cached one (new
      processes), and ``python -m derive`` for every shipped robot;

then the issue's targets as ratios of the same run, the scaling with n = 2..7 (table and
plot), the time and peak memory of a 1,000,000-period run (in subprocesses), the
throughput of ``nsctrl.simulate_batch`` against single runs and of the study executors
against it (benchmarks/study.py), and a callgrind profile of
the generated functions (instruction counts per call, operation counts and the
arithmetic bound). Every figure is the median of repeated trials. Prints a table and
writes JSON (``--out``, default bench-results/bench.json).

``--quick``: a smoke run: fewer and shorter trials, 100,000 periods for the long run, the C
harness for n = 4 only, no first use or derive timing in (f). ``--panda-only``: (f) alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import math
import os
import platform
import re
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import study  # the study executors against simulate_batch

HERE = Path(__file__).resolve().parent
HARNESS_C = HERE / "harness.c"
HARNESS_CFLAGS = ("-O3", "-fno-math-errno", "-std=c99")  # nsctrl's extension flags, less -fPIC -shared
TARGETS = {  # the issue's targets
    "speedup_vs_numpy": 100.0,      # (a) at least 100x faster per period than (b)
    "ratio_vs_mujoco": 0.3,         # (a) at most 0.3x MuJoCo's bare plant step (c)
    "step_python_us": 3.0,          # Controller.step from Python
    "controller_c_ns": 300.0,       # the generated controller in C
    "orchestration": 0.5,           # Python-level orchestration over the pure-C time
}
CONTROLLERS = ("pid", "nso")


def log(msg: str) -> None:
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def med(xs) -> float:
    return float(statistics.median(xs))


# ---------------------------------------------------------------------------------------
# machine
# ---------------------------------------------------------------------------------------
def _version(module: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(module)
    except Exception:
        return None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _cc() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc"))[:1] or ["cc"]


def cpu_busy(seconds: float = 0.5) -> float | None:
    """Fraction of all cores busy (not idle) over ``seconds`` while this process sleeps:
    what other processes take from the benchmark (Linux /proc/stat; None elsewhere)."""
    def sample():
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
        return sum(fields[:8]), idle

    try:
        t0, i0 = sample()
        time.sleep(seconds)
        t1, i1 = sample()
    except (OSError, ValueError, IndexError):
        return None
    return 1.0 - (i1 - i0) / max(t1 - t0, 1)


def machine_info() -> dict:
    cc = _cc()
    try:
        cc_version = subprocess.run([*cc, "--version"], capture_output=True, text=True,
                                    timeout=30).stdout.splitlines()[0]
    except Exception:
        cc_version = None
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=HERE.parent, timeout=10).stdout.strip() or None
    except Exception:
        commit = None
    from nsctrl import build

    return {
        "cpu": _cpu_model(), "cores": os.cpu_count(), "machine": platform.machine(),
        "platform": platform.platform(), "python": platform.python_version(),
        "numpy": np.__version__, "casadi": _version("casadi"), "pin": _version("pin"),
        "mujoco": _version("mujoco"), "cc": cc_version,
        "harness_cflags": [*HARNESS_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))],
        "extension_cflags": [*build.BASE_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))],
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE"),
        "git_commit": commit,
        "loadavg_at_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "cpu_busy_at_start": cpu_busy(),
        "derive_sha256": build.manifest(build.planar_id(4))["derive_sha256"],
    }


# ---------------------------------------------------------------------------------------
# scenarios
# ---------------------------------------------------------------------------------------
def paper(controller: str = "pid", **changes):
    from nsctrl.spec import load_scenario

    sc = load_scenario("paper", controller=controller)
    return dataclasses.replace(sc, **changes) if changes else sc


def arm_scenario(n: int, duration: float):
    """The paper scenario for an n-link arm: n = 4 is the paper's; otherwise the same reach
    (sum of lengths) in n equal links, masses interpolated from Table 1's, I = m l^2 / 12,
    q(0) = (pi/3, -pi/6, pi/6, ...), the null-space PID on the first and the last joint
    (damping only for n = 2, which has no null space), g_dis lowered if the joint
    observer's sampling margin at q(0) would exceed 0.5 (stable below 2; the margin
    grows along the run, and 1 is not enough for n = 6)."""
    from nsctrl.spec import NullCommand, PIDGains, robot_from_dict
    from nsctrl.model import Robot
    from nsctrl.controller import nominal_inertia
    from nsctrl.dob import dob_margin

    base = paper("pid", duration=duration)
    if n == 4:
        return base
    spec0 = base.robot
    total = float(sum(spec0.lengths))
    lengths = [total / n] * n
    masses = list(np.interp(np.linspace(0, 1, n), np.linspace(0, 1, 4), spec0.masses))
    inertias = [m * l * l / 12 for m, l in zip(masses, lengths)]
    spec = robot_from_dict({"name": f"planar-{n}", "lengths": lengths, "masses": masses,
                            "inertias": inertias, "gravity": spec0.gravity}, file=f"<bench n={n}>")
    q0 = tuple([math.pi / 3] + [(-1) ** i * math.pi / 6 for i in range(1, n)])
    q_fin = list(q0)
    q_fin[0] = math.pi / 8
    q_fin[-1] = math.pi / 12
    on = [1.0 if (n > 2 and i in (0, n - 1)) else 0.0 for i in range(n)]
    gains = PIDGains(K_P=tuple(1000.0 * v for v in on), K_I=tuple(2500.0 * v for v in on),
                     K_D=(60.0,) * n)
    sc = dataclasses.replace(base, name=f"paper-n{n}", path=None, robot=spec, q0=q0, dq0=(0.0,) * n,
                             null=NullCommand(q_cmd=tuple(q_fin), blend_time=base.null.blend_time),
                             controllers=(("pid", gains),), controller="pid")
    robot = Robot(spec)
    margin = dob_margin(robot, nominal_inertia(sc, robot), sc.Ts, sc.dob.g_dis, q0).margin
    if margin > 0.5:
        sc = dataclasses.replace(sc, dob=dataclasses.replace(sc.dob, g_dis=sc.dob.g_dis * 0.5 / margin))
    return sc


# ---------------------------------------------------------------------------------------
# (a) nsctrl.simulate
# ---------------------------------------------------------------------------------------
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
# (d), (e) calls from Python
# ---------------------------------------------------------------------------------------
def time_calls(f, inputs, calls: int, trials: int, setup=None) -> float:
    """Median seconds per call of f(*args), args cycling through ``inputs``; includes the
    Python loop (~30 ns a call), as a caller pays it."""
    seq = [inputs[i % len(inputs)] for i in range(calls)]
    out = []
    for _ in range(trials):
        if setup:
            setup()
        t0 = time.perf_counter()
        for a in seq:
            f(*a)
        out.append((time.perf_counter() - t0) / calls)
    return med(out)


def trajectory_states(sc, k: int = 1000):
    """(q, dq, tau) at k instants of the scenario's run (the states a loop sees)."""
    from nsctrl.simulation import simulate

    r = simulate(dataclasses.replace(sc, duration=min(sc.duration, 2.0)), progress=False)
    idx = np.linspace(0, len(r.t) - 1, k).astype(int)
    return [(np.ascontiguousarray(r.q[i]), np.ascontiguousarray(r.dq[i]),
             np.ascontiguousarray(r.tau[i])) for i in idx]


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
    qdqt = [(q, dq, tau) for q, dq, tau in states]
    pairs = {
        "R": (robot.R, qs, lambda q: pin.crba(model, data, q), qs, "crba"),
        "g": (robot.g, qs, lambda q: pin.computeGeneralizedGravity(model, data, q), qs,
              "computeGeneralizedGravity"),
        "J": (robot.J, qs, lambda q: pin.computeFrameJacobian(model, data, q, tip, lwa), qs,
              "computeFrameJacobian (tip, LOCAL_WORLD_ALIGNED)"),
        "forward_dynamics": (robot.forward_dynamics, qdqt,
                             lambda q, dq, tau: pin.aba(model, data, q, dq, tau), qdqt, "aba"),
    }
    for name, (f, fin, g, gin, pname) in pairs.items():
        out[f"model_{name}_us"] = 1e6 * time_calls(f, fin, calls, trials)
        out[f"pin_{name}_us"] = 1e6 * time_calls(g, gin, calls, trials)
        out[f"pin_{name}_name"] = pname
    # pinocchio.aba called directly (no lambda), as the baseline's plant does
    out["pin_aba_us"] = 1e6 * time_calls(pin.aba, [(model, data, q, dq, tau) for q, dq, tau in states],
                                         calls, trials)
    return out


# ---------------------------------------------------------------------------------------
# the C harness
# ---------------------------------------------------------------------------------------
class Harness:
    """Compiles benchmarks/harness.c against the generated code in a temporary directory."""

    def __init__(self, workdir: Path):
        from nsctrl import build

        self.build = build
        self.dir = workdir
        self.objects: dict[str, Path] = {}
        self.flags = [*HARNESS_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", ""))]

    def precompile(self, models) -> None:
        """Compile nsctrl_<id>.c of each model id (an int n: the planar arm) to an object, two
        at a time."""
        models = [self.build.planar_id(m) if isinstance(m, int) else m for m in models]
        jobs, todo = [], [m for m in models if m not in self.objects]
        while todo or jobs:
            while todo and len(jobs) < max(2, os.cpu_count() or 1):
                n = todo.pop(0)
                obj = self.dir / f"nsctrl_{n}.o"
                cmd = [*_cc(), *self.flags, "-c", str(self.build.model_dir(n) / f"nsctrl_{n}.c"), "-o", str(obj)]
                jobs.append((n, obj, cmd, subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)))
            n, obj, cmd, p = jobs.pop(0)
            err = p.communicate()[1]
            if p.returncode:
                raise RuntimeError(f"compiling the harness object failed: {shlex.join(cmd)}\n{err}")
            self.objects[n] = obj

    def executable(self, sc, tag: str) -> Path:
        from nsctrl.export import c_header

        from nsctrl.model import model_id_of

        mid = model_id_of(sc.robot)
        self.precompile([mid])
        sub = self.dir / tag
        sub.mkdir(exist_ok=True)
        (sub / "scenario.h").write_text(c_header(sc, "python -m benchmarks"))
        prefix = self.build.manifest(mid)["prefix"]
        fns = {"FK": "fk", "J": "J", "R": "R", "H": "h", "QDD": "qdd"}
        exe = sub / "harness"
        cmd = [*_cc(), *self.flags, f"-I{sub}", f"-I{self.build.model_dir(mid)}",
               '-DNSCTRL_SCENARIO="scenario.h"',
               *(f"-DNSCTRL_{k}={prefix}_{v}" for k, v in fns.items()),
               str(HARNESS_C), str(self.objects[mid]), "-lm", "-o", str(exe)]
        res = subprocess.run(cmd, capture_output=True, text=True)
        if res.returncode:
            raise RuntimeError(f"compiling the harness failed: {shlex.join(cmd)}\n{res.stderr}")
        return exe

    @staticmethod
    def run(exe: Path, periods: int, repeats: int) -> dict:
        res = subprocess.run([str(exe), str(periods), str(repeats)], capture_output=True, text=True,
                             timeout=600)
        if res.returncode:
            raise RuntimeError(f"{exe} failed: {res.stderr.strip()}")
        out = {}
        for line in res.stdout.splitlines():
            key, value = line.split()
            out[key] = float(value)
        return out


# ---------------------------------------------------------------------------------------
# callgrind profile and operation counts of the generated functions
# ---------------------------------------------------------------------------------------
_LIBM = ("sin", "cos", "sincos", "sqrt", "fmin", "fmax", "tan", "atan2", "exp", "log", "pow")


def _is_libm(fn: str) -> bool:
    base = fn.split(".")[0].lstrip("_")
    for suffix in ("_fma", "_avx2", "_sse2", "_sse41", "_fma4"):
        base = base.replace(suffix, "")
    return base in _LIBM


_LINE = re.compile(r"^\s*([\d,]+)\s+\([\s\d.]+%\)\s+([*>])\s+(.*?)(?:\s+\(([\d,]+)x\))?\s+\[(.*)\]\s*$")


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
    functions it calls): mul, add (add/sub), div, neg, sin, cos, sqrt, minmax, select/compare."""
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
        for raw in bodies.get(fid, []):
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
        res = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", str(exe),
                              str(periods), "1", "profile"], capture_output=True, text=True, timeout=600)
        if res.returncode:
            log(f"callgrind failed: {res.stderr.strip()[-300:]}")
            return None
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=calling", str(cg)],
                             capture_output=True, text=True).stdout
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
# ---------------------------------------------------------------------------------------
def peak_rss() -> tuple[int, str]:
    """This process's peak resident set size in bytes, and where it was read.

    Linux: VmHWM of /proc/self/status, the high-water mark of this process's own memory.
    Not ru_maxrss: on Linux that is carried over from the parent across fork and exec (it
    starts at the forking process's RSS, here the suite's, hundreds of MiB), so a child's
    ru_maxrss cannot show a growth smaller than that. Elsewhere ru_maxrss (KiB on Linux,
    bytes on macOS)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024, "VmHWM"
    except OSError:
        pass
    scale = 1 if sys.platform == "darwin" else 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale, "ru_maxrss"


def memory_child(periods: int, every: int) -> None:
    """In a fresh process: peak RSS before and after a run of ``periods`` periods."""
    from nsctrl.simulation import simulate

    sc = paper("pid")
    sc = dataclasses.replace(sc, duration=periods * sc.Ts, record_every=every)
    simulate(dataclasses.replace(sc, duration=0.01, record_every=1), progress=False)  # load, warm
    gc.collect()
    base, source = peak_rss()
    t0 = time.perf_counter()
    r = simulate(sc, progress=False)
    wall = time.perf_counter() - t0
    peak, _ = peak_rss()
    roots = {}
    for name in (*r.SIGNALS, "state", "points"):
        a = getattr(r, name)
        while isinstance(a.base, np.ndarray):
            a = a.base
        roots[id(a)] = a.nbytes
    # the rec arrays of simulate (t, q, dq, tau, s, y) are the bases of the views above
    print(json.dumps({"periods": periods, "record_every": every, "samples": len(r.t), "wall_s": wall,
                      "loop_s": r.wall_time, "base_rss": base, "peak_rss": peak, "rss_source": source,
                      "recorded_bytes": int(sum(roots.values()))}))


def bench_memory(cases) -> list[dict]:
    out = []
    for periods, every in cases:
        res = subprocess.run([sys.executable, "-m", "benchmarks", "--memory-child", str(periods), str(every)],
                             capture_output=True, text=True, cwd=HERE.parent, timeout=600)
        if res.returncode:
            raise RuntimeError(f"memory run failed: {res.stderr.strip()[-500:]}")
        d = json.loads(res.stdout.strip().splitlines()[-1])
        d["growth_bytes"] = d["peak_rss"] - d["base_rss"]
        d["unexplained_bytes"] = d["growth_bytes"] - d["recorded_bytes"]
        out.append(d)
    return out


# ---------------------------------------------------------------------------------------
# batch
# ---------------------------------------------------------------------------------------
def bench_batch(count: int, duration: float, trials: int) -> dict:
    """Single runs one after the other vs simulate_batch, alternating, ``trials`` times each."""
    from nsctrl.batch import simulate_batch
    from nsctrl.simulation import simulate

    scenarios = []
    for i in range(count):  # a gain sweep: work-space K_P x (1 .. 1.35), K_D x sqrt of it, both controllers
        kind = CONTROLLERS[i % 2]
        sc = paper(kind, duration=duration)
        k = 1.0 + 0.05 * (i // 2)
        work = dataclasses.replace(sc.work, K_P=tuple(k * v for v in sc.work.K_P),
                                   K_D=tuple(math.sqrt(k) * v for v in sc.work.K_D))
        scenarios.append(dataclasses.replace(sc, work=work))
    periods = sum(sc.n_periods for sc in scenarios)
    simulate(dataclasses.replace(scenarios[0], duration=0.01), progress=False)
    t_single, t_batch, same, loop_single, loop_batch = [], [], True, [], []
    for trial in range(trials):
        t0 = time.perf_counter()
        singles = [simulate(sc, progress=False) for sc in scenarios]
        t_single.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        batch = simulate_batch(scenarios, progress=trial == trials - 1)
        t_batch.append(time.perf_counter() - t0)
        # the C loop's own time per period, in this process and in the workers
        loop_single += [r.wall_time / sc.n_periods for r, sc in zip(singles, scenarios)]
        loop_batch += [r.wall_time / sc.n_periods for r, sc in zip(batch, scenarios)]
        same &= all(np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau) and
                    np.array_equal(a.state, b.state) for a, b in zip(singles, batch))
        del singles, batch
    ts, tb = med(t_single), med(t_batch)
    return {"scenarios": count, "periods": periods, "workers": min(os.cpu_count() or 1, count),
            "trials": trials, "single_s": ts, "batch_s": tb, "single_trials_s": t_single,
            "batch_trials_s": t_batch, "single_periods_per_s": periods / ts,
            "batch_periods_per_s": periods / tb, "speedup": ts / tb, "bitwise_equal": bool(same),
            "loop_us_per_period_single": 1e6 * med(loop_single),
            "loop_us_per_period_in_workers": 1e6 * med(loop_batch)}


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
        res = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                              "--toggle-collect=mod_simulate", sys.executable, "-c", code],
                             capture_output=True, text=True, timeout=600, cwd=HERE.parent)
        if res.returncode:
            log(f"callgrind of the extension failed: {res.stderr.strip()[-300:]}")
            return None
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--tree=calling", str(out)],
                             capture_output=True, text=True).stdout
    funcs = parse_callgrind(ann)
    loop = funcs.get("mod_simulate")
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
# ---------------------------------------------------------------------------------------
REPO = HERE.parent
RK4_C = HERE / "rk4_timing.c"
PANDA_Q0 = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)  # "ready" pose
PANDA_CALLS = ("R", "g", "h", "J", "fk", "pose", "forward_dynamics")
PANDA_SIZES = ("R", "h", "qdd", "rk4", "S", "J")
PANDA_TARGETS = {  # the issue's targets for URDF arms
    "call_vs_pinocchio": 1.0,     # each Panda model call from Python no slower than Pinocchio's
    "rk4_vs_mujoco": 0.2,         # the Panda's RK4 step in C <= 0.2 x MuJoCo's RK4 step
    "first_from_urdf_s": 60.0,    # a new URDF's first from_urdf (derive + generate + compile)
    "cached_from_urdf_s": 0.1,    # a cached one, in a new process
    "derive_all_s": 120.0,        # python -m derive for every shipped robot
    # the chapter's controllers on the Panda (panda-pose, panda-position; pid and nso)
    "loop_vs_mujoco": 0.3,        # a closed-loop period of nsctrl.simulate <= 0.3 x MuJoCo's step
    "baseline_over_loop": 1 / 25,  # >= 25 x faster than NumPy + Pinocchio (as loop / baseline <= 1/25)
    "controller_c_us": 1.0,       # the generated controller alone in C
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


def bench_rk4_c(robot, workdir: Path, steps: int, repeats: int, dt: float = 1e-4) -> dict:
    """The generated RK4 step (and forward dynamics) of a robot timed in C (rk4_timing.c):
    ``steps`` steps of dt from (PANDA_Q0, 0), zero torque, ``repeats`` times."""
    from nsctrl import build

    man = robot.manifest
    prefix, fns = man["prefix"], man["functions"]
    c_name = {"q": "q", "dq": "dq", "tau": "tau", "dt": "&dt", "p": "p"}
    arg = {f: "{" + ", ".join(c_name[name] for name, _ in fns[f]["inputs"]) + "}" for f in ("rk4", "qdd")}
    assert [name for name, _ in fns["rk4"]["outputs"]] == ["q_next", "dq_next"]
    nums = lambda v: ", ".join(repr(float(x)) for x in v)  # noqa: E731
    (workdir / "inputs.h").write_text(
        f"/* written by python -m benchmarks for {prefix} */\n"
        f'#define NSCTRL_GENERATED_H "{prefix}.h"\n#define NSCTRL_N {robot.n}\n#define NSCTRL_DT {dt!r}\n'
        f"#define NSCTRL_RK4 {prefix}_rk4\n#define NSCTRL_RK4_WORK {prefix}_rk4_work\n"
        f"#define NSCTRL_QDD {prefix}_qdd\n#define NSCTRL_QDD_WORK {prefix}_qdd_work\n"
        f"#define NSCTRL_RK4_ARG {arg['rk4']}\n#define NSCTRL_QDD_ARG {arg['qdd']}\n"
        f"static const double nsctrl_p[{len(robot.p)}] = {{{nums(robot.p)}}};\n"
        f"static const double nsctrl_q0[{robot.n}] = {{{nums(PANDA_Q0)}}};\n")
    gen = build.model_dir(robot.model_id)
    exe = workdir / "rk4_timing"
    cmd = [*_cc(), *HARNESS_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", "")), f"-I{workdir}",
           f"-I{gen}", '-DNSCTRL_INPUTS="inputs.h"', str(RK4_C), str(gen / f"{prefix}.c"), "-lm", "-o", str(exe)]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(f"compiling the RK4 timing loop failed: {shlex.join(cmd)}\n{res.stderr}")
    compile_s = time.perf_counter() - t0
    out = Harness.run(exe, steps, repeats)
    out.update(compile_s=compile_s, dt=dt, q0=list(PANDA_Q0))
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


_FIRST_USE_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import nsctrl
if sys.argv[3] == "imported":  # the modules from_urdf imports on first use, imported first
    import nsctrl.spec.urdf, nsctrl.model
t1 = time.perf_counter()
robot = nsctrl.Robot.from_urdf(sys.argv[1], tip=sys.argv[2])
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "from_urdf_s": t2 - t1, "model_id": robot.model_id}))
"""
_STEP = re.compile(r"^nsctrl: .*?: (?:\d+ )?([A-Za-z][A-Za-z ]*?) in ([0-9.]+) s")


def _from_urdf_in_child(path: Path, tip: str, cache: Path, imported: bool = False) -> dict:
    """``nsctrl.Robot.from_urdf`` in a new process (``imported``: its modules imported before
    the clock starts; otherwise their first import, numpy included, is part of the call)."""
    env = {**os.environ, "NSCTRL_CACHE_DIR": str(cache)}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", _FIRST_USE_CHILD, str(path), tip,
                          "imported" if imported else "lazy"], capture_output=True,
                         text=True, env=env, cwd=REPO, timeout=900)
    wall = time.perf_counter() - t0
    if res.returncode:
        raise RuntimeError(f"from_urdf({path}) failed: {res.stderr.strip()[-800:]}")
    d = json.loads(res.stdout.strip().splitlines()[-1])
    steps = {}
    for line in res.stderr.splitlines():
        m = _STEP.match(line)
        if m:
            steps[m[1]] = float(m[2])
    d.update(process_wall_s=wall, steps=steps, progress_lines=sum(ln.startswith("nsctrl:")
                                                                    for ln in res.stderr.splitlines()))
    return d


def bench_first_use(workdir: Path, cached_trials: int = 3) -> list[dict]:
    """``Robot.from_urdf`` in a new process with an empty cache (each case its own), then
    again in new processes with that cache, ``cached_trials`` times each way: the call
    right after ``import nsctrl`` (the modules it imports on first use, numpy, the URDF
    parser and nsctrl's, are part of it) and the call alone (those modules imported
    first). The progress lines' step times of the first use are kept.

    Cases: a fresh seeded random 7-joint chain (tests/urdf_gen.py), the shipped Panda (its
    generated C is package data: only compiled) and the Panda with another flange offset
    (a new kinematic structure: derived, generated and compiled)."""
    if str(REPO / "tests") not in sys.path:
        sys.path.insert(0, str(REPO / "tests"))
    from urdf_gen import random_chain_urdf

    panda = REPO / "nsctrl" / "robots" / "panda.urdf"
    text = panda.read_text()
    flange = '<origin rpy="0 0 0" xyz="0 0 0.107"/>'
    assert text.count(flange) == 1
    variant, rand = workdir / "panda_flange_0.2.urdf", workdir / "random7.urdf"
    variant.write_text(text.replace(flange, '<origin rpy="0 0 0" xyz="0 0 0.2"/>'))
    rand.write_text(random_chain_urdf(np.random.default_rng(7007), 7))
    cases = [("random 7-joint chain (seed 7007)", rand, "tip"), ("Panda (shipped)", panda, "panda_link8"),
             ("Panda, flange at 0.2 m (new)", variant, "panda_link8")]
    out = []
    for label, path, tip in cases:
        cache = Path(tempfile.mkdtemp(prefix="cache-", dir=workdir))
        log(f"first use: {label}, empty cache")
        first = _from_urdf_in_child(path, tip, cache)
        lazy = [_from_urdf_in_child(path, tip, cache) for _ in range(cached_trials)]
        alone = [_from_urdf_in_child(path, tip, cache, imported=True) for _ in range(cached_trials)]
        out.append({"case": label, "urdf": path.name, "model_id": first["model_id"],
                    "derived": "generated" in first["steps"], "first": first,
                    "first_from_urdf_s": first["from_urdf_s"],
                    "cached_from_urdf_s": med([c["from_urdf_s"] for c in alone]),
                    "cached_trials_s": [c["from_urdf_s"] for c in alone],
                    "cached_with_imports_s": med([c["from_urdf_s"] for c in lazy]),
                    "cached_with_imports_trials_s": [c["from_urdf_s"] for c in lazy],
                    "cached_progress_lines": max(c["progress_lines"] for c in lazy + alone)})
    return out


_DERIVED = re.compile(r"^(\S+) -> (\S+): (.*); ([0-9.]+) s in all$")


def bench_derive(robots=None) -> dict:
    """Wall time of ``python -m derive`` (PYTHONHASHSEED=0, as ``make derive``) into a
    temporary directory, and each robot's step times from its output."""
    with tempfile.TemporaryDirectory(prefix="nsctrl-derive-") as tmp:
        cmd = [sys.executable, "-m", "derive", "--out", tmp, *(["--robot", *robots] if robots else [])]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=1800,
                             env={**os.environ, "PYTHONHASHSEED": "0"})
        wall = time.perf_counter() - t0
    if res.returncode:
        raise RuntimeError(f"python -m derive failed: {res.stderr.strip()[-800:]}")
    per = {}
    for line in res.stdout.splitlines():
        m = _DERIVED.match(line)
        if m:
            steps = {}
            for part in m[3].split("; "):
                sm = re.match(r"(?:\d+ )?(.*?) in ([0-9.]+) s", part)
                if sm:
                    steps[sm[1]] = float(sm[2])
            per[m[1]] = {"model_id": m[2], "total_s": float(m[4]), "steps": steps}
    generic = re.search(r"^generic: .*\(([0-9.]+) s\)$", res.stdout, re.M)
    return {"robots": robots or "all shipped", "wall_s": wall, "per_robot": per,
            "generic_proofs_s": float(generic[1]) if generic else None, "jobs": 2}


def bench_panda_control(harness, trials: int, baseline_periods: int, calls: int) -> dict:
    """The chapter's controllers on the Panda, per period: nsctrl.simulate end to end, the
    C harness (controller alone, closed loop), the NumPy + Pinocchio loop of the same law
    (benchmarks/baseline_spatial.py) and Controller.step from Python."""
    from benchmarks.baseline_spatial import SpatialBaselineLoop
    from nsctrl import Controller, load_scenario, simulate

    out = {}
    for name in PANDA_SCENARIOS:
        for kind in CONTROLLERS:
            sc = load_scenario(name, controller=kind)
            simulate(sc)  # warm
            walls = [simulate(sc).wall_time for _ in range(trials)]
            c = Harness.run(harness.executable(sc, f"{name}-{kind}"), 20000, 3)
            base = [SpatialBaselineLoop(sc).run(baseline_periods)["wall_time"] for _ in range(trials)]
            ctrl = Controller(sc)
            q, dq = np.array(sc.q0), np.zeros(sc.n)
            step = time_calls(ctrl.step, [(q, dq)] * 100, calls, trials)
            out[f"{name}/{kind}"] = {
                "periods": sc.n_periods, "simulate_us": 1e6 * med(walls) / sc.n_periods,
                "c_loop_us": c["loop_ns"] / 1e3, "c_controller_us": c["controller_ns"] / 1e3,
                "c_plant_us": c["plant_ns"] / 1e3, "baseline_us": 1e6 * med(base) / baseline_periods,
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


def bench_panda(cfg: dict, quick: bool) -> dict:
    from nsctrl.model import Robot

    P = {}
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
                                           2000 if quick else 10000, cfg["python_calls"])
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
    return P


# ---------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------
def fmt(x, unit="", digits=3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    if abs(x) >= 100:
        s = f"{x:,.0f}"
    elif abs(x) >= 10:
        s = f"{x:.1f}"
    else:
        s = f"{x:.{digits}g}" if abs(x) < 1 else f"{x:.2f}"
    return s + unit


def table(rows, header=None) -> str:
    rows = [header] + rows if header else rows
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for j, r in enumerate(rows):
        cells = [str(c).ljust(widths[i]) if i == 0 else str(c).rjust(widths[i]) for i, c in enumerate(r)]
        lines.append("  " + "  ".join(cells))
        if header and j == 0:
            lines.append("  " + "  ".join("-" * w for w in widths))
    return "\n".join(lines)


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fast smoke run (~1 min)")
    ap.add_argument("--out", type=Path, default=Path("bench-results/bench.json"), help="JSON output")
    ap.add_argument("--plot", type=Path, default=Path("bench-results/scaling.png"), help="scaling plot")
    ap.add_argument("--no-profile", action="store_true", help="skip the callgrind profile")
    ap.add_argument("--panda-only", action="store_true", help="only (f), the Panda (URDF) section")
    ap.add_argument("--memory-child", nargs=2, type=int, metavar=("PERIODS", "EVERY"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.memory_child:
        memory_child(*args.memory_child)
        return 0

    T0 = time.perf_counter()
    quick = args.quick
    cfg = {
        "mode": "quick" if quick else "full",
        "simulate_duration_s": 1.0 if quick else 10.0, "simulate_trials": 3 if quick else 7,
        "baseline_periods": 500 if quick else 3000, "baseline_trials": 3 if quick else 5,
        "mujoco_steps": 5000 if quick else 20000, "mujoco_trials": 3 if quick else 7,
        "harness_periods": 20000 if quick else 100000, "harness_repeats": 2 if quick else 3,
        "python_calls": 5000 if quick else 20000, "python_trials": 3 if quick else 5,
        "scaling_duration_s": 0.2 if quick else 1.0, "scaling_trials": 2 if quick else 3,
        "scaling_harness": "n=4 only" if quick else "n=2..7",
        "long_run_periods": 100_000 if quick else 1_000_000,
        "batch_scenarios": 4 if quick else 16, "batch_duration_s": 1.0 if quick else 10.0,
        "batch_trials": 1 if quick else 3,
        "study_runs": 240 if quick else 2000, "study_duration_s": 0.5 if quick else 1.0,
        "study_trials": 1 if quick else 3,
        "profile_periods": 2000 if quick else 5000,
    }
    log(f"{cfg['mode']} run; machine info")
    R = {"machine": machine_info(), "config": cfg}
    if args.panda_only:
        R["panda"] = bench_panda(cfg, quick)
        R["elapsed_s"] = time.perf_counter() - T0
        report_panda(R["panda"])
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(R, indent=1, default=float) + "\n")
        print(f"\nJSON: {args.out}   ({R['elapsed_s']:.0f} s)")
        return 0

    # (a) nsctrl.simulate
    R["simulate"] = {}
    for kind in CONTROLLERS:
        log(f"(a) nsctrl.simulate paper/{kind}")
        R["simulate"][kind] = bench_simulate(paper(kind, duration=cfg["simulate_duration_s"]),
                                             cfg["simulate_trials"])
    # (b) NumPy + Pinocchio
    R["baseline"] = {}
    for kind in CONTROLLERS:
        log(f"(b) NumPy + Pinocchio baseline paper/{kind}")
        R["baseline"][kind] = bench_baseline(paper(kind), cfg["baseline_periods"], cfg["baseline_trials"])
    # (c) MuJoCo
    log("(c) MuJoCo rollout")
    R["mujoco"] = bench_mujoco(paper(), cfg["mujoco_steps"], cfg["mujoco_trials"])
    # (d), (e) from Python
    log("(d), (e) calls from Python")
    R["python"] = bench_python_calls(cfg["python_calls"], cfg["python_trials"])

    # C harness: paper pid/nso, and n = 2..7 for the scaling
    work = Path(tempfile.mkdtemp(prefix="nsctrl-bench-"))
    try:
        harness = Harness(work)
        sizes = [4] if quick else list(range(2, 8))
        log(f"compiling the C harness ({', '.join(f'n={n}' for n in sizes)}) in {work}")
        harness.precompile(sizes)
        R["c"] = {}
        for kind in CONTROLLERS:
            log(f"(d) C harness paper/{kind}")
            exe = harness.executable(paper(kind), f"paper-{kind}")
            R["c"][kind] = Harness.run(exe, cfg["harness_periods"], cfg["harness_repeats"])

        # scaling
        R["scaling"] = []
        for n in range(2, 8):
            log(f"scaling n={n}")
            sc = arm_scenario(n, cfg["scaling_duration_s"])
            s = bench_simulate(sc, cfg["scaling_trials"])
            row = {"n": n, "g_dis": sc.dob.g_dis, "simulate_loop_ns": 1e3 * s["loop_us"],
                   "simulate_e2e_ns": 1e3 * s["e2e_us"]}
            if n in sizes:
                c = R["c"]["pid"] if n == 4 else Harness.run(harness.executable(sc, f"n{n}"), 20000, 2)
                row.update(c_loop_ns=c["loop_ns"], c_controller_ns=c["controller_ns"],
                           c_plant_ns=c["plant_ns"], c_qdd_ns=c["qdd_ns"])
            R["scaling"].append(row)
        refs = [("(b) NumPy+Pinocchio / 100: the 100x target (n = 4)", 1e3 * R["baseline"]["pid"]["us"] / 100,
                 "k*")]
        if R["mujoco"]:
            refs.append(("(c) MuJoCo bare plant step (n = 4)", 1e3 * R["mujoco"]["us"], "kP"))
        plot_scaling(R["scaling"], args.plot, refs)

        # profile
        R["profile"] = None
        if not args.no_profile:
            log("callgrind profile of the generated functions")
            R["profile"] = profile_generated(harness, {k: paper(k) for k in CONTROLLERS}, R["c"],
                                             cfg["profile_periods"])
            if not quick:
                log("callgrind of nsctrl.simulate (the extension's loop)")
                R["profile_extension"] = profile_extension(cfg["profile_periods"])
    finally:
        shutil.rmtree(work, ignore_errors=True)

    # long run, memory
    N = cfg["long_run_periods"]
    cases = [(N, 1000), (N // 10, 1000), (N, 1)]
    log(f"long runs in subprocesses: {', '.join(f'{p:,} periods/record_every={e}' for p, e in cases)}")
    R["memory"] = bench_memory(cases)

    # batch
    log(f"batch: {cfg['batch_scenarios']} scenarios x {cfg['batch_duration_s']:g} s")
    R["batch"] = bench_batch(cfg["batch_scenarios"], cfg["batch_duration_s"], cfg["batch_trials"])

    # studies: the local executor and a Dask LocalCluster against simulate_batch (benchmarks/study.py)
    log(f"study: {cfg['study_runs']} runs x {cfg['study_duration_s']:g} s, simulate_batch / local / Dask")
    R["study"] = study.bench_study(cfg["study_runs"], cfg["study_duration_s"], cfg["study_trials"])

    # (f) the Panda
    R["panda"] = bench_panda(cfg, quick)

    # ratios and targets
    ratios, targets = {}, []
    for kind in CONTROLLERS:
        a, b, c = R["simulate"][kind], R["baseline"][kind], R["c"][kind]
        ratios[kind] = {
            "speedup_vs_numpy": b["us"] / a["e2e_us"],
            "speedup_vs_numpy_loop_only": b["us"] / a["loop_us"],
            "ratio_vs_mujoco": a["e2e_us"] / R["mujoco"]["us"] if R["mujoco"] else None,
            "ratio_vs_mujoco_loop_only": a["loop_us"] / R["mujoco"]["us"] if R["mujoco"] else None,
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
    R["ratios"], R["targets"] = ratios, targets
    R["elapsed_s"] = time.perf_counter() - T0
    R["machine"]["loadavg_at_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    R["machine"]["cpu_busy_at_end"] = cpu_busy()

    report(R, args)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(R, indent=1, default=float) + "\n")
    print(f"\nJSON: {args.out}   scaling plot: {args.plot}   ({R['elapsed_s']:.0f} s)")
    return 0


def report_panda(P: dict) -> None:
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
              "panda-position: 3-D)")
        rows = [[case, fmt(r["simulate_us"], " us"), fmt(r["c_loop_us"], " us"), fmt(r["c_controller_us"], " us"),
                 fmt(r["baseline_us"], " us"), fmt(r["baseline_us"] / r["simulate_us"], "x"),
                 fmt(r["simulate_us"] / mj["us"] if mj else None, "x"), fmt(r["controller_step_us"], " us")]
                for case, r in P["control"].items()]
        print(table(rows, ["scenario/controller", "simulate", "C loop", "controller (C)", "NumPy+Pinocchio",
                           "speed-up", "/ MuJoCo step", "Controller.step"]))
    print("\n  Targets for URDF arms (this run)")
    rows = [[t["what"], fmt(t["value"], t["unit"]), f"<= {fmt(t['limit'], t['unit'])}",
             {True: "met", False: "MISSED", None: "n/a"}[t["met"]]] for t in P["targets"]]
    print(table(rows, ["target", "value", "limit", ""]))


def report(R: dict, args) -> None:
    m, S, B, C, P = R["machine"], R["simulate"], R["baseline"], R["c"], R["python"]
    mj = R["mujoco"]
    print(f"\nnsctrl benchmarks ({R['config']['mode']}): {m['cpu']}, {m['cores']} cores, Python {m['python']},"
          f" numpy {m['numpy']}, pin {m['pin']}, mujoco {m['mujoco']}, casadi {m['casadi']}")
    print(f"  {m['cc']}; harness {' '.join(m['harness_cflags'])}; commit {m['git_commit']}; "
          f"medians of repeated trials, per period = one Ts = 0.1 ms of the paper scenario\n")
    rows = [
        ["(a) nsctrl.simulate, per period (end to end)", fmt(S["pid"]["e2e_us"], " us"), fmt(S["nso"]["e2e_us"], " us")],
        ["    the C loop alone (Result.wall_time)", fmt(S["pid"]["loop_us"], " us"), fmt(S["nso"]["loop_us"], " us")],
        ["(b) NumPy + Pinocchio aba closed loop, per period", fmt(B["pid"]["us"], " us"), fmt(B["nso"]["us"], " us")],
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

    print("\nLong runs (paper/pid, subprocess each; peak RSS growth over the process before the run)")
    rows = []
    for d in R["memory"]:
        rows.append([f"{d['periods']:,}", d["record_every"], f"{d['samples']:,}", fmt(d["wall_s"], " s"),
                     fmt(d["growth_bytes"] / 2**20, " MiB"), fmt(d["recorded_bytes"] / 2**20, " MiB"),
                     fmt(d["unexplained_bytes"] / 2**20, " MiB")])
    print(table(rows, ["periods", "record_every", "samples", "time", "RSS growth", "recorded arrays", "other"]))

    b = R["batch"]
    print(f"\nBatch (median of {b['trials']}): {b['scenarios']} scenarios, {b['periods']:,} periods; single runs "
          f"{b['single_periods_per_s'] / 1e6:.2f} M periods/s, simulate_batch on {b['workers']} workers "
          f"{b['batch_periods_per_s'] / 1e6:.2f} M periods/s ({b['speedup']:.2f}x); "
          f"bitwise equal: {b['bitwise_equal']}\n  (the C loop per period: {b['loop_us_per_period_single']:.3f} us in "
          f"single runs, {b['loop_us_per_period_in_workers']:.3f} us in the workers)")

    print(study.report(R["study"]))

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
    busy = [x for x in (m.get("cpu_busy_at_start"), m.get("cpu_busy_at_end")) if x is not None]
    if busy and max(busy) > 0.1:
        print(f"\n  Note: other processes kept {100 * max(busy):.0f} % of the cores busy before or after "
              "the run: timings (the batch's first) may be inflated.")
    report_panda(R["panda"])
    missed = [t for t in R["targets"] if t["met"] is False]
    print(f"\nTargets met: {sum(t['met'] is True for t in R['targets'])} of {len(R['targets'])}"
          + ("" if not missed else "; missed: " + ", ".join(t["target"] for t in missed)
             + " (see 'Where the time goes' and benchmarks/README.md)"))
    pm = [t for t in R["panda"]["targets"] if t["met"] is False]
    print(f"URDF targets met: {sum(t['met'] is True for t in R['panda']['targets'])} of {len(R['panda']['targets'])}"
          + ("" if not pm else "; missed: " + ", ".join(t["what"] for t in pm)))


if __name__ == "__main__":
    sys.exit(main())
