"""``python -m derive [--n N ...] [--out DIR]``: derive, prove, generate C.

For each n the SymPy model is derived from the Lagrangian, the identities of
:mod:`derive.identities` are proven (any failure stops with exit code 1), and
CasADi writes the C into ``generated/``. The n run in parallel processes.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .chain import N_MAX, N_MIN, PlanarChain
from .codegen import ROOT, build
from .identities import IdentityError, check_all
from .lagrangian import derive

INIT = '''"""Generated C of nsctrl (package data). Regenerate with `make derive`; never edit."""
'''


def one(n: int, out: str) -> tuple[int, float, list[str]]:
    t0 = time.perf_counter()
    model = derive(PlanarChain(n))
    proven = check_all(model)
    build(model, Path(out))
    return n, time.perf_counter() - t0, proven


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m derive", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="*", default=list(range(N_MIN, N_MAX + 1)))
    ap.add_argument("--out", default=str(ROOT / "generated"))
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    (Path(args.out) / "__init__.py").write_text(INIT)
    order = sorted(args.n, reverse=True)  # longest first
    try:
        with ProcessPoolExecutor(max_workers=args.jobs) as ex:
            for n, dt, proven in ex.map(one, order, [args.out] * len(order)):
                print(f"n={n}: derived, proved {len(proven)} identities, generated C in {dt:.1f} s",
                      flush=True)
    except IdentityError as exc:
        print(f"derive: FAILED: {exc}", file=sys.stderr)
        return 1
    print(f"derive: all done in {time.perf_counter() - t0:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
