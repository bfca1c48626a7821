"""Compile time of a model's extension: the parallel per-part build against one -O3 unit.

``python -m benchmarks.build_time [MODEL_ID ...] [--rounds 3]``

Per round, interleaved: (a) :func:`nsctrl.build.compile_library` (the parts of the
generated C at their -O levels, module.c and the registry, as many at once as there
are cores, then the link) and (b) the single command of the build before the parts
(``cc -O3 -shared ... module.c nsctrl_<id>.c nsctrl_<id>_registry.c``). Prints the
medians of the wall time and of the compilers' CPU time (user + sys of the children).
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nsctrl import build


def _cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed(fn) -> tuple[float, float]:
    w, c = time.perf_counter(), _cpu()
    fn()
    return time.perf_counter() - w, _cpu() - c


def single_unit(model_id: str, target: Path) -> None:
    src, p = build.sources(model_id), f"nsctrl_{model_id}"
    cmd = [*build.compiler(), "-O3", "-shared", *build.BASE_CFLAGS,
           *(f"-I{d}" for d in build.include_dirs(model_id)),
           f"-DNSCTRL_REGISTRY={p}_registry", f"-DNSCTRL_MODINIT=PyInit__{p}", f'-DNSCTRL_MODNAME="_{p}"',
           *(str(f) for f in src if f.suffix == ".c"), "-lm", "-o", str(target)]
    subprocess.run(cmd, check=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.build_time")
    ap.add_argument("models", nargs="*", default=[build.shipped_models()[-1]])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    for mid in args.models:
        res = {"parts": [], "single -O3": []}
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.rounds):
                res["parts"].append(timed(lambda: build.compile_library(mid, Path(tmp) / f"a{r}.so")))
                res["single -O3"].append(timed(lambda: single_unit(mid, Path(tmp) / f"b{r}.so")))
                print(f"round {r}: " + "; ".join(f"{k} {v[-1][0]:.1f} s wall {v[-1][1]:.1f} s CPU"
                                                 for k, v in res.items()), flush=True)
        for k, v in res.items():
            print(f"{mid} {k:12s}: median wall {statistics.median(x[0] for x in v):6.2f} s, "
                  f"CPU {statistics.median(x[1] for x in v):6.2f} s ({args.rounds} rounds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
