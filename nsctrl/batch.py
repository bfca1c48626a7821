"""Many scenarios on all cores: :func:`simulate_batch`.

A gain sweep or a parameter study is many independent runs of
:func:`nsctrl.simulate`. :func:`simulate_batch` runs them in a pool of worker
processes (one per core by default), each of which loads the compiled library
of every arm size in the batch once, when it starts, and then runs scenario after
scenario. Each run is exactly ``simulate(scenario)`` (the same compiled code with
the same inputs), so a batch's results equal the single runs bit for bit; only
``Result.wall_time`` differs.

Failures. A scenario that diverges (or stops at a singular configuration) raises
:class:`~nsctrl.simulation.SimulationError` in its worker; the batch does not
stop: the error object itself, with its message and its ``.result`` (the samples
up to the divergence), takes that scenario's place in the returned list, and the
other scenarios run on. Check with ``isinstance(r, SimulationError)``. This is
deliberate: in a sweep, the gains that diverge are part of the answer. Any other
exception (an invalid scenario, a build error) is a mistake in the batch rather
than a finding about a scenario: it cancels the scenarios not yet started and is
raised (with its type and attributes, and the worker's traceback as a note).

Processes. The workers are forked where the platform allows it and this process
runs no other Python thread (they start in milliseconds and inherit the loaded
libraries; the garbage collector is frozen across the fork so that the workers do
not copy the inherited heap); otherwise they are started by ``forkserver`` or
``spawn`` (a few hundred ms more per batch). ``NSCTRL_BATCH_START=fork|forkserver|spawn``
overrides the choice. A worker writes each result to a file in a scratch
directory (in memory, /dev/shm, where there is one) that the parent reads and
deletes: a 10 s paper run records ~5.6 MB, and sending that through the pool's
pipe costs the worker ~25 % of its run. On this project's 2-core machine a batch of
16 ten-second paper runs goes ~1.6-1.8x as fast as the same runs one after the
other (``python -m benchmarks`` measures it).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import pickle
import shutil
import sys
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Sequence

from .spec import Scenario
from .model import model_id_of
from .simulation import Result, SimulationError

__all__ = ["simulate_batch"]


def start_method() -> str:
    """``fork`` where the platform has it and no other Python thread runs (forking a
    threaded process can deadlock the child), else ``forkserver`` or ``spawn``;
    ``NSCTRL_BATCH_START`` overrides it."""
    import threading

    env = os.environ.get("NSCTRL_BATCH_START")
    if env:
        return env
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def _init_worker(models: tuple[str, ...]) -> None:
    """Load (building if needed) the compiled library of each robot model, once per worker."""
    from . import build

    for mid in models:
        build.load(mid)


def _run(index: int, scenario: Scenario, outdir: str):
    """One scenario in a worker; returns ``(index, path)`` of its pickled outcome.

    The outcome is ``("ok", Result)`` or ``("error", message, partial Result)`` (a
    SimulationError is sent as its parts, since pickling an exception keeps only its
    message, not its ``.result``). It is written with pickle protocol 5 to a file in
    ``outdir`` (in memory: /dev/shm where there is one) rather than sent through the
    pool's pipe: a 10 s paper run records ~5.6 MB, and the pipe's extra copies and
    its blocking hand-over to the parent cost ~25 % of the run; the file costs ~2 %.
    """
    from .simulation import simulate

    try:
        outcome = ("ok", simulate(scenario, progress=False))
    except SimulationError as exc:
        outcome = ("error", str(exc), exc.result)
    except Exception as exc:  # raised in the parent, as the same type with the same attributes
        import traceback

        outcome = ("raise", type(exc), exc.args, dict(vars(exc)), traceback.format_exc())
    path = os.path.join(outdir, f"{index}.pickle")
    with open(path, "wb") as f:
        try:
            pickle.dump(outcome, f, protocol=5)
        except Exception:  # an exception that cannot be pickled: its text only
            f.seek(0)
            f.truncate()
            pickle.dump(("raise", RuntimeError, (f"{outcome[1].__name__}: {outcome[2]}",), {},
                         outcome[-1]), f, protocol=5)
    return index, path


def _collect(path: str):
    """Read (and delete) a worker's outcome file: a Result or ``(message, partial Result)``;
    raises a worker's other exception (rebuilt without calling its ``__init__``, so that an
    exception such as ConfigError, whose ``__init__`` takes other arguments than its
    ``args``, keeps its type and attributes; the worker's traceback is added as a note)."""
    with open(path, "rb") as f:
        outcome = pickle.load(f)
    os.unlink(path)
    if outcome[0] == "ok":
        return outcome[1]
    if outcome[0] == "error":
        return tuple(outcome[1:])
    _, cls, args, state, tb = outcome
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    exc.add_note("raised in a simulate_batch worker:\n" + tb.rstrip())
    raise exc


