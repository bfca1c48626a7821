"""Recording of a run's signals: every row in memory, or written to disk chunk by chunk.

The compiled loop (``csrc/loop.c``) records rows r = ceil(k / record_every) into the
``rec_*`` arrays, which hold rows ``rec_row0 ..``: all of them at once (:class:`Recorder`
without a store, the default of :func:`nsctrl.simulate`), or one chunk of ``chunk_rows``
rows that is turned into the :class:`~nsctrl.simulation.Result`'s signals and appended to
a :class:`Store` (one raw float64 file per signal) each time it is full. A stored run holds
one chunk in memory whatever its duration; its Result's arrays are read-only memory maps of
the store's files, read lazily. The signals of a row do not depend on the chunk it came in
(every derived signal is computed row by row), so a stored run's arrays equal the in-memory
run's bit for bit.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

__all__ = ["CHUNK_ROWS", "PREVIEW_POINTS", "Recorder", "Store", "check_chunk_rows", "derive"]

#: Rows of a chunk written to disk at a time (a recording of more rows is stored by the CLI).
CHUNK_ROWS = 50_000
#: Rows of a stored run kept in memory for its figures (evenly spaced, the last one too).
PREVIEW_POINTS = 20_000


def check_chunk_rows(chunk_rows) -> int:
    """``chunk_rows`` as an int >= 1, else a ValueError naming it."""
    if isinstance(chunk_rows, bool) or not isinstance(chunk_rows, (int, np.integer)) or chunk_rows < 1:
        raise ValueError(f"chunk_rows must be a whole number of rows >= 1, got {chunk_rows!r}")
    return int(chunk_rows)


def derive(scenario, ctrl, plant, vec, rec, rows: int) -> dict[str, np.ndarray]:
    """The Result's signals of the first ``rows`` rows of the raw ``rec`` arrays (t, q, dq,
    tau, s, y, q_meas, dq_meas): y and s unpacked by the law's layout (views), the tip
    command x_cmd (m), the points for drawing (m) and the plant's disturbance torque tau_ext
    (N m) at the samples; q_meas and dq_meas only with noise. Row by row: a chunk's signals
    are the rows of the whole run's."""
    lib = ctrl.model.lib
    y, s = lib.unpack(ctrl.law, "y", rec["y"][:rows]), lib.unpack(ctrl.law, "s", rec["s"][:rows])
    q, t = rec["q"][:rows], rec["t"][:rows]
    d = len(scenario.work.x_cmd)
    finite = bool(np.all(np.isfinite(q)))
    points = plant.points_along(q) if finite else np.full((rows, scenario.n + 1, d), np.nan)
    x_cmd = (np.broadcast_to(np.asarray(scenario.work.x_cmd, float), (rows, d)).copy()
             if vec.command.constant else vec.command.position(t))
    tau_ext = np.zeros_like(q)
    if np.any(vec.d) and finite:  # what the plant received at the samples
        tau_ext = plant.lib.function("disturbance", vec.p_plant, vec.d).map(t[:, None], q)
    out = {"t": t, "q": q, "dq": rec["dq"][:rows], "tau": rec["tau"][:rows], "x": y["x"],
           "e_x": y["e_x"], "xd": y["xd"], "x_cmd": x_cmd, "q_cmd": y["q_cmd"],
           "xdd_dis_hat": y["xdd_dis_hat"], "tau_dis_hat": y["tau_dis_hat"],
           "qdd_ref_work": y["qdd_ref_work"], "qdd_ref_null": y["qdd_ref_null"],
           "qdd_dis_hat": y["qdd_dis_hat"], "z": s["z"] if "z" in s else np.zeros_like(q),
           "cond_JJT": y["cond_JJT"][:, 0], "tau_ext": tau_ext, "state": rec["s"][:rows],
           "points": points}
    out.update({k: rec[k][:rows] for k in ("q_meas", "dq_meas") if len(rec[k])})
    return out


