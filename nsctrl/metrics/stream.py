"""The metrics of a run stored on disk (:class:`nsctrl.recording.Store`), read block by block.

:func:`stream_metrics` returns what :func:`nsctrl.metrics.compute_metrics` returns for the
same run in memory, bit for bit, holding one block of rows at a time: every metric is a
first or last sample, an extreme, a count, or (``rms_null_error_rad``) a mean, which is
summed here in exactly NumPy's order (:class:`PairwiseSum`). The tracking metrics of a
moving command (:func:`nsctrl.trajectory.tracking.tracking_metrics`) read the rows of the
path's window only (:func:`window_result`): their memory grows with the path, not the run.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from ..null.inside import combine_inside, inside_extremes
from .families import (final_errors, limit_summary, settled_signals, settling_band,
                       torque_metrics)
from .signals import BAND_FRACTION, disturbance_start, robot_of, run_signals

#: The signals the metric families read.
READ = ("t", "x", "x_cmd", "q", "q_cmd", "tau", "e_x")


class PairwiseSum:
    """``numpy.add.reduce`` of a float64 vector of ``n`` entries fed in consecutive parts of
    any length, with NumPy's pairwise summation (blocks of 128 summed in 8 lanes, halves
    split at a multiple of 8), so the sum equals NumPy's of the whole vector bit for bit."""

    def __init__(self, n: int):
        self.n, self.pending, self.value = int(n), np.zeros(0), None
        self._tree = self._sum(self.n)
        self.need = next(self._tree)

    def _sum(self, n: int):
        if n <= 128:
            a = yield n
            return self._leaf(a)
        half = n // 2
        half -= half % 8
        left = yield from self._sum(half)
        return left + (yield from self._sum(n - half))

    @staticmethod
    def _leaf(a: np.ndarray) -> float:
        if len(a) < 8:
            r = 0.0
            for v in a:
                r += v
            return r
        m = len(a) - len(a) % 8
        r = a[:m].reshape(-1, 8).sum(axis=0)  # lane j: a[j] + a[j + 8] + ... in order
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        for v in a[m:]:
            res += v
        return res

    def add(self, part: np.ndarray) -> None:
        """Feed the next entries."""
        self.pending = np.concatenate([self.pending, np.asarray(part, float)])
        while self.value is None and len(self.pending) >= self.need:
            leaf, self.pending = self.pending[:self.need], self.pending[self.need:]
            try:
                self.need = self._tree.send(leaf)
            except StopIteration as done:
                self.value = float(done.value)


def _block_signals(block: dict, result, robot):
    return run_signals(SimpleNamespace(**block, tracked=result.tracked,
                                       controller=result.controller), robot)


def stream_metrics(result, robot=None, floors: dict | None = None, rows: int | None = None) -> dict:
    """:func:`nsctrl.metrics.compute_metrics` of a stored Result (``result.store``), read
    from the store ``rows`` rows at a time (default: its chunk size); the same dict."""
    store, robot = result.store, robot_of(result, robot)
    N = store.rows
    blocks = (lambda: store.blocks(READ, rows)) if rows else (lambda: store.blocks(READ))
    first = _block_signals({k: store.read(k, 0, 1) for k in READ}, result, robot)
    last = _block_signals({k: store.read(k, N - 1, N) for k in READ}, result, robot)
    limits = getattr(robot, "limits", None)
    null = getattr(getattr(result, "scenario", None), "null", None)
    acc = _Accumulator(first, last, N, disturbance_start(result), limits,
                       getattr(null, "limit_margin", None), floors)
    for block in blocks():
        acc.add(_block_signals(block, result, robot))
    dt = float(store.read("t", 1, 2)[0] - first.t[0]) if N > 1 else 0.0
    return {"controller": str(result.controller), **final_errors(last), **acc.reach(),
            **acc.disturbance(), "settling_time_s": acc.settling(),
            "rms_null_error_rad": float(np.sqrt(acc.null.value / N)),
            **torque_metrics(replace(last, tau=acc.peak_tau[None, :]), limits),
            **acc.limits(dt)}


