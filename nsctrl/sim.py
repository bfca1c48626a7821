"""``python -m nsctrl.sim``: run a scenario and write its signals, metrics and figures.

    python -m nsctrl.sim [SCENARIO] [--controller pid|nso|both] [--out DIR]
                         [--no-plots] [--format png|pdf]

SCENARIO is a shipped name (``paper``, ``paper-realistic``, ...) or a TOML
file. Writes ``DIR/<controller>.npz`` and ``.csv`` (t, q, dq, x, x_cmd, q_cmd,
tau and the observer estimates), ``DIR/metrics.json`` and the figures.
Exit codes: 0 done, 1 the run diverged, 2 bad input or build fault, 130
interrupted.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .build import BuildError
from .config import ConfigError, Scenario, load_scenario
from .io import write_csv, write_json, write_npz
from .model import Robot
from .simulation import Result, SimulationError, check_feasible, simulate

PROG = "python -m nsctrl.sim"


def select(scenario: Scenario, which: str) -> list[Scenario]:
    """The scenario once per controller to run (``both``: every one in the file)."""
    if which == "both":
        return [scenario.with_controller(name) for name in scenario.controller_names()]
    return [scenario.with_controller(which or scenario.controller)]


def save_result(result: Result, out: Path) -> None:
    """DIR/<controller>.npz and .csv (atomic)."""
    arrays = result.arrays()
    write_npz(out / f"{result.controller}.npz", {**arrays, "points": result.points,
                                                 "tracked": list(result.tracked)})
    write_csv(out / f"{result.controller}.csv", arrays)


def save_figures(results: dict[str, Result], out: Path, fmt: str) -> list[Path]:
    from . import plots
    from .io import save_figure

    written = []
    for name, res in results.items():
        for kind, fig in (("responses", plots.figure_responses(res)), ("arm", plots.figure_arm(res))):
            path = out / f"{name}_{kind}.{fmt}"
            save_figure(fig, path)
            written.append(path)
    if len(results) > 1:
        path = out / f"comparison.{fmt}"
        save_figure(plots.figure_comparison(results), path)
        written.append(path)
    return written


def run(args) -> int:
    from .metrics import compute_metrics, format_metrics

    base = load_scenario(args.scenario)
    scenarios = select(base, args.controller)
    check_feasible(base, Robot(base.robot))  # before anything runs or is written
    out = Path(args.out)
    results: dict[str, Result] = {}
    for sc in scenarios:
        results[sc.controller] = simulate(sc, progress=not args.quiet)
        r = results[sc.controller]
        print(f"{sc.name}/{sc.controller}: {sc.n_periods} periods of {sc.Ts:g} s "
              f"simulated in {r.wall_time:.3f} s")
    metrics = {name: compute_metrics(r) for name, r in results.items()}
    for name, r in results.items():
        metrics[name]["wall_time_s"] = r.wall_time
    for r in results.values():
        save_result(r, out)
    write_json(out / "metrics.json", {"scenario": base.name, "metrics": metrics})
    print(format_metrics(metrics))
    if not args.no_plots:
        figs = save_figures(results, out, args.format)
        print(f"figures: {', '.join(str(p) for p in figs)}")
    print(f"results in {out}/")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="Run an nsctrl scenario.")
    ap.add_argument("scenario", nargs="?", default="paper", help="shipped name or TOML file (paper)")
    ap.add_argument("--controller", default="both", help="pid, nso, ... or both (default)")
    ap.add_argument("--out", default="results", help="output directory (results)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--format", choices=("png", "pdf"), default="png", help="figure format (png)")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    args = ap.parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return run(args)
    except (ConfigError, ValueError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except BuildError as exc:
        print(f"{PROG}: build error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print(f"{PROG}: terminated", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)


class Terminated(Exception):
    """SIGTERM, turned into an exception so that partial files are removed on the way out."""


def _terminate(signum, frame):
    raise Terminated()


if __name__ == "__main__":
    sys.exit(main())
