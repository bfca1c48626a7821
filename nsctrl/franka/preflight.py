"""The pre-flight: the exact robot run simulated first, from the measured state (docs/franka.md).

The same loop (:func:`nsctrl.franka.loop.run`), law, parameter table, torque limiter and
guards as on the robot, against nsctrl's plant: the scenario's robot without gravity (the
Franka compensates it) with the ``[plant]`` armature, damping and Coulomb friction, each
torque applied one cycle late as by the FCI. The
run is refused (:class:`Refused`, exit 2) when the prediction leaves the joint limits,
exceeds the FCI's velocity limits or its torque rate, trips a guard or diverges.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..spec import Scenario
from ..model import Robot
from . import loop
from .safety import Guards, TorqueLimiter
from .table import FCI_TORQUE_RATE, FrankaSpec

DIVERGED = 10.0  # a joint faster than this many times its velocity limit: divergence


class Refused(RuntimeError):
    """The pre-flight predicts a limit violation; ``arrays`` holds the predicted run."""

    def __init__(self, message: str, arrays: dict):
        super().__init__(message)
        self.arrays = arrays


def robot_plant(scenario: Scenario) -> Robot:
    """nsctrl's model of the robot as the torque loop drives it: gravity compensated (g0 = 0),
    with the ``[plant]`` drive terms (armature, damping, friction)."""
    return Robot(replace(scenario.robot, gravity=0.0), scenario.plant)


def limiter_for(run: Scenario, spec: FrankaSpec, model: Robot) -> TorqueLimiter:
    return TorqueLimiter(run.n, spec.torque_rate, model.limits.effort, run.Ts, run.dob.g_dis,
                         model.manifest["params"][run.law]["s"],
                         law_clips=run.actuation.torque_limit)


def guards_for(spec: FrankaSpec, model: Robot) -> Guards:
    lim = model.limits
    return Guards(model.joint_names, lim.lower, lim.upper, lim.velocity, spec.joint_margin,
                  spec.velocity_fraction)


def recorder_for(run: Scenario, model: Robot, rows: int) -> loop.Recorder:
    lay = model.manifest["params"][run.law]
    return loop.Recorder(rows, run.n, sum(s for _, s in lay["y"]), sum(s for _, s in lay["s"]))


@dataclass(frozen=True)
class Prediction:
    """The predicted run: its recorded arrays and how the loop ended."""

    arrays: dict
    outcome: loop.Outcome


def simulate_run(run: Scenario, spec: FrankaSpec, model: Robot, plant: Robot, law: loop.Law,
                 q0, dq0) -> Prediction:
    """The robot run on nsctrl's plant (no stop request, no robot): the prediction, RK4 with
    the scenario's ``substeps`` per cycle."""
    io = loop.PlantIO(plant, q0, dq0, run.Ts, run.substeps)
    rec = recorder_for(run, model, law.C.shape[0])
    try:
        outcome = loop.run(io, law, limiter_for(run, spec, model), guards_for(spec, model), rec,
                           loop.Stop())
    except FloatingPointError as exc:
        outcome = loop.Outcome("diverged", rec.k, str(exc))
    return Prediction(rec.arrays(), outcome)


def verdict(pred: Prediction, model: Robot, Ts: float) -> str | None:
    """None when the prediction keeps every limit, else one line saying which and when."""
    a, lim, names = pred.arrays, model.limits, model.joint_names
    t, q, dq, tau = a["t"], a["q"], a["dq"], a["tau"]
    if pred.outcome.reason == "diverged" or np.any(np.abs(dq) > DIVERGED * lim.velocity):
        k = len(t) - 1 if pred.outcome.reason == "diverged" else \
            int(np.argmax(np.any(np.abs(dq) > DIVERGED * lim.velocity, axis=1)))
        return f"the prediction diverges at t = {k * Ts:.3f} s"
    out = (q < lim.lower) | (q > lim.upper)
    if out.any():
        k, j = np.argwhere(out)[0]
        return (f"the prediction leaves the position limits [{lim.lower[j]:g}, {lim.upper[j]:g}] "
                f"of joint {names[j]} at t = {t[k]:.3f} s (q = {q[k, j]:.4f} rad)")
    fast = np.abs(dq) > lim.velocity
    if fast.any():
        k, j = np.argwhere(fast)[0]
        return (f"the prediction exceeds the velocity limit {lim.velocity[j]:g} rad/s of joint "
                f"{names[j]} at t = {t[k]:.3f} s (dq = {dq[k, j]:.3f} rad/s)")
    rate = np.abs(np.diff(np.vstack([np.zeros(tau.shape[1]), tau]), axis=0)) / Ts
    if np.any(rate > FCI_TORQUE_RATE):
        k, j = np.argwhere(rate > FCI_TORQUE_RATE)[0]
        return (f"the prediction's torque of joint {names[j]} changes at {rate[k, j]:.4g} N m/s "
                f"at t = {t[k]:.3f} s, above the FCI's {FCI_TORQUE_RATE:g} N m/s")
    if pred.outcome.reason == "guard":
        return f"the prediction trips a guard at t = {t[-1]:.3f} s: {pred.outcome.message}"
    return None


def preflight(run: Scenario, spec: FrankaSpec, model: Robot, plant: Robot, law: loop.Law, q0,
              dq0) -> Prediction:
    """Simulate the run; :class:`Refused` with one line when it would break a limit."""
    pred = simulate_run(run, spec, model, plant, law, q0, dq0)
    why = verdict(pred, model, run.Ts)
    if why is not None:
        raise Refused(f"pre-flight: {why}; nothing moved (--no-preflight skips this check: "
                      "unsafe)", pred.arrays)
    return pred
