"""NumPy's sum of a vector fed in parts: the one mean of the metrics (``rms_null_error_rad``)
is the same number whether a run is reduced in one block (in memory) or chunk by chunk
(stored on disk)."""

from __future__ import annotations

import numpy as np


class PairwiseSum:
    """``numpy.add.reduce`` of a float64 vector of ``n`` entries fed in consecutive parts of
    any length, with NumPy's pairwise summation (blocks of 128 summed in 8 lanes, halves
    split at a multiple of 8), so the sum equals NumPy's of the whole vector bit for bit.
    A vector given whole in one part is summed by NumPy itself."""

    def __init__(self, n: int):
        self.n, self.pending, self.value = int(n), np.zeros(0), None
        self._tree = self._sum(self.n)
        self.need = next(self._tree)
        self._fed = 0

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
        part = np.asarray(part, float)
        if self._fed == 0 and len(part) == self.n:  # the whole vector: NumPy's own sum
            self._fed, self.value = self.n, float(np.add.reduce(part))
            return
        self._fed += len(part)
        self.pending = np.concatenate([self.pending, part])
        while self.value is None and len(self.pending) >= self.need:
            leaf, self.pending = self.pending[:self.need], self.pending[self.need:]
            try:
                self.need = self._tree.send(leaf)
            except StopIteration as done:
                self.value = float(done.value)
