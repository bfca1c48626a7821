"""Where a study's tasks run: all local cores, or a Dask ``distributed`` cluster.

Both take the tasks one by one from an iterator, keep a few of them per worker in
flight (so memory holds a bounded number of results, whatever the study's size) and
yield ``(task, (rows, seconds))`` as each finishes, in the order they finish.

- :class:`LocalExecutor`: a process pool as :func:`nsctrl.simulate_batch` uses one
  (forked where possible, the garbage collector frozen across the fork, the arm
  libraries loaded once per worker, by nsctrl.Robot); the study's
  :class:`~nsctrl.study.plan.Base` goes to each worker once, when it starts, and a
  task carries only its runs' scenarios. A worker that dies (killed, out of memory) breaks the pool: the pool is started
  anew and the tasks that had not come back are sent again, up to
  ``MAX_RESTARTS`` times. With one worker, the tasks run in this process.
- :class:`DaskExecutor`: ``distributed.Client`` on a running scheduler
  (``tcp://HOST:PORT``), on a ``LocalCluster`` it starts (``"local"``: one
  single-threaded worker process per core, or ``workers``; every server of it on
  127.0.0.1, its dashboard on a free port), or on a client given by
  the caller. The workers need nsctrl (and the compiled arm libraries, which they
  build on first use) installed. Dask itself sends the tasks of a worker that died
  to the others (``distributed.scheduler.allowed-failures`` times).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Iterable, Iterator

from ..workers import POLL_S, HeldSignals
from . import runner

__all__ = ["Task", "tasks", "LocalExecutor", "DaskExecutor", "StudyFailed", "IN_FLIGHT"]

#: Tasks in flight per worker.
IN_FLIGHT = 2
#: Times the local pool is started anew after a worker died, per study.
MAX_RESTARTS = 3


@dataclass(frozen=True)
class Task:
    """Runs ``start`` .. ``stop - 1`` of the study: ``runs`` (design Runs, for the table)
    and ``work``, what a worker gets: (index, validated Scenario) pairs."""

    start: int
    stop: int
    runs: tuple
    work: tuple


def tasks(prepared, missing, slots: int) -> Iterator[Task]:
    """The missing runs, in order, in tasks of consecutive runs of about ``task_periods``
    sampling periods, and at least 4 tasks per slot where the study has the runs for it
    (so that the last tasks do not leave workers idle)."""
    missing = list(missing)
    if not missing:
        return
    periods = prepared.periods
    target = max(1, min(prepared.study.task_periods, int(periods[missing].sum()) // (4 * slots)))

    def task(group):
        return Task(group[0], group[-1] + 1, tuple(prepared.design.run(j) for j in group),
                    tuple((j, prepared.scenarios[j]) for j in group))

    group: list[int] = []
    size = 0
    for i in missing:
        if group and (i != group[-1] + 1 or size >= target):
            yield task(group)
            group, size = [], 0
        group.append(i)
        size += int(periods[i])
    yield task(group)


class StudyFailed(RuntimeError):
    """The study could not finish: its tasks kept losing their workers, or a worker
    raised an error that is not a finding about a run. The parts written so far are
    kept: ``--resume`` finishes the rest."""


def _failed(task: Task, exc: Exception) -> StudyFailed:
    """A worker's error that is no finding about a run (a divergence is one: it is a row)."""
    return StudyFailed(f"runs {task.start}-{task.stop - 1}: {type(exc).__name__}: {exc}")


