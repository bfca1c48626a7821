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
  Without xdist nothing is locked.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import pytest

BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread(config) -> None:
    """On the xdist controller (before it starts the workers, which inherit it): one BLAS
    thread per process unless the environment says otherwise."""
    if getattr(config.option, "numprocesses", None) and not hasattr(config, "workerinput"):
        for name in BLAS_THREADS:
            os.environ.setdefault(name, "1")


@contextmanager
def _locked(path: Path, mode: int):
    with open(path, "a+") as f:
        fcntl.flock(f, mode)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


class Exclusive:
    """The pytest plugin (registered on xdist workers): see the module's docstring."""

    def __init__(self, run_id: str):
        base = Path(tempfile.gettempdir()) / f"nsctrl-xdist-{run_id}"
        self.turnstile, self.machine = base.with_suffix(".turn"), base.with_suffix(".lock")

    @contextmanager
    def holding(self, exclusive: bool):
        if exclusive:
            with _locked(self.turnstile, fcntl.LOCK_EX), _locked(self.machine, fcntl.LOCK_EX):
                yield
            return
        with _locked(self.turnstile, fcntl.LOCK_EX):  # waits while an exclusive test waits
            f = open(self.machine, "a+")
            fcntl.flock(f, fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        with self.holding(item.get_closest_marker("exclusive") is not None):
            yield


def register(config) -> None:
    """Set up the above for a run (called from conftest's ``pytest_configure``)."""
    one_blas_thread(config)
    worker = getattr(config, "workerinput", None)
    if worker is not None:
        config.pluginmanager.register(Exclusive(worker["testrunuid"]), "nsctrl-exclusive")
