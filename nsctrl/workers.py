"""How worker processes are started (nsctrl.simulate_batch, nsctrl.study's process pool)."""

from __future__ import annotations

import multiprocessing
import os

__all__ = ["start_method"]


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
