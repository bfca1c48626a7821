"""The suite on every core (``make test``: pytest-xdist), without the workers disturbing
each other or the real-time tests.

* One BLAS thread per process: each worker (and each process a test starts) would
  otherwise start one BLAS thread per core, and two workers on two cores oversubscribe
  them (measured here: the suite without the Franka tests 289 s with the default threads,
  249 s with one).
* :class:`Exclusive`: a test marked ``exclusive`` (the Franka runs of tests/test_franka.py,
  1 kHz against franka-sim, which abort after 20 lost cycles) runs with the machine to
  itself: it waits until the test running on any other worker has finished, and no
  worker starts another until it is done. Each test holds a shared lock, an exclusive
  test the exclusive one (``fcntl.flock`` on files named by xdist's run id, shared by the
  run's workers only), with a turnstile so that waiting exclusive tests are not starved.
  Consecutive exclusive tests on a worker (an ``xdist_group`` of them) hold the lock as one
  block: between two of them the other worker would otherwise run one test alone each
  time, and the next waits for it. Without xdist nothing is locked.
* :func:`order`: under xdist the exclusive tests come first, then a few short ones, then the
  ``slow`` ones, then the rest (each in its collection order), and xdist's reordering of
  groups by size is off: the exclusive block starts while the other worker runs its first,
  short tests (not within a long one it would have to wait for), and the long tests start
  early instead of being the last a worker takes while the other has nothing left.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import uuid
from contextlib import ExitStack, contextmanager
from pathlib import Path

import pytest

BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread(config) -> None:
    """On the xdist controller (before it starts the workers, which inherit it): one BLAS
    thread per process unless the environment says otherwise."""
    for name in BLAS_THREADS:
        os.environ.setdefault(name, "1")


def lock_files(run_id: str) -> tuple[Path, Path]:
    """The turnstile and the machine lock of the xdist run ``run_id``."""
    base = Path(tempfile.gettempdir()) / f"nsctrl-xdist-{run_id}"
    return base.with_suffix(".turn"), base.with_suffix(".lock")


@contextmanager
def _locked(path: Path, mode: int):
    with open(path, "a+") as f:
        fcntl.flock(f, mode)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _exclusive(item) -> bool:
    return item is not None and item.get_closest_marker("exclusive") is not None


class Exclusive:
    """The pytest plugin (registered on xdist workers): see the module's docstring."""

    def __init__(self, run_id: str):
        self.turnstile, self.machine = lock_files(run_id)
        self.block: ExitStack | None = None  # the exclusive lock, held across consecutive tests

    def _shared(self) -> ExitStack:
        """The shared lock, taken through the turnstile (which waits while an exclusive test
        waits) and held after it is passed."""
        held = ExitStack()
        with _locked(self.turnstile, fcntl.LOCK_EX):
            held.enter_context(_locked(self.machine, fcntl.LOCK_SH))
        return held

    def _exclusive_block(self) -> ExitStack:
        held = ExitStack()
        held.enter_context(_locked(self.turnstile, fcntl.LOCK_EX))
        held.enter_context(_locked(self.machine, fcntl.LOCK_EX))
        return held

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        if not _exclusive(item):
            with self._shared():
                yield
            return
        if self.block is None:
            self.block = self._exclusive_block()
        try:
            yield
        finally:
            if not _exclusive(nextitem):
                self.block.close()
                self.block = None

    def pytest_sessionfinish(self, session):
        if self.block is not None:
            self.block.close()
            self.block = None


#: Short tests (neither exclusive nor slow nor of a group: a group is one unit, run whole) put
#: right after the exclusive ones: the other worker's first units (xdist hands each worker two
#: at the start), so that the exclusive block does not wait for a long one.
SHORT_FIRST = 4


def order(items) -> None:
    """Exclusive tests first, then :data:`SHORT_FIRST` short ones, then the ``slow`` ones, then
    the rest, each in collection order (the sort is stable)."""
    def rank(item):
        return 0 if _exclusive(item) else 2 if item.get_closest_marker("slow") else 3

    short = [item for item in items if rank(item) == 3 and item.get_closest_marker("xdist_group") is None]
    first = {id(item) for item in short[:SHORT_FIRST]}
    items.sort(key=lambda item: 1 if id(item) in first else rank(item))


class Controller:
    """The xdist controller's part: it names the run (so that it can remove the run's lock
    files when the workers are done) and turns xdist's reordering of groups off."""

    def __init__(self, config):
        if config.getoption("testrunuid", None) is None:
            config.option.testrunuid = uuid.uuid4().hex
        self.run_id = config.option.testrunuid
        config.option.loadscopereorder = False

    def pytest_unconfigure(self, config):
        for path in lock_files(self.run_id):
            path.unlink(missing_ok=True)


class Worker:
    """A worker's ordering of its collection (the same on every worker, as xdist requires)."""

    def pytest_collection_modifyitems(self, items):
        order(items)


def register(config) -> None:
    """Set up the above for a run (called from conftest's ``pytest_configure``)."""
    worker = getattr(config, "workerinput", None)
    if worker is not None:
        config.pluginmanager.register(Exclusive(worker["testrunuid"]), "nsctrl-exclusive")
        config.pluginmanager.register(Worker(), "nsctrl-order")
    elif getattr(config.option, "numprocesses", None):
        one_blas_thread(config)
        config.pluginmanager.register(Controller(config), "nsctrl-xdist-controller")
