"""The C timing programs (harness.c: controller and closed loop; rk4_timing.c: a robot's
RK4 step), compiled against the generated code in a work directory; both include
nsctrl/csrc/nsctrl_timing.h and time by the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID);
:meth:`Harness.interleaved` runs several executables in interleaved rounds."""

from __future__ import annotations

import os
import shlex
import statistics
import subprocess
import time
from pathlib import Path

from benchmarks.common import PANDA_Q0

HERE = Path(__file__).resolve().parent
HARNESS_C = HERE / "harness.c"
RK4_C = HERE / "rk4_timing.c"
HARNESS_CFLAGS = ("-O3", "-fno-math-errno", "-std=c99")  # nsctrl's extension flags, less -fPIC -shared


def cc_command() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc"))[:1] or ["cc"]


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
                cmd = [*cc_command(), *self.flags, "-c", str(self.build.model_dir(n) / f"nsctrl_{n}.c"), "-o", str(obj)]
                jobs.append((n, obj, cmd, subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)))
            n, obj, cmd, p = jobs.pop(0)
            err = p.communicate()[1]
            if p.returncode:
                raise RuntimeError(f"compiling the harness object failed: {shlex.join(cmd)}\n{err}")
            self.objects[n] = obj

    def executable(self, sc, tag: str) -> Path:
        from nsctrl.export import c_header
        from nsctrl.construction import model_id_of

        mid = model_id_of(sc.robot)
        self.precompile([mid])
        sub = self.dir / tag
        sub.mkdir(exist_ok=True)
        (sub / "scenario.h").write_text(c_header(sc, "python -m benchmarks"))
        prefix = self.build.manifest(mid)["prefix"]
        fns = {"FK": "fk", "J": "J", "R": "R", "H": "h", "QDD": "qdd"}
        exe = sub / "harness"
        cmd = [*cc_command(), *self.flags, f"-I{sub}", f"-I{self.build.model_dir(mid)}", f"-I{self.build.csrc_dir()}",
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

    @staticmethod
    def interleaved(exes: dict, periods: int, rounds: int) -> dict:
        """Several harness executables timed side by side: ``rounds`` rounds, each running
        every executable once in turn (one repeat of ``periods`` periods, figures in the
        thread's CPU time), so a change of the machine's load falls on all of them alike.
        Per key of ``exes``: the median over the rounds of each figure of :meth:`run`,
        ``rounds``, and ``controller_ns_rounds`` (each round's controller figure)."""
        runs = {k: [] for k in exes}
        for _ in range(rounds):
            for k, exe in exes.items():
                runs[k].append(Harness.run(exe, periods, 1))
        return {k: {**{key: statistics.median(r[key] for r in rs) for key in rs[0]},
                    "repeats": 1, "rounds": rounds,
                    "controller_ns_rounds": [r["controller_ns"] for r in rs]}
                for k, rs in runs.items()}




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
    cmd = [*cc_command(), *HARNESS_CFLAGS, *shlex.split(os.environ.get("NSCTRL_CFLAGS", "")), f"-I{workdir}",
           f"-I{gen}", f"-I{build.csrc_dir()}", '-DNSCTRL_INPUTS="inputs.h"', str(RK4_C), str(gen / f"{prefix}.c"), "-lm", "-o", str(exe)]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(f"compiling the RK4 timing loop failed: {shlex.join(cmd)}\n{res.stderr}")
    compile_s = time.perf_counter() - t0
    out = Harness.run(exe, steps, repeats)
    out.update(compile_s=compile_s, dt=dt, q0=list(PANDA_Q0))
    return out
