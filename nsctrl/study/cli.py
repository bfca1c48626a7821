"""``python -m nsctrl.study``: run a study and write its table, study.json and figures.

    python -m nsctrl.study STUDY [--out DIR] [--scheduler ADDRESS] [--workers N]
                           [--resume] [--no-plots] [--format png|pdf] [--quiet]

STUDY is a shipped study's name (``stability-map``) or a study file. Writes
``DIR/results.parquet``, ``DIR/results.csv``, ``DIR/study.json`` and the figures
(default DIR: ``results/<study name>``). Without ``--scheduler`` the runs go to all
local cores; ``--scheduler tcp://HOST:PORT`` sends them to a running Dask
scheduler, ``--scheduler local`` starts a Dask LocalCluster. Exit codes: 0 done,
1 the study could not finish (its parts are kept: ``--resume``), 2 bad input (one
line, nothing written), 130 interrupted (the finished runs are kept: ``--resume``
runs only the others), 143 terminated (likewise).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

PROG = "python -m nsctrl.study"

from ..build import BuildError
from ..spec import ConfigError
from .executors import StudyFailed
from .spec import load_study, study_names


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (main reports it)
        raise ValueError(message)


class Terminated(Exception):
    """SIGTERM as an exception, so that the executor ends its workers on the way out."""


_received: list[int] = []


def _on_signal(signum, frame):
    _received.append(signum)
    raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated()


def parser() -> argparse.ArgumentParser:
    ap = _Parser(prog=PROG, description="Run an nsctrl study: sweeps of scenario fields, one row per run.",
                 epilog=f"shipped studies: {', '.join(study_names())}. Exit codes: 0 done, 1 the study "
                        "could not finish (--resume), 2 bad input, 130 interrupted (--resume).")
    ap.add_argument("study", help="shipped name or TOML file")
    ap.add_argument("--out", help="output directory (results/<study name>)")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="tcp://HOST:PORT of a running Dask scheduler, or 'local' for a LocalCluster")
    ap.add_argument("--workers", type=int, help="local worker processes (default: the cores)")
    ap.add_argument("--resume", action="store_true", help="finish the interrupted study in --out")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--format", choices=("png", "pdf"), default="png", help="figure format (png)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _kept(out: Path) -> int:
    """Runs in the parts of an interrupted study."""
    import pandas as pd

    return sum(len(pd.read_parquet(p, columns=["run"])) for p in (out / "parts").glob("runs-*.parquet"))


def _run(args, out_holder: list) -> int:
    from .driver import run

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers = {args.workers}: must be >= 1")
    if args.workers is not None and args.scheduler not in (None, "local"):
        raise ValueError("--workers applies to the local executor and --scheduler local, "
                         f"not to {args.scheduler} (its workers are the cluster's)")
    study = load_study(args.study)
    out = Path(args.out) if args.out else Path("results") / study.name
    out_holder.append(out)
    table = run(study, out=out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                progress=not args.quiet, plots=not args.no_plots, fmt=args.format)
    summary = table.attrs["study"]
    counts = ", ".join(f"{v} {k}" for k, v in summary["outcomes"].items())
    if summary["this_session"]["runs"] == 0:
        print(f"{study.name}: complete already ({len(table)} runs: {counts}); nothing to resume")
    else:
        t, ex = summary["timings"], summary["executor"]
        where = f"{ex['kind']}, {ex['workers']} workers" + (f", {ex['scheduler']}" if ex.get("scheduler") else "")
        print(f"{study.name}: {len(table)} runs ({counts}); {summary['this_session']['runs']} of them run "
              f"now in {t['run_s']:.1f} s ({where}), {t['total_s']:.1f} s in all")
    print(f"results in {out}/: results.parquet, results.csv, study.json"
          + (f"; figures: {', '.join(summary['figures'])}" if summary["figures"] else ""))
    return 0


def main(argv=None) -> int:
    _received.clear()
    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    out: list[Path] = []
    try:
        return _run(parser().parse_args(argv), out)
    except BaseException as exc:
        if _received or isinstance(exc, KeyboardInterrupt):
            word, code = ("interrupted", 130) if (_received or [signal.SIGINT])[0] == signal.SIGINT \
                else ("terminated", 143)
            kept = _kept(out[0]) if out and (out[0] / "parts").exists() else 0
            more = (f": {kept} finished runs are kept in {out[0]}/parts; --resume runs only the others"
                    if kept else "")
            return _fail(word + more, code)
        if isinstance(exc, (ConfigError, ValueError)):
            return _fail(f"error: {exc}", 2)
        if isinstance(exc, BuildError):
            return _fail(f"build error: {exc}", 2)
        if isinstance(exc, StudyFailed):
            return _fail(f"the study could not finish: {exc} (the finished runs are kept: --resume)", 1)
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _fail(message: str, code: int) -> int:
    """The final message: one line on stderr."""
    print(f"{PROG}: {' '.join(message.splitlines())}", file=sys.stderr)
    return code
