"""The Ctrl-C that hung a study in CI, made to land on purpose (tests of nsctrl.study and
nsctrl.simulate_batch): inside ``concurrent.futures.wait()``, just after it took every pending
future's lock. Raised there, the KeyboardInterrupt left the locks held and the pool's
shutdown (or the interpreter's exit) waited for them forever; nsctrl holds the signal back
until it is out of the pool's machinery (nsctrl.workers.HeldSignals)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

#: Prepended to a child's script: SIGINT to itself inside wait(), once, when ``ready()``
#: (defined by the script) first returns True.
PATCH = """
import os, signal
from concurrent.futures import _base

_armed = [True]

def _enter(self):
    for future in self.futures:
        future._condition.acquire()
    if _armed[0] and ready():
        _armed[0] = False
        os.kill(os.getpid(), signal.SIGINT)

_base._AcquireFutures.__enter__ = _enter
"""


def run_interrupted(script: str, *args, cwd, what: str) -> tuple[int, str]:
    """Run ``PATCH + script`` in a new interpreter; (exit code, stderr). A hang fails the test
    (after 120 s; the runs take a few seconds)."""
    proc = subprocess.Popen([sys.executable, "-c", PATCH + script, *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # its pool workers killed with it on a hang
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail(f"{what} hung after a SIGINT inside the pool's wait()")
    return proc.returncode, err