class _Accumulator:
    """The reductions of the metric families over consecutive blocks of a run."""

    def __init__(self, first, last, N, t_d, limits, limit_margin, floors):
        self.first, self.last, self.N, self.t_d = first, last, N, t_d
        self.lim, self.margin, self.floors = limits, limit_margin, floors
        self.row = 0
        self.reached = {"e_x": None, "e_o_norm": None}  # (t, peak from then on)
        self.after = None  # disturbance: [peak e_x, peak |e_o|, peaks |q_j - q_cmd_j|]
        self.outside = {}  # settling: name -> (row, t) of the last sample outside the band
        self.null = PairwiseSum(N)
        self.peak_tau = None
        self.low = self.up = self.inside = None

    def add(self, s) -> None:
        for name in self.reached:
            e = getattr(s, name)
            if e is not None:
                self._reach(name, s.t, e, getattr(self.first, name)[0])
        if self.t_d is not None:
            self._after(s)
        for name, y, y0, yf, floor in settled_signals(s, self.first, self.last, self.floors):
            out = np.flatnonzero(np.abs(y - yf) > settling_band(y0, yf, floor))
            if out.size:
                self.outside[name] = (self.row + int(out[-1]), float(s.t[out[-1]]))
        e_null = s.q_cmd[:, s.tracked] - s.q[:, s.tracked]
        self.null.add(np.sum(e_null**2, axis=1))
        self.peak_tau = _fold(np.max, self.peak_tau, np.abs(s.tau).max(axis=0))
        if self.lim is not None:
            self.low = _fold(np.min, self.low, (s.q - np.asarray(self.lim.lower, float)).min(axis=0))
            self.up = _fold(np.min, self.up, (np.asarray(self.lim.upper, float) - s.q).min(axis=0))
            if self.margin is not None:
                self.inside = combine_inside(self.inside, inside_extremes(
                    s.t, s.q, self.lim.lower, self.lim.upper, self.margin))
        self.row += len(s.t)

    def _reach(self, name, t, e, e0) -> None:
        got = self.reached[name]
        if got is None:
            hit = np.flatnonzero(e <= BAND_FRACTION * e0)
            if hit.size:
                self.reached[name] = (float(t[hit[0]]), e[hit[0]:].max())
        else:
            self.reached[name] = (got[0], _fold(np.max, got[1], e.max()))

    def _after(self, s) -> None:
        after = s.t >= self.t_d
        if not after.any():
            return
        peaks = [s.e_x[after].max(), None if s.e_o is None else s.e_o_norm[after].max(),
                 [np.abs(s.q[after, j] - s.q_cmd[after, j]).max() for j in s.tracked]]
        if self.after is None:
            self.after = peaks
        else:
            a = self.after
            self.after = [_fold(np.max, a[0], peaks[0]),
                          None if peaks[1] is None else _fold(np.max, a[1], peaks[1]),
                          [_fold(np.max, x, y) for x, y in zip(a[2], peaks[2])]]

    def reach(self) -> dict:
        def pair(v):
            return (None, None) if v is None else (v[0], float(v[1]))
        m = dict(zip(("reach_time_s", "peak_work_deviation_after_reach_m"), pair(self.reached["e_x"])))
        if self.first.e_o is not None:
            m["orientation_reach_time_s"], m["peak_orientation_deviation_after_reach_rad"] = \
                pair(self.reached["e_o_norm"])
        return m

    def disturbance(self) -> dict:
        if self.t_d is None:
            return {}
        a, names = self.after, self.first.q_names
        m = {"disturbance_start_s": self.t_d,
             "peak_work_deviation_after_disturbance_m": None if a is None else float(a[0])}
        if self.first.e_o is not None:
            m["peak_orientation_deviation_after_disturbance_rad"] = None if a is None else float(a[1])
        m["peak_joint_deviation_after_disturbance_rad"] = {
            names[j]: None if a is None else float(a[2][i]) for i, j in enumerate(self.first.tracked)}
        return m

    def settling(self) -> dict:
        out = {}
        for name, *_ in settled_signals(self.first, self.first, self.last, self.floors):
            got = self.outside.get(name)
            out[name] = 0.0 if got is None else (None if got[0] == self.N - 1 else got[1])
        return out

    def limits(self, dt: float) -> dict:
        if self.lim is None:
            return {}
        return limit_summary(self.low, self.up, self.first.q_names, self.inside, dt)


def _fold(op, a, b):
    """op (np.max, np.min) of a running value and a new one, elementwise (a None: b)."""
    return b if a is None else op(np.stack([np.asarray(a), np.asarray(b)]), axis=0)


def window_result(result, span: tuple[float, float]):
    """The rows of a stored Result with span[0] <= t <= span[1], in memory (a Result like
    ``result`` without its store): for the tracking metrics of a moving command."""
    t = result.t
    lo, hi = int(np.searchsorted(t, span[0], "left")), int(np.searchsorted(t, span[1], "right"))
    rows = {k: result.store.read(k, lo, hi) for k in result.store.shapes}
    return replace(result, **rows, store=None)
