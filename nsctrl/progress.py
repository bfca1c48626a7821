"""A one-line text progress bar for many runs (nsctrl.simulate_batch, nsctrl.study)."""

from __future__ import annotations

import sys
import time

__all__ = ["ProgressBar"]


class ProgressBar:
    """A one-line text progress bar on stderr (redrawn in place on a terminal; on anything
    else a line per tenth of the batch). ``label``, ``unit`` and ``failed`` name the job,
    its items and its failures (nsctrl.study counts runs and divergences); ``item_rate``
    adds the items per second.

    Parameters
    ----------
    total : int
        Items (runs) in the job.
    periods : int
        Sampling periods of all the items together.
    stream : file, optional
        Where to draw (default stderr).
    label, unit, failed : str
        The job's name, its items' and its failures' words.
    item_rate : bool
        Also show the items per second.
    """

    WIDTH = 24

    def __init__(self, total: int, periods: int, stream=None, *, label: str = "batch",
                 unit: str = "scenarios", failed: str = "failed", item_rate: bool = False):
        self.total, self.periods = total, periods
        self.label, self.unit, self.failed_word, self.item_rate = label, unit, failed, item_rate
        self.stream = stream if stream is not None else sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.perf_counter()
        self.shown_tenth = -1

    def update(self, done: int, periods_done: int, failed: int) -> None:
        """Show ``done`` items of ``total`` (``failed`` of them failed) and ``periods_done``
        simulated sampling periods of ``periods``."""
        elapsed = time.perf_counter() - self.t0
        tenth = 10 * done // max(self.total, 1)
        if not self.tty and tenth == self.shown_tenth and done < self.total:
            return
        self.shown_tenth = tenth
        filled = self.WIDTH * done // max(self.total, 1)
        rate = periods_done / elapsed if elapsed > 0 else 0.0
        eta = (self.periods - periods_done) / rate if rate > 0 else float("nan")
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        line = (f"{self.label} [{bar}] {done}/{self.total} {self.unit}"
                + (f" ({failed} {self.failed_word})" if failed else "")
                + (f", {done / elapsed:.1f} {self.unit}/s" if self.item_rate and elapsed > 0 else "")
                + f", {rate / 1e6:.2f} M periods/s, {elapsed:.1f} s"
                + (f", ~{eta:.1f} s left" if done < self.total and eta == eta else ""))
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the line (on a terminal)."""
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
