"""How worker processes are started, and how a Ctrl-C is held back where raising it would
leave things broken (nsctrl.simulate_batch, nsctrl.study's process pool, nsctrl.io)."""

from __future__ import annotations

import os
import signal
import threading

__all__ = ["start_method", "HeldSignals", "POLL_S"]

#: Seconds between a pool loop's looks at a held-back SIGINT or SIGTERM.
POLL_S = 0.1


def start_method() -> str:
    """``fork`` where the platform has it and no other Python thread runs (forking a
    threaded process can deadlock the child), else ``forkserver`` or ``spawn``;
    ``NSCTRL_BATCH_START`` overrides it."""
    import multiprocessing  # here: nsctrl.io imports this module for HeldSignals alone

    env = os.environ.get("NSCTRL_BATCH_START")
    if env:
        return env
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


class HeldSignals:
    """SIGINT and SIGTERM held back while this (main) thread is inside the process pool's
    machinery, and acted on when it is out of it.

    A handler's exception (KeyboardInterrupt) raised inside ``concurrent.futures.wait`` or
    ``submit`` can leave a future's lock held; the pool's manager thread then waits for that
    lock forever, and so do ``shutdown`` and the interpreter's exit (a Ctrl-C hung a study
    in CI this way: tests/test_study_run.py shows it). Raised between ``mkstemp`` and the
    assignment of its name, it would leave a temporary file behind
    (:func:`nsctrl.io.atomic_path`). Between :meth:`hold` and
    :meth:`release` a signal is only recorded; :meth:`release` puts the handlers back and
    calls the recorded signal's own handler, so it raises where no lock is held. Signals
    with no Python handler (ignored, or the default action) are left as they are, and so
    is everything off the main thread, where handlers cannot be set. Used as ``with
    HeldSignals():`` (or :meth:`hold` / :meth:`release` around the block)."""

    def __init__(self):
        self.handlers: dict = {}
        self.caught: list[int] = []

    def __enter__(self) -> "HeldSignals":
        self.hold()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def _record(self, signum, frame):
        self.caught.append(signum)

    def hold(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            if callable(signal.getsignal(sig)):
                self.handlers[sig] = signal.signal(sig, self._record)

    def release(self, act: bool = True) -> None:
        """Put the handlers back and call the recorded signal's (not when ``act`` is false:
        an exception already ending the block is not replaced by the signal's)."""
        handlers, self.handlers = self.handlers, {}
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        caught, self.caught[:] = self.caught[:1], []
        if caught and act:
            handlers[caught[0]](caught[0], None)
