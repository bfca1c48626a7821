"""``python -m nsctrl.sim``: run a scenario and write its signals, metrics and figures.

    python -m nsctrl.sim [SCENARIO] [--controller pid|nso|both] [--out DIR]
                         [--no-plots] [--format png|pdf] [--csv auto|yes|no]
                         [--chunk-rows N] [--animate [--fps N] [--video gif|mp4]]

SCENARIO is a shipped name (``paper``, ``paper-realistic``, ``panda-pose``, ...) or a
TOML file. Writes ``DIR/<controller>.npz`` and ``.csv`` (t, q, dq, x, e_x, x_cmd,
q_cmd, tau and the observer estimates; the CSV by ``--csv auto|yes|no``, auto: for a
recording of at most CSV_AUTO_ROWS rows), ``DIR/metrics.json`` (nsctrl.metrics) and the
figures ``<controller>_responses``, ``<controller>_arm`` and ``comparison``
(nsctrl.plots: the planar or the spatial ones by the dimension of the tip position),
and prints a summary of the metrics; with ``--animate`` also the animations
(nsctrl.animate.cli: ``<controller>.gif``, ``comparison.gif``, for spatial arms
``<controller>.html``).

A ``torque-pid`` controller (``paper-torque-pid``, ``paper-torque-pid-gravity``)
runs the torque-level closed loop (23) instead (nsctrl.torque_pid.simulate_torque_pid),
every RK4 step recorded, and writes ``DIR/pid.npz`` and ``.csv`` (t, z, q, dq, q_cmd,
tau, S27, dS_ad, dS28, bound29, bound30, cross; the npz also alpha, gravity, K_P, K_I,
K_D), its Lyapunov summary under ``lyapunov`` in ``metrics.json``, and the figures
``pid_lyapunov`` (S(t), dS/dt, (28)-(30)) and ``pid_alpha`` (Assumptions 3-4).
Exit codes: 0 done, 1 the run diverged, 2 bad input or build fault, 130
interrupted.

A recording of more than ``--chunk-rows`` rows (a long run) is written to a scratch
directory of DIR chunk by chunk as it runs (nsctrl.recording) and the files above are
made from it block by block, the same bytes (figures: from a preview of its rows); the
scratch directory is removed at the end (docs/usage.md, "Long runs").
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

import numpy as np

PROG = "python -m nsctrl.sim"

try:  # Ctrl-C while the modules load (~0.3 s) is an interrupt too, not a traceback
    from .animate import cli as animate_cli
    from .build import BuildError
    from .spec import ConfigError, Scenario, load_scenario, scenario_names
    from .feasibility import check_feasible
    from .io import (Streamed, check_writable, csv_names, scratch_dir, write_csv,
                     write_csv_blocks, write_json, write_npz)
    from .model import Robot
    from .null.reach import reach_check
    from .recording import CHUNK_ROWS, check_chunk_rows
    from .simulation import Result, SimulationError, n_records, simulate
    from .torque_pid import TorquePIDResult, simulate_torque_pid
except KeyboardInterrupt:
    if __name__ != "__main__":
        raise
    print(f"{PROG}: interrupted", file=sys.stderr)
    raise SystemExit(130) from None


def select(scenario: Scenario, which: str) -> list[Scenario]:
    """The scenario once per controller to run (``both``: every one in the file)."""
    if which == "both":
        return [scenario.with_controller(name) for name in scenario.controller_names()]
    return [scenario.with_controller(which or scenario.controller)]


#: Rows up to which the CSV is written by default (``--csv auto``): a longer recording
#: (e.g. the 600 s paper run, 6 M rows) would take several times the simulation's own
#: time to format as text; its .npz has every signal, bit for bit.
CSV_AUTO_ROWS = 200_000


def want_csv(choice: str, rows: int) -> bool:
    """Whether to write the CSV: ``yes``, ``no``, or ``auto`` (at most CSV_AUTO_ROWS rows)."""
    return choice == "yes" or (choice == "auto" and rows <= CSV_AUTO_ROWS)


def save_result(result: Result, out: Path, csv: str = "auto") -> None:
    """DIR/<controller>.npz and, by ``csv`` (:func:`want_csv`), .csv (atomic); a stored
    result (``result.store``) is read from its files block by block, giving the same bytes."""
    arrays, store = {**result.arrays(), "points": result.points}, result.store
    if store is not None:
        def blocks(name):
            return lambda: (b[name] for b in store.blocks([name]))
        arrays = {k: Streamed(v.shape, blocks(k)) for k, v in arrays.items()}
    write_npz(out / f"{result.controller}.npz", {**arrays, "tracked": list(result.tracked)})
    del arrays["points"]
    if want_csv(csv, len(result.t)):
        if store is None:
            write_csv(out / f"{result.controller}.csv", arrays)
        else:
            names = list(arrays)
            write_csv_blocks(out / f"{result.controller}.csv",
                             csv_names({k: store.shapes[k] for k in names}),
                             (np.column_stack([b[k].reshape(len(b[k]), -1) for k in names])
                              for b in store.blocks(names)))
    elif csv == "auto":
        print(f"{result.controller}.csv not written: {len(result.t)} rows > {CSV_AUTO_ROWS} "
              "(the .npz has every signal; --csv yes writes it)")


#: Signals of a torque-level run that are not time series (kept in the npz only).
TORQUE_CONSTANTS = ("alpha", "gravity", "K_P", "K_I", "K_D")


def save_torque_result(result: TorquePIDResult, out: Path, stem: str, csv: str = "auto") -> None:
    """DIR/<stem>.npz (every signal and constant) and, by ``csv``, .csv (the time series)."""
    arrays = result.arrays()
    write_npz(out / f"{stem}.npz", arrays)
    if want_csv(csv, len(result.t)):
        write_csv(out / f"{stem}.csv", {k: v for k, v in arrays.items() if k not in TORQUE_CONSTANTS})


def run_torque_pid(sc: Scenario, out: Path, stem: str, args) -> dict:
    """The torque-level loop (23) of a torque-pid controller: files, figures, summary."""
    from dataclasses import asdict

    from . import analysis

    res = simulate_torque_pid(sc)
    print(f"{sc.name}/{sc.controller}: {len(res.t) - 1} RK4 steps of {res.t[1] - res.t[0]:g} s "
          f"of the loop (23) simulated in {res.wall_time:.3f} s")
    save_torque_result(res, out, stem, args.csv)
    summary = analysis.lyapunov_summary(res)
    print(format_lyapunov(summary))
    if not args.no_plots:
        from . import plots
        from .io import save_figure

        checked = analysis.analyse_scenario(sc, analysis.region_from_result(res), "configurations of the run")
        for kind, fig in (("lyapunov", plots.figure_lyapunov(res)),
                          ("alpha", plots.figure_alpha_feasibility(checked))):
            path = out / f"{stem}_{kind}.{args.format}"
            save_figure(fig, path)
            print(f"figure: {path}")
    return asdict(summary)


def format_lyapunov(s) -> str:
    """A few lines on (27)-(30) along the run."""
    def when(span):
        return f" ({span[0]:.4g}-{span[1]:.4g} s)" if span else ""
    lines = [
        f"  dS/dt by AD vs (28): max relative difference {s.ad_vs_28:.2g}; "
        f"integral of (28) vs change of (27): {s.integral_error:.2g} of its range",
        f"  (28) > (29) at {s.violations29} of {s.steps} steps{when(s.t29)}; "
        f"(28) > (30) at {s.violations30}{when(s.t30)}; cross term > 0 at {s.cross_positive} "
        f"(max {s.max_cross:.4g} W, max |dq| {s.max_dq:.4g} rad/s)",
        f"  S: {s.S_initial:.6g} J -> {s.S_final:.6g} J (min {s.S_min:.6g} J at {s.t_S_min:.4g} s)"
        + (f" (at the equilibrium: {s.S_equilibrium:.6g} J)" if s.S_equilibrium is not None else "")
        + f"; final |q_cmd - q| = {s.final_error:.3g} rad",
    ]
    return "\n".join(lines)


def save_figures(results: dict[str, Result], out: Path, fmt: str, robot: Robot | None = None) -> list[Path]:
    """DIR/<controller>_responses, DIR/<controller>_arm and, for several controllers,
    DIR/comparison (planar or spatial figures by the result's dimension)."""
    from . import plots
    from .io import save_figure

    written = []
    for name, res in results.items():
        for kind, fig in (("responses", plots.figure_responses(res, robot=robot)),
                          ("arm", plots.figure_arm(res, robot=robot))):
            path = out / f"{name}_{kind}.{fmt}"
            save_figure(fig, path)
            written.append(path)
    if len(results) > 1:
        path = out / f"comparison.{fmt}"
        save_figure(plots.figure_comparison(results, robot=robot), path)
        written.append(path)
    first = next(iter(results.values()))
    if first.scenario.work.path is not None:  # a moving command: the controllers' tracking
        from .plots.tracking import figure_tracking

        path = out / f"tracking.{fmt}"
        save_figure(figure_tracking(results), path)
        written.append(path)
    return written


def run_metrics(r: Result, robot: Robot) -> dict:
    """The metrics of a run (nsctrl.metrics; a stored run's read block by block, the same
    values) with its wall time and, for a moving command, the tracking metrics."""
    from .metrics import compute_metrics
    from .metrics.stream import stream_metrics, window_result
    from .trajectory.tracking import tracking_metrics, window

    m = compute_metrics(r, robot) if r.store is None else stream_metrics(r, robot)
    m["wall_time_s"] = r.wall_time
    span = window(r.scenario)
    if span is not None and r.store is not None:
        r = window_result(r, span)
    if (tracking := tracking_metrics(r, robot)) is not None:
        m["tracking"] = tracking
    return m


def run_sampled(sc: Scenario, args, out: Path, stack) -> Result:
    """One sampled-law run: in memory, or for more than ``--chunk-rows`` rows written to a
    scratch directory of ``out`` chunk by chunk (removed when ``stack`` closes)."""
    chunk = args.chunk_rows  # checked by run
    store = None
    if n_records(sc.n_periods, sc.record_every) > chunk:
        store = stack.enter_context(scratch_dir(out, f"{sc.controller}.chunks"))
    r = simulate(sc, progress=not args.quiet, store=store, chunk_rows=chunk)
    written = "" if r.store is None else (
        f"; recorded in chunks of {chunk} rows to disk ({r.store.write_s:.3f} s)")
    print(f"{sc.name}/{sc.controller}: {sc.n_periods} periods of {sc.Ts:g} s "
          f"simulated in {r.wall_time:.3f} s{written}")
    return r


def run(args) -> int:
    from contextlib import ExitStack

    try:
        args.chunk_rows = check_chunk_rows(args.chunk_rows)  # once, for every run below
    except ValueError:
        raise ValueError(f"--chunk-rows {args.chunk_rows}: must be a whole number of rows >= 1") from None
    base = load_scenario(args.scenario)
    scenarios = select(base, args.controller)
    robot = Robot(base.robot)
    check_feasible(base, robot)  # before anything runs or is written
    reach = reach_check(base, robot)  # limit avoidance: the task needs a joint inside a margin?
    if reach is not None and not reach.reachable:
        print(f"{PROG}: warning: {base.name}: {reach.detail}", file=sys.stderr)
    animations = animate_cli.prepare(args, base)  # its options too
    out = check_writable(args.out)
    with ExitStack() as stack:  # a long run's chunks, removed at the end
        return _run(args, base, scenarios, robot, reach, animations, out, stack)


def _run(args, base, scenarios, robot, reach, animations, out, stack) -> int:
    """The runs of ``run``, their files, metrics, figures and animations."""
    from .metrics import format_metrics

    results: dict[str, Result] = {}
    lyapunov: dict[str, dict] = {}
    sampled = {sc.controller for sc in scenarios if sc.gains.kind != "torque-pid"}
    for sc in scenarios:
        if sc.gains.kind == "torque-pid":
            stem = "pid" if "pid" not in sampled else sc.controller
            lyapunov[sc.controller] = run_torque_pid(sc, out, stem, args)
            continue
        results[sc.controller] = run_sampled(sc, args, out, stack)
    metrics = {name: run_metrics(r, robot) for name, r in results.items()}
    for r in results.values():
        save_result(r, out, args.csv)
    results = {name: r.preview() for name, r in results.items()}  # figures: in memory, decimated
    write_json(out / "metrics.json", {"scenario": base.name, "metrics": metrics,
                                      **({"lyapunov": lyapunov} if lyapunov else {}),
                                      **({"reach_check": reach.detail} if reach is not None else {})})
    if metrics:
        print(format_metrics(metrics, summary=True))
        for name, m in metrics.items():
            if "rms_position_error_m" in m.get("tracking", {}):
                tr = m["tracking"]
                print(f"tracking {name}: position RMS {1e3 * tr['rms_position_error_m']:.3g} mm, "
                      f"peak {1e3 * tr['peak_position_error_m']:.3g} mm, lag {1e3 * tr['lag_s']:.3g} ms"
                      + (f"; orientation RMS {1e3 * tr['rms_orientation_error_rad']:.3g} mrad"
                         if "rms_orientation_error_rad" in tr else ""))
        print(f"all metrics: {out / 'metrics.json'}")
    if not args.no_plots and results:
        figs = save_figures(results, out, args.format, robot)
        print(f"figures: {', '.join(str(p) for p in figs)}")
    if animations and results:
        print(f"animations: {', '.join(str(p) for p in animations.write(results, out))}")
    print(f"results in {out}/")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog=PROG, description="Run an nsctrl scenario.",
        epilog=f"shipped scenarios: {', '.join(scenario_names())}. Exit codes: 0 done, 1 the run "
               "diverged, 2 bad input or build fault, 130 interrupted.")
    ap.add_argument("scenario", nargs="?", default="paper", help="shipped name or TOML file (paper)")
    ap.add_argument("--controller", default="both", help="pid, nso, ... or both (default)")
    ap.add_argument("--out", default="results", help="output directory (results)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    ap.add_argument("--format", choices=("png", "pdf"), default="png", help="figure format (png)")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    ap.add_argument("--csv", choices=("auto", "yes", "no"), default="auto",
                    help=f"also write <controller>.csv: auto (default) up to {CSV_AUTO_ROWS} rows")
    ap.add_argument("--chunk-rows", type=int, default=CHUNK_ROWS, metavar="N",
                    help=f"a recording of more rows is written to disk N rows at a time "
                         f"(memory bounded whatever the duration; default {CHUNK_ROWS})")
    animate_cli.add_arguments(ap)
    args = ap.parse_args(argv)
    _received.clear()
    previous = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    stderr = sys.stderr
    sys.stderr = _LineTracker(stderr)
    try:
        return run(args)
    except BaseException as exc:
        # A signal first: its exception can surface as another one when it interrupts
        # compiled code (e.g. a TypeError out of matplotlib's C++ while saving a figure).
        if _received:
            return _fail(*_SIGNALS[_received[0]])
        if isinstance(exc, (ConfigError, ValueError)):
            return _fail(f"error: {exc}", 2)
        if isinstance(exc, BuildError):
            return _fail(f"build error: {exc}", 2)
        if isinstance(exc, SimulationError):
            return _fail(str(exc), 1)
        if isinstance(exc, OSError):  # e.g. the disk full while writing (nothing half-written)
            return _fail(f"error: {exc}", 2)
        if isinstance(exc, KeyboardInterrupt):
            return _fail(*_SIGNALS[signal.SIGINT])
        raise
    finally:
        sys.stderr = stderr
        for sig, handler in previous.items():
            signal.signal(sig, handler)


class _LineTracker:
    """``sys.stderr`` while :func:`main` runs: remembers whether the last write left a
    line open (the progress line of ``simulate`` ends in ``\\r``, not a newline)."""

    def __init__(self, stream):
        self.stream, self.line_open = stream, False

    def write(self, text):
        if text:
            self.line_open = not text.endswith("\n")
        return self.stream.write(text)

    def __getattr__(self, name):
        return getattr(self.stream, name)


def _fail(message: str, code: int) -> int:
    """The final message: one line of its own on stderr (an open progress line is ended)."""
    if getattr(sys.stderr, "line_open", False):
        print(file=sys.stderr)
    print(f"{PROG}: {' '.join(message.splitlines())}", file=sys.stderr)
    return code


_SIGNALS = {signal.SIGINT: ("interrupted", 130), signal.SIGTERM: ("terminated", 143)}
_received: list[int] = []  # the signals that arrived while main() ran


class Terminated(Exception):
    """SIGTERM, turned into an exception so that partial files are removed on the way out."""


def _on_signal(signum, frame):
    """SIGINT and SIGTERM: remember which, and unwind (atomic writes remove their temporaries)."""
    _received.append(signum)
    raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated()


if __name__ == "__main__":
    sys.exit(main())
