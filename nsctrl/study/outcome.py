"""The outcome of a study's run, by stated rules (docs/studies.md, "Outcomes").

Every run is one of :data:`OUTCOMES`. The simulator decides ``stopped`` (a joint left
its range with ``limits.action = "stop"``, or a near-singular configuration with
``singularity.action = "stop"``) and ``diverged`` when it gives up (a non-finite state
or a joint speed above 1000 rad/s). Every run that reaches its end is judged from its
*signals*: the deviation ``e_i(t)`` of each position axis and each tracked joint from
its final command (an orientation axis: the error component itself), and the torques.

- The **tail** is the last ``tail_fraction`` of the run, after the last disturbance
  where one ends inside it (but at least half the tail is kept), cut into ``windows``
  equal windows. The **envelope** of a signal is its peak ``|e_i|`` per window; its
  ratio is last window over first.
- The **band** of a signal is ``max(0.02 max(|e_i(0)|, 1e-3), floor_i)``: 2 % of its
  step (nsctrl.metrics), never narrower than its floor, the larger of the stated
  absolute floor of its kind (``floor_position_m``, ``floor_orientation_rad``,
  ``floor_joint_rad``) and ``noise_sigmas`` times the signal's noise level with the
  scenario's ``[noise]`` (:func:`signal_floors`).

The rules, in this order (the first that applies decides; the row's ``rule`` names it):

1. ``diverged``: a non-finite sample (``non-finite``), or an envelope ratio of at least
   ``diverged_ratio`` while outside the band (``runaway``).
2. ``unstable``: the torques in the tail above ``torque_ratio`` times the nominal run's
   peak (``torque``) or above ``effort_ratio`` times a joint's effort limit
   (``effort``); or the task lost: the position error |x - x_cmd| or the orientation
   error |e_o| in the tail above ``lost_ratio`` times its initial value, the position
   error above ``work_bound_m``, or a joint further from its command than
   ``joint_lost_ratio`` times the larger of its step and its largest deviation before
   the tail (``lost``).
3. ``unstable``: every signal inside its band, but one above twice its floor
   oscillates with an envelope growing by more than ``growing_ratio`` (``growing in
   band``: a loop too slowly unstable to leave its band within the run).
4. ``settled``: every signal inside its band over the whole last window (``band``).
5. ``converging``: every signal outside its band has an envelope ratio of at most
   ``converging_ratio`` (``envelope``).
6. ``unstable``: a signal outside its band that oscillates (at least ``swings`` swings
   across its tail mean, from above to below half its tail amplitude or back) without
   a decreasing envelope (``oscillation``).
7. ``converging``: outside its band, within its bounds (rule 2), but no oscillation
   resolved in the tail (fewer than ``swings`` swings) and the envelope not decreasing:
   a mode slower than the tail, which a run of this length cannot judge; it is counted
   as still approaching (``slow``). A slow loop that is in fact unstable shows as
   ``lost`` in a longer run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["OUTCOMES", "OutcomeRules", "SETTINGS", "Signals", "Verdict", "classify", "signals_of",
           "OUTCOME_COLUMNS", "NUMBERS"]

OUTCOMES = ("settled", "converging", "unstable", "diverged", "stopped")


@dataclass(frozen=True)
class OutcomeRules:
    """The thresholds of the rules (the module docstring), a study file's ``[outcome]``.

    Attributes
    ----------
    tail_fraction : float
        The tail: this last fraction of the run, in (0, 1].
    windows : int
        Windows of the tail (>= 2) for the envelope.
    converging_ratio, growing_ratio, diverged_ratio : float
        Envelope ratios (last window over first): at most the first is decreasing; an
        oscillation inside its band growing by more than the second is unstable; the
        third is a runaway.
    swings : int
        Swings across the tail mean that make an oscillation.
    torque_ratio, effort_ratio : float
        Peak |tau| in the tail over the nominal run's peak (the base scenario's run, per
        controller), and over a joint's effort limit.
    lost_ratio, joint_lost_ratio : float
        Peak in the tail of the position and orientation errors over their initial
        values, and of a joint's deviation over the larger of its step max(|e_i(0)|,
        1e-3) and its peak deviation before the tail.
    work_bound_m : float
        Peak position error |x - x_cmd| in the tail, m.
    noise_sigmas : float
        Standard deviations of the noise floor a band is never narrower than.
    floor_position_m, floor_orientation_rad, floor_joint_rad : float
        Absolute floors of the bands, m and rad (0: none).
    """

    tail_fraction: float = 0.3
    windows: int = 3
    converging_ratio: float = 0.9
    growing_ratio: float = 1.5
    diverged_ratio: float = 100.0
    swings: int = 4
    torque_ratio: float = 10.0
    effort_ratio: float = 2.0
    lost_ratio: float = 1.0
    joint_lost_ratio: float = 3.0
    work_bound_m: float = 0.1
    noise_sigmas: float = 8.0
    floor_position_m: float = 0.0
    floor_orientation_rad: float = 0.0
    floor_joint_rad: float = 0.0


_POSITIVE = (lambda x: x > 0, "must be > 0")
_RATIO = (lambda x: x > 1, "must be > 1")
#: How spec.py reads ``[outcome]``: key -> (type, (check, problem)).
SETTINGS = {
    "tail_fraction": (float, (lambda x: 0 < x <= 1, "must be in (0, 1]")),
    "windows": (int, (lambda x: x >= 2, "must be >= 2")),
    "converging_ratio": (float, (lambda x: 0 < x <= 1, "must be in (0, 1]")),
    "growing_ratio": (float, _RATIO), "diverged_ratio": (float, _RATIO),
    "swings": (int, (lambda x: x >= 1, "must be >= 1")),
    "torque_ratio": (float, _RATIO), "effort_ratio": (float, _POSITIVE),
    "lost_ratio": (float, _POSITIVE), "joint_lost_ratio": (float, _POSITIVE), "work_bound_m": (float, _POSITIVE),
    "noise_sigmas": (float, (lambda x: x >= 0, "must be >= 0")),
    "floor_position_m": (float, (lambda x: x >= 0, "must be >= 0")),
    "floor_orientation_rad": (float, (lambda x: x >= 0, "must be >= 0")),
    "floor_joint_rad": (float, (lambda x: x >= 0, "must be >= 0")),
}
assert tuple(SETTINGS) == tuple(f.name for f in fields(OutcomeRules))

#: The numbers behind a verdict, each a float column ``outcome.<name>`` of the table.
NUMBERS = ("envelope_ratio", "band_ratio", "lost_ratio", "torque_ratio", "effort_ratio", "swings")
#: The outcome columns of a study's table and their pandas dtypes.
OUTCOME_COLUMNS = {"outcome": "string", "rule": "string", "reason": "string", "t_end_s": "float64",
                   **{f"outcome.{k}": "float64" for k in NUMBERS}}


@dataclass(frozen=True)
class Signals:
    """What the rules read of a run (units as nsctrl.metrics).

    Attributes
    ----------
    t : ndarray, (N,)
        Sample times, s.
    names : tuple of str
        The signals: position axes, orientation axes, tracked joints.
    errors : ndarray, (N, k)
        Deviation of each signal from its final command (m or rad).
    floor : ndarray, (k,)
        Smallest band half-width of each signal (m or rad).
    task : int
        How many of the signals are task axes (the first ones; then the joints).
    work : ndarray, (N,)
        Position error |x - x_cmd|, m.
    tau : ndarray, (N, n)
        Joint torques, N m.
    t_tail : float
        Start of the tail, s.
    """

    t: np.ndarray
    names: tuple
    errors: np.ndarray
    floor: np.ndarray
    task: int
    work: np.ndarray
    tau: np.ndarray
    t_tail: float

    @property
    def scale(self) -> np.ndarray:
        """The step of each signal, max(|e_i(0)|, 1e-3) (nsctrl.metrics.MIN_STEP)."""
        from ..metrics import MIN_STEP

        return np.maximum(np.abs(self.errors[0]), MIN_STEP)

    @property
    def band(self) -> np.ndarray:
        """Band half-widths, max(0.02 scale, floor)."""
        from ..metrics import BAND_FRACTION

        return np.maximum(BAND_FRACTION * self.scale, self.floor)


@dataclass(frozen=True)
class Verdict:
    """An outcome, the rule that decided it, a sentence with the numbers, and the numbers
    (:data:`NUMBERS`; NaN where not computed)."""

    outcome: str
    rule: str
    reason: str
    numbers: dict


def tail_start(T: float, rules: OutcomeRules, disturbance_stop: float | None = None) -> float:
    """Start of the tail, s: ``(1 - tail_fraction) T``, moved to the end of the last
    disturbance where that lies inside the tail, but no later than ``(1 - tail_fraction/2) T``."""
    start = (1.0 - rules.tail_fraction) * T
    if disturbance_stop is not None and start < disturbance_stop < T:
        start = min(disturbance_stop, (1.0 - rules.tail_fraction / 2) * T)
    return start


def _windows(sig: Signals, rules: OutcomeRules) -> list[np.ndarray]:
    edges = np.linspace(sig.t_tail, sig.t[-1], rules.windows + 1)
    masks = [(sig.t >= a) & (sig.t <= b) for a, b in zip(edges[:-1], edges[1:])]
    return [m if m.any() else (sig.t == sig.t[-1]) for m in masks]


def _swings(e: np.ndarray) -> int:
    """Swings of ``e`` (a tail) across its mean: moves from above +h to below -h or back,
    h half the largest deviation from the mean."""
    d = e - e.mean()
    h = 0.5 * np.abs(d).max()
    if not h > 0:
        return 0
    zone = np.where(d > h, 1, np.where(d < -h, -1, 0))
    zone = zone[zone != 0]
    return int(np.count_nonzero(np.diff(zone)))


def _nan_numbers() -> dict:
    return dict.fromkeys(NUMBERS, math.nan)


def _lost(sig: Signals, rules: OutcomeRules, tail: np.ndarray) -> tuple[np.ndarray, list]:
    """How far the run is from losing its task, on the scale of ``lost_ratio``: the peak
    position error |x - x_cmd| and orientation error |e_o| in the tail over their initial
    values (at least 1e-3 m or rad), and each joint's peak deviation over the larger of
    its step and its peak deviation before the tail (the task's motion moves the joints
    too), times ``lost_ratio / joint_lost_ratio``."""
    from ..metrics import ORIENTATION_AXES

    orient = [i for i, n in enumerate(sig.names[:sig.task]) if n in ORIENTATION_AXES]
    norms = [("|x - x_cmd|", sig.work)]
    if orient:
        norms.append(("|e_o|", np.linalg.norm(sig.errors[:, orient], axis=1)))
    ratios = [float(v[tail].max() / max(float(v[0]), 1e-3)) for _, v in norms]
    a = np.abs(sig.errors[:, sig.task:])
    before = a[~tail].max(axis=0, initial=0.0) if (~tail).any() else np.zeros(a.shape[1])
    joints = a[tail].max(axis=0, initial=0.0) / np.maximum(sig.scale[sig.task:], before)
    ratios += list(joints * rules.lost_ratio / rules.joint_lost_ratio)
    return np.array(ratios), [n for n, _ in norms] + list(sig.names[sig.task:])


def _measure(sig: Signals, rules: OutcomeRules, nominal_peak, effort) -> dict:
    """The numbers the rules compare (NUMBERS and what the reasons quote)."""
    tail = sig.t >= sig.t_tail
    band, scale = sig.band, sig.scale
    a = np.abs(sig.errors)
    peaks = np.array([a[m].max(axis=0) for m in _windows(sig, rules)])        # (windows, k)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(peaks[0] > 0, peaks[-1] / peaks[0], 1.0)
    late = peaks[-1] > band
    swings = np.array([_swings(sig.errors[tail, i]) for i in range(len(sig.names))])
    lost, lost_names = _lost(sig, rules, tail)
    work_peak = float(sig.work[tail].max())
    tau_tail = np.abs(sig.tau[tail]).max(axis=0)
    num = _nan_numbers()
    num.update(band_ratio=float((peaks[-1] / band).max(initial=0.0)),
               envelope_ratio=float(ratio[late].max() if late.any() else ratio.max(initial=0.0)),
               lost_ratio=float(lost.max()),
               swings=float(swings[late].max() if late.any() else swings.max(initial=0)))
    if nominal_peak:
        num["torque_ratio"] = float(tau_tail.max() / nominal_peak)
    eff = None if effort is None else np.asarray(effort, float)
    if eff is not None and (np.isfinite(eff) & (eff > 0)).any():
        num["effort_ratio"] = float(np.max(np.where(np.isfinite(eff) & (eff > 0), tau_tail / eff, 0.0)))
    order = np.argsort(-(peaks[-1] / band))
    return dict(num=num, late=late, ratio=ratio, swings=swings, lost=lost, work_peak=work_peak,
                tau_peak=float(tau_tail.max()), worst=sig.names[order[0]] if order.size else "",
                lost_at=lost_names[int(np.argmax(lost))], peaks=peaks[-1])


def classify(sig: Signals, rules: OutcomeRules, nominal_peak: float | None = None,
             effort=None) -> Verdict:
    """The outcome of a run that reached its end (the rules of the module docstring).

    Parameters
    ----------
    sig : Signals
    rules : OutcomeRules
    nominal_peak : float, optional
        The nominal run's peak |tau|, N m (None: no torque rule).
    effort : array_like, optional
        Effort limits per joint, N m (inf or None: none).
    """
    if not (np.all(np.isfinite(sig.errors)) and np.all(np.isfinite(sig.tau))):
        return Verdict("diverged", "non-finite", "a non-finite sample", _nan_numbers())
    m = _measure(sig, rules, nominal_peak, effort)
    num, late = m["num"], m["late"]
    env, worst = num["envelope_ratio"], m["worst"]

    def say(outcome, rule, text):
        return Verdict(outcome, rule, text, num)

    if late.any() and env >= rules.diverged_ratio:
        return say("diverged", "runaway", f"{worst}: envelope grew {env:.3g}-fold over the tail "
                                          f"(>= {rules.diverged_ratio:g})")
    if num["torque_ratio"] > rules.torque_ratio:
        return say("unstable", "torque", f"peak |tau| in the tail {m['tau_peak']:.4g} N m = "
                                         f"{num['torque_ratio']:.3g} x the nominal run's {nominal_peak:.4g}")
    if num["effort_ratio"] > rules.effort_ratio:
        return say("unstable", "effort", f"peak |tau| in the tail {num['effort_ratio']:.3g} x a joint's effort")
    if num["lost_ratio"] > rules.lost_ratio or m["work_peak"] > rules.work_bound_m:
        return say("unstable", "lost", f"task lost: {m['lost_at']} at {num['lost_ratio']:.3g} x its bound "
                                       f"in the tail; |x - x_cmd| up to {m['work_peak']:.3g} m")
    if not late.any():
        growing = ((m["ratio"] > rules.growing_ratio) & (m["swings"] >= rules.swings)
                   & (m["peaks"] > 2 * sig.floor))
        if growing.any():
            i = int(np.argmax(np.where(growing, m["ratio"], -np.inf)))
            return say("unstable", "growing in band", f"{sig.names[i]}: in its band, but an oscillation "
                                                      f"growing {m['ratio'][i]:.3g}-fold over the tail")
        return say("settled", "band", f"every signal in its band over the last window "
                                      f"(at most {num['band_ratio']:.2g} of it)")
    names = ", ".join(n for n, lt in zip(sig.names, late) if lt)
    detail = f"outside the band: {names}; {worst} at {num['band_ratio']:.3g} x its band"
    if env <= rules.converging_ratio:
        return say("converging", "envelope", f"{detail}, envelope ratio {env:.3g} (<= {rules.converging_ratio:g})")
    if num["swings"] >= rules.swings:
        kind = "growing" if env > 1 else "sustained"
        return say("unstable", "oscillation", f"{detail}, a {kind} oscillation ({int(num['swings'])} swings, "
                                              f"envelope ratio {env:.3g})")
    return say("converging", "slow", f"{detail}, envelope ratio {env:.3g} and no oscillation resolved "
                                     f"({int(num['swings'])} swings): slower than the tail")


#: How far the spread measured over a noisy run's tail may widen its band beyond the
#: linearised noise floor (times that floor's standard deviation).
TAIL_CAP = 10.0


def signal_floors(result, rules: OutcomeRules, robot=None, spread=None) -> np.ndarray:
    """The smallest band of each signal of :func:`signals_of`: the stated absolute floor of
    its kind, or, with ``[noise]``, ``noise_sigmas`` times the signal's noise level, the
    larger. The noise level is the standard deviation sigma of the linearised loop
    (:func:`nsctrl.noise_floor.noise_floor` at the run's final q), or the signal's own
    spread over the tail (``spread``, its standard deviation about its tail mean) where
    that is larger, but at most :data:`TAIL_CAP` sigma: the linearised loop underestimates
    the simulated spread (up to 8-fold on the Panda where the noise on q dominates)."""
    from ..metrics import orientation_error
    from ..noise_floor import noise_floor

    d = np.shape(result.x)[1]
    orient = orientation_error(result) is not None
    tracked = [int(j) for j in result.tracked]
    floors = np.array([rules.floor_position_m] * d + [rules.floor_orientation_rad] * (3 if orient else 0)
                      + [rules.floor_joint_rad] * len(tracked))
    sc = getattr(result, "scenario", None)
    if sc is None or rules.noise_sigmas == 0:
        return floors
    nf = noise_floor(sc, robot, result.q[-1])
    if nf is None:
        return floors
    sigma = np.concatenate([nf.task[:d + (3 if orient else 0)], nf.joints[tracked]])
    if spread is not None:
        sigma = np.minimum(np.maximum(sigma, spread), TAIL_CAP * sigma)
    return np.maximum(floors, rules.noise_sigmas * sigma)


def signals_of(result, rules: OutcomeRules, floor=None, robot=None) -> Signals:
    """The :class:`Signals` of a simulation result (``floor``: default :func:`signal_floors`)."""
    from ..metrics import ORIENTATION_AXES, POSITION_AXES, disturbance_end, joint_labels, orientation_error, robot_of

    t = np.asarray(result.t, float)
    x, x_cmd = np.asarray(result.x, float), np.asarray(result.x_cmd, float)
    q, q_cmd = np.asarray(result.q, float), np.asarray(result.q_cmd, float)
    tracked = [int(j) for j in result.tracked]
    robot = robot_of(result, robot)
    q_names, _ = joint_labels(robot, q.shape[1])
    d = x.shape[1]
    names = list(POSITION_AXES[:d])
    columns = [x - x_cmd[-1]]
    e_o = orientation_error(result)
    if e_o is not None:
        names += list(ORIENTATION_AXES)
        columns.append(e_o)
    names += [q_names[j] for j in tracked]
    columns.append(q[:, tracked] - q_cmd[-1, tracked])
    errors = np.hstack(columns)
    t_tail = tail_start(float(t[-1]), rules, disturbance_end(result))
    if floor is None:
        floor = signal_floors(result, rules, robot, spread=errors[t >= t_tail].std(axis=0))
    return Signals(t, tuple(names), errors, np.asarray(floor, float), len(names) - len(tracked),
                   np.linalg.norm(x - x_cmd, axis=1), np.asarray(result.tau, float), t_tail)
