"""The metrics of a run stored on disk (:class:`nsctrl.recording.Store`), read block by block.

:func:`stream_metrics` returns what :func:`nsctrl.metrics.compute_metrics` returns for the
same run in memory, bit for bit, holding one block of rows at a time: both reduce the run
with :func:`nsctrl.metrics.reductions.run_metrics` (in memory in one block). The tracking
metrics of a moving command (:func:`nsctrl.trajectory.tracking.tracking_metrics`) read the
rows of the path's window only (:func:`window_result`): their memory grows with the path,
not the run.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from .reductions import run_metrics
from .signals import disturbance_start, robot_of, run_signals

#: The signals the metric families read.
READ = ("t", "x", "x_cmd", "q", "q_cmd", "tau", "e_x")


def _block_signals(block: dict, result, robot):
    return run_signals(SimpleNamespace(**block, tracked=result.tracked,
                                       controller=result.controller), robot)


def stream_metrics(result, robot=None, floors: dict | None = None, rows: int | None = None) -> dict:
    """:func:`nsctrl.metrics.compute_metrics` of a stored Result (``result.store``), read
    from the store ``rows`` rows at a time (default: its chunk size); the same dict."""
    store, robot = result.store, robot_of(result, robot)
    N = store.rows
    blocks = store.blocks(READ, rows) if rows else store.blocks(READ)
    first = _block_signals({k: store.read(k, 0, 1) for k in READ}, result, robot)
    last = _block_signals({k: store.read(k, N - 1, N) for k in READ}, result, robot)
    null = getattr(getattr(result, "scenario", None), "null", None)
    dt = float(store.read("t", 1, 2)[0] - first.t[0]) if N > 1 else 0.0
    return run_metrics(str(result.controller), first, last, N,
                       (_block_signals(b, result, robot) for b in blocks),
                       disturbance_start(result), dt, getattr(robot, "limits", None),
                       getattr(null, "limit_margin", None), floors)


def window_result(result, span: tuple[float, float]):
    """The rows of a stored Result with span[0] <= t <= span[1], in memory (a Result like
    ``result`` without its store): for the tracking metrics of a moving command."""
    t = result.t
    lo, hi = int(np.searchsorted(t, span[0], "left")), int(np.searchsorted(t, span[1], "right"))
    rows = {k: result.store.read(k, lo, hi) for k in result.store.shapes}
    return replace(result, **rows, store=None)