class LocalExecutor:
    """All local cores (``workers``, default ``os.cpu_count()``)."""

    kind = "local"

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        self.pool = None
        self.restarts = 0

    @property
    def slots(self) -> int:
        return self.workers

    def describe(self) -> dict:
        return {"kind": self.kind, "workers": self.workers, "restarts": self.restarts}

    def _start(self, base, robots):
        from ..workers import start_method

        ctx = multiprocessing.get_context(start_method())
        self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx,
                                        initializer=runner.init_worker, initargs=(base, robots))
        return ctx.get_start_method() == "fork"

    def run(self, base, tasks: Iterable, robots: tuple) -> Iterator:
        if self.workers == 1:
            for task in tasks:
                try:
                    result = runner.run_task(base, task.work)
                except Exception as exc:
                    raise _failed(task, exc) from exc
                yield task, result
            return
        todo = iter(tasks)
        retry: deque = deque()  # tasks of a broken pool, sent again first
        pending: dict = {}
        while True:
            try:
                with HeldSignals():  # a Ctrl-C recorded meanwhile raises on leaving
                    self._fill(pending, retry, todo, base, robots)
                    if not pending:
                        return
                    done, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        raise
                    except Exception as exc:
                        raise _failed(pending[fut], exc) from exc
                    yield pending.pop(fut), result
            except BrokenProcessPool:
                self.restarts += 1
                if self.restarts > MAX_RESTARTS:
                    raise StudyFailed(f"the local pool lost a worker {self.restarts} times "
                                      "(killed, or out of memory)") from None
                retry.extendleft(sorted(pending.values(), key=lambda t: t.start, reverse=True))
                pending.clear()
                self.close(now=True)

    def _fill(self, pending: dict, retry: deque, todo, base, robots) -> None:
        """Submit tasks (those to send again first) until IN_FLIGHT per worker are pending."""
        if self.pool is None:
            fork = self._start(base, robots)
            if fork:  # the workers start at the first submit: keep them off the inherited heap
                gc.freeze()
        try:
            while len(pending) < IN_FLIGHT * self.workers:
                task = retry.popleft() if retry else next(todo, None)
                if task is None:
                    return
                try:
                    fut = self.pool.submit(runner.run_task_in_pool, task.work)
                except BrokenProcessPool:
                    retry.appendleft(task)
                    raise
                pending[fut] = task
        finally:
            gc.unfreeze()

    def close(self, now: bool = False) -> None:
        """Shut the pool down; ``now``: end the workers at once (running tasks are
        abandoned: their runs stay missing)."""
        pool, self.pool = self.pool, None
        if pool is None:
            return
        with HeldSignals():  # a second Ctrl-C waits until the pool is shut
            if now:
                for proc in dict(pool._processes or {}).values():  # no public way before Python 3.14
                    if proc.is_alive():
                        proc.terminate()
            pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """A Dask ``distributed`` cluster: ``scheduler`` ``"tcp://HOST:PORT"`` or ``"local"``,
    or an existing ``client`` (left open by :meth:`close`)."""

    kind = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None, client=None,
                 timeout: float = 10.0):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ValueError("the Dask executor needs dask[distributed]: pip install 'nsctrl[study]'") \
                from None
        self.cluster, self.own_client = None, client is None
        if client is None:
            if scheduler == "local":
                self.cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                            processes=True, host="127.0.0.1",
                                            dashboard_address="127.0.0.1:0",
                                            preload=["nsctrl.study.quiet"])
                client = Client(self.cluster)
            else:
                try:
                    client = Client(scheduler, timeout=timeout)
                except (OSError, TimeoutError) as exc:
                    raise ValueError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        self.client = client
        self.scheduler = client.scheduler.address

    @property
    def slots(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def describe(self) -> dict:
        import distributed

        return {"kind": self.kind, "scheduler": "local" if self.cluster else self.scheduler,
                "workers": len(self.client.nthreads()), "threads": self.slots,
                "distributed": distributed.__version__}

    def run(self, base, tasks: Iterable, robots: tuple) -> Iterator:
        from distributed import as_completed

        todo = iter(tasks)
        futures: dict = {}
        flow = as_completed()

        def submit():
            limit = IN_FLIGHT * self.slots  # asks the scheduler: once a round
            while len(futures) < limit:
                task = next(todo, None)
                if task is None:
                    return
                fut = self.client.submit(runner.run_task, base, task.work, pure=False,
                                         key=f"nsctrl-study-{task.start}-{os.urandom(4).hex()}")
                futures[fut] = task
                flow.add(fut)

        submit()
        try:
            for fut in flow:
                task = futures.pop(fut)
                try:
                    result = fut.result()
                except Exception as exc:
                    raise _failed(task, exc) from exc
                fut.release()
                yield task, result
                submit()
        finally:
            if futures:
                self.client.cancel(list(futures))

    def close(self, now: bool = False) -> None:
        """Close what this executor opened (its tasks were cancelled when ``run`` ended)."""
        if self.own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
