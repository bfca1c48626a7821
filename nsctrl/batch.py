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
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Sequence

from .spec import Scenario
from .construction import model_id_of
from .progress import ProgressBar
from .simulation import Result, SimulationError
from .workers import POLL_S, HeldSignals, start_method

__all__ = ["simulate_batch"]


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

    scenarios = list(scenarios)
    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    workers = min(workers, len(scenarios)) if scenarios else 1
    models = tuple(sorted({model_id_of(sc.robot) for sc in scenarios}))
    for mid in models:  # build here, once, not in every worker; raise build errors early
        build.load(mid)
    tally = _Tally([sc.n_periods for sc in scenarios], progress)
    try:
        if workers == 1:
            _run_here(scenarios, tally)
        else:
            _run_pool(scenarios, workers, models, tally)
        return tally.results
    finally:
        tally.close()


class _Tally:
    """The results in scenario order, as they arrive, with the progress bar."""

    def __init__(self, periods: list[int], progress: bool):
        self.periods = periods
        self.results: list = [None] * len(periods)
        self.done = self.done_periods = self.failed = 0
        self.bar = ProgressBar(len(periods), sum(periods)) if progress else None
        if self.bar:
            self.bar.update(0, 0, 0)

    def finish(self, index: int, outcome) -> None:
        """Scenario ``index`` gave a Result, or ``(message, partial Result)`` for a divergence."""
        if isinstance(outcome, tuple):
            outcome = SimulationError(*outcome)
            self.failed += 1
        self.results[index] = outcome
        self.done += 1
        self.done_periods += self.periods[index]
        if self.bar:
            self.bar.update(self.done, self.done_periods, self.failed)

    def close(self) -> None:
        if self.bar:
            self.bar.close()


def _run_here(scenarios: list[Scenario], tally: _Tally) -> None:
    """One worker: the scenarios in this process, one after the other."""
    from .simulation import simulate

    for i, sc in enumerate(scenarios):
        try:
            tally.finish(i, simulate(sc, progress=False))
        except SimulationError as exc:
            tally.finish(i, (str(exc), exc.result))


def _run_pool(scenarios: list[Scenario], workers: int, models: tuple, tally: _Tally) -> None:
    """The scenarios in a pool of worker processes, results through a scratch directory."""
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
                with HeldSignals():  # a Ctrl-C raised inside the pool's submit() or wait() can hang it
                    pending = {pool.submit(_run, i, sc, outdir) for i, sc in enumerate(scenarios)}
            finally:
                if frozen:
                    gc.unfreeze()
            try:
                while pending:
                    with HeldSignals():
                        finished, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        index, path = fut.result()
                        tally.finish(index, _collect(path))
            except BaseException:
                for fut in pending:
                    fut.cancel()
                raise
    finally:
        shutil.rmtree(outdir, ignore_errors=True)