def _scratch_dir() -> str:
    shm = "/dev/shm"
    base = shm if os.path.isdir(shm) and os.access(shm, os.W_OK) else None
    return tempfile.mkdtemp(prefix="nsctrl-batch-", dir=base)


class Progress:
    """A one-line text progress bar on stderr (redrawn in place on a terminal; on anything
    else a line per tenth of the batch). ``label``, ``unit`` and ``failed`` name the job,
    its items and its failures (nsctrl.study counts runs and divergences); ``item_rate``
    adds the items per second."""

    WIDTH = 24

    def __init__(self, total: int, periods: int, stream=None, *, label: str = "batch",
                 unit: str = "scenarios", failed: str = "failed", item_rate: bool = False):
        self.total, self.periods = total, periods
        self.label, self.unit, self.failed_word, self.item_rate = label, unit, failed, item_rate
        self.stream = stream if stream is not None else sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()
        self.shown_tenth = -1

    def update(self, done: int, periods_done: int, failed: int) -> None:
        elapsed = time.perf_counter() - self.t0
        tenth = 10 * done // max(self.total, 1)
        if not self.tty and tenth == self.shown_tenth and done < self.total:
            return
        self.shown_tenth = tenth
        filled = self.WIDTH * done // max(self.total, 1)
        rate = periods_done / elapsed if elapsed > 0 else 0.0
        eta = (self.periods - periods_done) / rate if rate > 0 else float("nan")
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        line = (f"{self.label} [{bar}] {done}/{self.total} {self.unit}"
                + (f" ({failed} {self.failed_word})" if failed else "")
                + (f", {done / elapsed:.1f} {self.unit}/s" if self.item_rate and elapsed > 0 else "")
                + f", {rate / 1e6:.2f} M periods/s, {elapsed:.1f} s"
                + (f", ~{eta:.1f} s left" if done < self.total and eta == eta else ""))
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


def simulate_batch(scenarios: Sequence[Scenario], *, workers: int | None = None,
                   progress: bool = True) -> list[Result | SimulationError]:
    """Run many scenarios, in parallel, as :func:`nsctrl.simulate` would one by one.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs, e.g. ``[dataclasses.replace(base, work=...) for ...]`` for a gain sweep.
        Each uses its own robot as plant and model (as ``simulate(scenario)``).
    workers : int, optional
        Worker processes; default ``os.cpu_count()``, never more than the scenarios.
        With one worker the scenarios run in this process, one after the other.
    progress : bool
        Show a progress bar on stderr (scenarios done, simulated periods per second).

    Returns
    -------
    list of Result or SimulationError
        In the order of ``scenarios``. A scenario that diverged gives its
        :class:`~nsctrl.simulation.SimulationError` (message and ``.result``, the
        samples up to the divergence) in its place instead of stopping the batch.

    Raises
    ------
    ValueError
        For ``workers < 1``.
    Exception
        Any error other than a divergence (e.g. a scenario whose controller is not a
        sampled one, a BuildError) is raised; the scenarios not yet started are cancelled.
    """
    from . import build
    from .simulation import simulate

    scenarios = list(scenarios)
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    workers = min(workers, len(scenarios)) if scenarios else 1
    models = tuple(sorted({model_id_of(sc.robot) for sc in scenarios}))
    for mid in models:  # build here, once, not in every worker; raise build errors early
        build.load(mid)
    results: list = [None] * len(scenarios)
    periods = [sc.n_periods for sc in scenarios]
    bar = Progress(len(scenarios), sum(periods)) if progress else None
    done = done_periods = failed = 0

    def finish(index, outcome):
        nonlocal done, done_periods, failed
        if isinstance(outcome, tuple):
            outcome = SimulationError(*outcome)
            failed += 1
        results[index] = outcome
        done += 1
        done_periods += periods[index]
        if bar:
            bar.update(done, done_periods, failed)

    if bar:
        bar.update(0, 0, 0)
    try:
        if workers == 1:
            for i, sc in enumerate(scenarios):
                try:
                    finish(i, simulate(sc, progress=False))
                except SimulationError as exc:
                    finish(i, (str(exc), exc.result))
            return results
        ctx = multiprocessing.get_context(start_method())
        outdir = _scratch_dir()
        try:
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                                     initargs=(models,)) as pool:
                # With fork, the workers start at the first submit. Freezing the garbage
                # collector's view of this process's objects across that moment keeps the
                # workers' collections off the inherited heap (no copy-on-write of it).
                frozen = ctx.get_start_method() == "fork"
                if frozen:
                    gc.freeze()
                try:
                    pending = {pool.submit(_run, i, sc, outdir) for i, sc in enumerate(scenarios)}
                finally:
                    if frozen:
                        gc.unfreeze()
                try:
                    while pending:
                        finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                        for fut in finished:
                            index, path = fut.result()
                            finish(index, _collect(path))
                except BaseException:
                    for fut in pending:
                        fut.cancel()
                    raise
        finally:
            shutil.rmtree(outdir, ignore_errors=True)
        return results
    finally:
        if bar:
            bar.close()
