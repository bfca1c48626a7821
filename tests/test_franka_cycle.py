"""The compiled Franka cycle (nsctrl/csrc/cycle.c) against an independent NumPy twin.

The twin below is the loop as written in NumPy (the generated step called from Python,
np.clip for the torque rate and effort limits, the observer correction, the guards): the
same generated law and the same IEEE operations, so the records agree bit for bit. The
runs are nsctrl's simulation of the robot (:class:`nsctrl.franka.loop.PlantIO`, the
pre-flight's plant), so no robot or simulator is needed here.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nsctrl.franka import commands, loop, preflight
from nsctrl.franka.table import load
from nsctrl.model import Robot


def setup(scenario: str, controller: str, **spec_changes):
    run, spec = load(scenario, controller=controller)
    spec = replace(spec, **spec_changes)
    model = Robot(run.robot).with_gravity(0.0)
    tg = commands.targets(run, spec, model, np.array(run.q0, float))
    run = commands.check_targets(run, spec, model, tg)
    C = commands.parameter_table(run, spec, model, tg)
    law = loop.make_law(model, run.law, C, commands.command_table(run, spec, model, tg), tg.q0,
                        run.Ts)
    return run, spec, model, tg, law


def twin(io, law, limiter, guards, rows: int):
    """The cycle in NumPy: step, limits, observer correction, guards, record. Returns the
    records and whether a guard tripped."""
    step = law.lib.function(law.name)
    s, prev = law.s0.copy(), np.zeros(len(limiter.sent))
    out = {k: [] for k in ("t", "q", "dq", "tau_law", "tau", "y", "s", "bite")}
    tripped = False
    for k in range(rows):
        q, dq, _ = io.read()
        tau, s_next, y = (np.asarray(v, float) for v in step(k * law.Ts, q, dq, s, law.Rt[k],
                                                              law.p, law.C[k]))
        s_next = s_next.copy()
        sent = np.clip(tau, prev - limiter.step, prev + limiter.step)
        if limiter.clip_effort:
            sent = np.clip(sent, -limiter.tau_max, limiter.tau_max)
        d = sent - tau
        s_next[limiter.xi] += limiter.gain * d
        prev = sent
        for name, v in zip(out, (k * law.Ts, q, dq, tau, sent, y, s_next, np.abs(d).max())):
            out[name].append(np.array(v, float))
        s = s_next
        tripped = not (np.all(q >= guards.lo) and np.all(q <= guards.hi)
                       and np.all(np.abs(dq) <= guards.vmax))
        finished = k + 1 >= law.C.shape[0] or tripped
        io.write(sent, finished)
        if finished:
            break
    return {k: np.array(v) for k, v in out.items()}, tripped


def loop_and_twin(scenario: str, controller: str, rows: int, **spec_changes):
    """The compiled loop and the NumPy twin, each from the same start on nsctrl's plant
    (the pre-flight's): (outcome, the loop's records, the twin's, whether the twin's guard
    tripped)."""
    run, spec, model, tg, law = setup(scenario, controller, **spec_changes)
    plant = preflight.robot_plant(run)

    def io():
        return loop.PlantIO(plant, tg.q0, np.zeros(run.n), run.Ts, run.substeps)

    rec = preflight.recorder_for(run, model, rows)
    out = loop.run(io(), law, preflight.limiter_for(run, spec, model),
                   preflight.guards_for(spec, model), rec, loop.Stop())
    ref, tripped = twin(io(), law, preflight.limiter_for(run, spec, model),
                        preflight.guards_for(spec, model), rows)
    return out, rec.arrays(), ref, tripped


@pytest.mark.parametrize("controller", ["pid", "nso"])
def test_cycle_matches_numpy_twin_bitwise(controller):
    # 3 s of fr3-pose (the task blend and the joint-3 blend moving): every recorded signal
    # equal bit for bit (same generated step, same operations: np.clip is min/max as fmin/fmax)
    rows = 3000
    out, got, ref, tripped = loop_and_twin("fr3-pose", controller, rows)
    assert out.reason == "done" and out.cycles == rows
    assert not tripped
    for name, v in ref.items():
        assert np.array_equal(got[name], v), name
    assert np.abs(got["tau"]).max() > 0.1  # it did move the arm


def test_rate_limit_bites_and_observer_is_corrected():
    # a torque rate of 2 N m/s (0.002 N m a cycle; fr3-pose asks up to 34 N m/s) bites:
    # the sent torque moves by at most 0.002 N m a cycle, the bite is recorded, and the
    # records still equal the NumPy twin's (the observer fed the sent torque)
    out, got, ref, _ = loop_and_twin("fr3-pose", "pid", 1500, torque_rate=2.0)
    steps = np.abs(np.diff(np.vstack([np.zeros(got["tau"].shape[1]), got["tau"]]), axis=0))
    assert steps.max() <= 0.002 * (1 + 1e-12)
    assert (got["bite"] > 0).sum() > 100 and got["bite"].max() > 1e-3
    for name in ("tau", "s", "bite", "q"):
        assert np.array_equal(got[name], ref[name]), name


def cycle_for(scenario="fr3-pose", C=None):
    """A compiled cycle of the scenario's PID with 8 rows of records (``C``: another
    parameter table)."""
    run, spec, model, tg, law = setup(scenario, "pid")
    if C is not None:
        law = replace(law, C=C(law.C))
    rec = preflight.recorder_for(run, model, 8)
    lim, g = preflight.limiter_for(run, spec, model), preflight.guards_for(spec, model)
    return loop.bind_cycle(law, lim, g, rec, law.s0.copy()), tg.q0, lim, g, rec, law


def test_guard_codes():
    cyc, q0, lim, g, rec, law = cycle_for()
    dq = np.zeros(7)
    assert cyc(0, 0, q0, dq) == 0
    q = q0.copy()
    q[3] = g.hi[3] + 1e-6  # joint 4 past its upper guard
    assert cyc(1, 1, q, dq) == 4 and "joint joint4" in g.message(4, q, dq)
    assert "upper limit" in g.message(4, q, dq)
    q[3] = np.nan  # a non-finite position trips the position guard
    assert cyc(2, 2, q, dq) == 4
    fast = dq.copy()
    fast[1], fast[5] = 0.9 * g.vmax[1], -1.5 * g.vmax[5]  # joint 6 too fast
    assert cyc(3, 3, q0, fast) == -6 and "faster than" in g.message(-6, q0, fast)
    assert "joint joint6" in g.message(-6, q0, fast)


def test_non_finite_law_torque_holds_the_previous_command():
    def nan_from_row_1(C):  # every parameter of rows >= 1 non-finite: the law's torque is NaN
        C = C.copy()
        C[1:] = np.nan
        return C

    cyc, q0, lim, g, rec, law = cycle_for(C=nan_from_row_1)
    assert cyc(0, 0, q0, np.zeros(7)) == 0
    first = lim.sent.copy()
    assert cyc(1, 1, q0, np.zeros(7)) == 8  # n + 1
    assert np.array_equal(lim.sent, first) and np.isnan(rec.bite[1])


def test_bad_fields_and_rows():
    cyc, q0, lim, g, rec, law = cycle_for()
    with pytest.raises(IndexError, match="row r = 8 of 8"):
        cyc(8, 0, q0, np.zeros(7))
    with pytest.raises(TypeError, match="q must be a C-contiguous float64 array of 7"):
        cyc(0, 0, q0[:6], np.zeros(7))
    fields = dict(law=law.name, p=law.p, C=law.C, Rt=law.Rt, s=law.s0.copy(), Ts=law.Ts,
                  rate_step=lim.step, tau_max=lim.tau_max, clip_effort=True, gain=lim.gain,
                  xi=lim.xi.start, q_lower=g.lo, q_upper=g.hi, dq_max=g.vmax, sent=lim.sent,
                  rec_t=rec.t, rec_q=rec.q, rec_dq=rec.dq, rec_tau_law=rec.tau_law,
                  rec_tau=rec.tau, rec_y=rec.y, rec_s=rec.s, rec_bite=rec.bite)
    with pytest.raises(TypeError, match="unknown field 'extra'"):
        law.lib.cycle(**fields, extra=1)
    with pytest.raises(TypeError, match="rec_q must be a writable C-contiguous float64 array"):
        law.lib.cycle(**{**fields, "rec_q": rec.q[:4]})
    with pytest.raises(ValueError, match="observer block"):
        law.lib.cycle(**{**fields, "xi": 100})
