"""Compile time of a model's generated C, function by function, at several -O levels.

``python -m benchmarks.compile_breakdown [MODEL_ID ...] [--opt=-O1 --opt=-O3 ...] [--whole]``

Each exported function's block (with its dependencies, :func:`derive.cparts.split_blocks`)
is compiled alone (``-c``, the build's flags but the -O level) and the compiler's CPU
time (user + system, from ``wait4``: insensitive to other load on the machine, unlike
wall time) is printed per function and level; ``--whole`` also compiles the whole file.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from nsctrl.derive import cparts
from nsctrl import build

FLAGS = [f for f in build.BASE_CFLAGS if not f.startswith("-O") and f != "-shared"]


def cpu_compile(src: Path, opt: str, defines=()) -> float:
    """CPU seconds (user + sys) of ``cc <opt> -c src``."""
    cmd = [*build.compiler(), opt, *FLAGS, *defines, "-c", str(src), "-o", os.devnull]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(proc.pid, 0)
    if os.waitstatus_to_exitcode(status):
        raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.read().decode()[-500:]}")
    return ru.ru_utime + ru.ru_stime


GUARDED = re.compile(r"^#if NSCTRL_IN_PART\(\d+\)\n(.*?)^#endif\n", re.M | re.S)


def blocks_of(model_id: str):
    """(whole file, preamble + sparsity, [(function, block)]) of a model's C, its part
    guards (derive/cparts.py) removed so that each block compiles alone."""
    man = build.manifest(model_id)
    code = GUARDED.sub(r"\1", (build.model_dir(model_id) / f"{man['prefix']}.c").read_text())
    pre, config, sparsity, blocks = cparts.split_blocks(code, man["prefix"], list(man["functions"]))
    return code, pre + sparsity, blocks


def reach(callees: dict[str, set[str]], name: str) -> set[str]:
    """The blocks ``name`` calls, directly or through others (CasADi emits a callee first)."""
    seen, todo = set(), list(callees[name])
    while todo:
        c = todo.pop()
        if c not in seen:
            seen.add(c)
            todo += callees[c]
    return seen


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.compile_breakdown")
    ap.add_argument("models", nargs="*", default=[build.shipped_models()[-1]])
    ap.add_argument("--opt", action="append", help="a level, e.g. --opt=-O1 (repeat; default -O1 -O2 -O3)")
    ap.add_argument("--whole", action="store_true")
    args = ap.parse_args(argv)
    args.opt = args.opt or ["-O1", "-O2", "-O3"]
    for mid in args.models:
        code, common, blocks = blocks_of(mid)
        with tempfile.TemporaryDirectory() as tmp:
            print(f"{mid}: CPU seconds of the compiler (user + sys), per function")
            print(f"{'function':24s} {'lines':>6s} " + " ".join(f"{o:>7s}" for o in args.opt))
            tot = {o: 0.0 for o in args.opt}
            callees, own = cparts.calls(blocks), {}
            for name, text in blocks:  # a block that calls others is compiled with them, less their time
                src = Path(tmp) / f"{name}.c"
                need = reach(callees, name)
                src.write_text(common + "".join(t for nm, t in blocks if nm in need) + text)
                ts = own[name] = {o: cpu_compile(src, o) - sum(own.get(c, {}).get(o, 0.0) for c in need)
                                  for o in args.opt}
                for o in args.opt:
                    tot[o] += ts[o]
                print(f"{name:24s} {text.count(chr(10)):6d} " + " ".join(f"{ts[o]:7.2f}" for o in args.opt),
                      flush=True)
            print(f"{'sum':24s} {'':6s} " + " ".join(f"{tot[o]:7.2f}" for o in args.opt))
            if args.whole:
                src = Path(tmp) / "whole.c"
                src.write_text(code)
                print(f"{'whole file':24s} {'':6s} " + " ".join(f"{cpu_compile(src, o):7.2f}"
                                                              for o in args.opt), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
