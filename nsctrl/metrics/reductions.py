"""The metrics of one run reduced block by block: one implementation for a run in memory
(one block, :func:`nsctrl.metrics.compute_metrics`) and a run stored on disk (its chunks,
:func:`nsctrl.metrics.stream.stream_metrics`).

Every metric is a first or last sample (:func:`~nsctrl.metrics.families.final_errors`), an
extreme, a count, or (``rms_null_error_rad``) a mean summed in NumPy's order
(:class:`~nsctrl.metrics.pairwise.PairwiseSum`), so the result does not depend on how the
run is cut into blocks, bit for bit. Times s, work-space positions m, orientations and
joint quantities rad, torques N m.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..null.inside import combine_inside, inside_extremes
from .families import (final_errors, limit_summary, settled_signals, settling_band,
                       torque_metrics)
from .pairwise import PairwiseSum
from .signals import BAND_FRACTION, RunSignals


def run_metrics(controller: str, first: RunSignals, last: RunSignals, rows: int, blocks,
                t_d: float | None, dt: float, limits=None, limit_margin=None,
                floors: dict | None = None) -> dict:
    """The metrics dict of :func:`nsctrl.metrics.compute_metrics`, family by family.

    Parameters
    ----------
    controller : str
        The run's controller.
    first, last : RunSignals
        Signals holding the run's first and last samples (the whole run will do).
    rows : int
        The run's number of samples N.
    blocks : iterable of RunSignals
        The run's samples in order, in consecutive blocks of any length.
    t_d : float or None
        The disturbances' earliest start, s (None: no ``[disturbance]``).
    dt : float
        The sample spacing, s (0.0 for one sample).
    limits, limit_margin, floors
        As for :meth:`Reductions.__init__`.
    """
    red = Reductions(first, last, rows, t_d, limits, limit_margin, floors)
    for block in blocks:
        red.add(block)
    return {"controller": controller, **final_errors(last), **red.reach(), **red.disturbance(),
            "settling_time_s": red.settling(), "rms_null_error_rad": red.rms_null_error(),
            **torque_metrics(replace(last, tau=red.peak_tau[None, :]), limits),
            **red.limits(dt)}


class Reductions:
    """The reductions of the metric families over consecutive blocks of one run.

    Parameters
    ----------
    first, last : RunSignals
        Signals holding the run's first and last samples.
    rows : int
        The run's number of samples N.
    t_d : float or None
        The disturbances' earliest start, s (:func:`~nsctrl.metrics.signals.disturbance_start`).
    limits : JointLimits or None
        The joints' limits (:class:`~nsctrl.construction.JointLimits`).
    limit_margin : float or array or None
        The ``[null] limit_margin``, rad.
    floors : dict of str to float, optional
        The smallest half-width of a settling band by signal name, m or rad.
    """

    def __init__(self, first, last, rows, t_d, limits=None, limit_margin=None, floors=None):
        self.first, self.last, self.N, self.t_d = first, last, rows, t_d
        self.lim, self.margin, self.floors = limits, limit_margin, floors
        self.row = 0
        self.reached = {"e_x": None, "e_o_norm": None}  # (t, peak from then on)
        self.after = None  # disturbance: [peak e_x, peak |e_o|, peaks |q_j - q_cmd_j|]
        self.outside = {}  # settling: name -> (row, t) of the last sample outside the band
        self.null = PairwiseSum(rows)
        self.peak_tau = None
        self.low = self.up = self.inside = None

    def add(self, s: RunSignals) -> None:
        """Reduce the next block of samples."""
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
        """When the task error first came within 2 % of its start, and how far it strayed after.

        Returns
        -------
        dict
            ``reach_time_s`` : float or None, s
                First sample time with ``e_x(t) <= 0.02 e_x(0)``; None if never.
            ``peak_work_deviation_after_reach_m`` : float or None, m
                ``max e_x(t)`` over the samples from the reach time on; None if never
                reached.
            ``orientation_reach_time_s``, ``peak_orientation_deviation_after_reach_rad`` (pose)
                The same for ``|e_o|``, s and rad.
        """
        def pair(v):
            return (None, None) if v is None else (v[0], float(v[1]))
        m = dict(zip(("reach_time_s", "peak_work_deviation_after_reach_m"), pair(self.reached["e_x"])))
        if self.first.e_o is not None:
            m["orientation_reach_time_s"], m["peak_orientation_deviation_after_reach_rad"] = \
                pair(self.reached["e_o_norm"])
        return m

    def disturbance(self) -> dict:
        """The largest deviations from the disturbances' earliest start t_d on; empty when
        the scenario has no ``[disturbance]``.

        Returns
        -------
        dict
            ``disturbance_start_s`` : float, s
                When the scenario has a ``[disturbance]`` (a tip force or joint torques, even
                of zero amplitude): the earliest start t_d of its loads.
            ``peak_work_deviation_after_disturbance_m`` : float or None, m
                ``max e_x(t)`` over the samples with ``t >= t_d`` (None if the run ended
                before t_d): the disturbance's effect on top of what is left of the error
                at t_d.
            ``peak_orientation_deviation_after_disturbance_rad`` (pose)
                The same for ``|e_o|``, rad.
            ``peak_joint_deviation_after_disturbance_rad`` : dict of float, rad
                ``max |q_j(t) - q_cmd_j(t)|`` over ``t >= t_d`` for each tracked joint j.
        """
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
        """2 % settling times (``settling_time_s``), s, by signal: the position axes ``"x"``,
        ``"y"`` (, ``"z"``), the orientation axes ``"rx"``, ``"ry"``, ``"rz"`` (pose) and each
        tracked joint.

        A position axis and a joint settle towards their final command ``c = x_cmd_i(T)``
        (resp. ``q_cmd_j(T)``) within the band ``|y - c| <= 0.02 max(|c - y(0)|, 1e-3)``
        (1e-3 m or rad), or ``floors[name]`` where that is wider; an orientation axis is the
        error component ``e_o,i`` settling to 0 within ``0.02 max(|e_o,i(0)|, 1e-3)``. The
        value is the time of the last sample outside the band (the settling time up to one
        sample period), 0.0 if never outside, None if still outside at T.
        """
        out = {}
        for name, *_ in settled_signals(self.first, self.first, self.last, self.floors):
            got = self.outside.get(name)
            out[name] = 0.0 if got is None else (None if got[0] == self.N - 1 else got[1])
        return out

    def rms_null_error(self) -> float:
        """``rms_null_error_rad``: ``sqrt(mean_k sum_j (q_cmd_j(t_k) - q_j(t_k))^2)``, rad, the
        mean over the samples and the sum over the tracked joints (0.0 if none is tracked)."""
        return float(np.sqrt(self.null.value / self.N))

    def limits(self, dt: float) -> dict:
        """The joints' closest approach to their finite position limits and, with a
        ``[null] limit_margin``, the time spent inside it (:func:`~nsctrl.metrics.families.
        limit_summary`; dt the sample spacing, s); empty without finite limits."""
        if self.lim is None:
            return {}
        return limit_summary(self.low, self.up, self.first.q_names, self.inside, dt)


def _fold(op, a, b):
    """op (np.max, np.min) of a running value and a new one, elementwise (a None: b)."""
    return b if a is None else op(np.stack([np.asarray(a), np.asarray(b)]), axis=0)