class Store:
    """A run's signals on disk: ``<name>.f8`` (raw float64, C order, rows appended) per
    signal and ``index.json`` (rows, each signal's shape after the first axis).

    Parameters
    ----------
    directory : path
        Where the files go (made if missing; the caller owns and removes it).
    total_rows : int
        The rows the run records when it completes (for the preview's spacing).
    preview_points : int
        Rows kept in memory for figures (:attr:`preview`): every ``ceil(total_rows /
        preview_points)``-th and the last.
    """

    def __init__(self, directory, total_rows: int, preview_points: int = PREVIEW_POINTS):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.rows, self.shapes, self._files = 0, {}, {}
        self.step = max(1, -(-int(total_rows) // max(1, int(preview_points))))
        self._preview: dict[str, list] = {}
        self._last: dict[str, np.ndarray] = {}
        self.finite = True  # all q recorded so far finite (else points NaN, tau_ext 0: derive)
        self.write_s = 0.0  # time spent deriving and writing chunks, s

    def path(self, name: str) -> Path:
        return self.directory / f"{name}.f8"

    def append(self, signals: dict[str, np.ndarray]) -> None:
        """Append the rows of one chunk (each signal (m, ...) float64) to the files."""
        m = len(signals["t"])
        if m == 0:
            return
        self.finite &= bool(np.all(np.isfinite(signals["q"])))
        keep = np.arange(-self.rows % self.step, m, self.step)
        for name, a in signals.items():
            if name not in self._files:
                self.shapes[name] = tuple(a.shape[1:])
                self._files[name] = open(self.path(name), "wb")
            np.ascontiguousarray(a, dtype=float).tofile(self._files[name])
            parts = self._preview.setdefault(name, [])
            if keep.size or not parts:  # at most preview_points rows (an empty part only first)
                parts.append(a[keep].copy())
            self._last[name] = a[-1:].copy()
        self.rows += m

    def close(self) -> None:
        """Close the files (and write ``index.json``); when a non-finite q was recorded,
        points become NaN and tau_ext zero everywhere, as for a run in memory."""
        for fh in self._files.values():
            fh.close()
        self._files = {}
        if not self.finite:
            for name, fill in (("points", np.nan), ("tau_ext", 0.0)):
                if name in self.shapes:
                    self._rewrite(name, fill)
        (self.directory / "index.json").write_text(json.dumps(
            {"rows": self.rows, "shapes": {k: list(v) for k, v in self.shapes.items()}}))

    def _rewrite(self, name: str, fill: float) -> None:
        block = np.full((min(self.rows, CHUNK_ROWS), *self.shapes[name]), fill)
        with open(self.path(name), "wb") as fh:
            for lo in range(0, self.rows, len(block)):
                block[:self.rows - lo].tofile(fh)
        for part in self._preview[name]:
            part[...] = fill
        self._last[name][...] = fill

    def array(self, name: str) -> np.ndarray:
        """A signal, all rows: a read-only memory map of its file (nothing read until used)."""
        shape = (self.rows, *self.shapes[name])
        if self.rows == 0:
            return np.zeros(shape)
        return np.memmap(self.path(name), dtype=float, mode="r", shape=shape)

    def blocks(self, names, rows: int = CHUNK_ROWS):
        """The signals ``names`` in blocks of ``rows`` rows, read from the files (in memory,
        one block at a time; not memory-mapped): dicts of arrays, in order."""
        for lo in range(0, self.rows, rows):
            m = min(rows, self.rows - lo)
            yield {name: self.read(name, lo, lo + m) for name in names}

    def read(self, name: str, lo: int, hi: int) -> np.ndarray:
        """Rows lo .. hi-1 of a signal, read into memory."""
        tail = self.shapes[name]
        width = int(np.prod(tail, dtype=int))
        a = np.fromfile(self.path(name), dtype=float, count=(hi - lo) * width, offset=lo * width * 8)
        return a.reshape(hi - lo, *tail)

    def preview(self) -> dict[str, np.ndarray]:
        """Every ``step``-th row of each signal and the last row, in memory (for figures)."""
        out = {}
        for name, parts in self._preview.items():
            a = np.concatenate(parts)
            if (self.rows - 1) % self.step:
                a = np.concatenate([a, self._last[name]])
            out[name] = a
        return out

    def nbytes(self) -> int:
        """Bytes of the signal files."""
        return sum(os.path.getsize(self.path(n)) for n in self.shapes)


class Recorder:
    """The ``rec_*`` arrays of the compiled loop and where their rows go.

    Without a store, one set of arrays for every row (``capacity`` = the run's rows). With
    one, arrays of ``chunk_rows + 1`` rows: each C call covers instants whose rows lie in
    ``row0 .. row0 + chunk_rows`` (:meth:`limit`); when the chunk is full it is derived
    (``derive(rec, rows)``) and appended to the store, and reused from row 0 again.
    """

    def __init__(self, rec: dict[str, np.ndarray], total_rows: int, derive_rows, store=None,
                 chunk_rows: int | None = None, last: int = 1 << 62):
        self.rec, self.total, self.derive, self.store = rec, total_rows, derive_rows, store
        self.chunk = total_rows if store is None else chunk_rows
        self.row0, self.last = 0, last  # last: the final instant (n_periods)

    def limit(self, record_every: int) -> int:
        """The first instant whose row is outside the present chunk (a C call ends before)."""
        return (self.row0 + self.chunk) * record_every if self.store is not None else 1 << 62

    def after_call(self, k: int, record_every: int) -> None:
        """After a call that reached instant k (not past the last): write the chunk if full."""
        if self.store is not None and self.limit(record_every) <= k <= self.last:
            t0 = time.perf_counter()
            self.store.append(self.derive(self.rec, self.chunk))
            self.row0 += self.chunk
            self.store.write_s += time.perf_counter() - t0

    def finish(self, kept: int) -> dict[str, np.ndarray]:
        """The Result's signals of the first ``kept`` rows (memory maps when stored)."""
        if self.store is None or kept == 0:
            return self.derive(self.rec, kept)
        t0 = time.perf_counter()
        if kept > self.row0:
            self.store.append(self.derive(self.rec, kept - self.row0))
        self.store.close()
        self.store.write_s += time.perf_counter() - t0
        return {name: self.store.array(name) for name in self.store.shapes}

    def last_q(self, kept: int) -> np.ndarray:
        """q of row kept - 1 (the last recorded)."""
        if self.store is None or kept == 0:
            return self.rec["q"][kept - 1]
        return self.store.read("q", kept - 1, kept)[0]
