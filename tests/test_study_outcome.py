"""The outcome rules of nsctrl.study.outcome: synthetic error signals of each class, the
noise floor of the linearised loop against a simulated noisy run, and the shipped
stability map's unstable cells simulated and named unstable."""

import math
import textwrap

import numpy as np
import pytest

from nsctrl.spec import ConfigError
from nsctrl.study.outcome import OutcomeRules, Signals, classify, tail_start
from nsctrl.study.spec import study_from_text

RULES = OutcomeRules()
T = np.linspace(0.0, 10.0, 10_001)  # 1 ms samples over 10 s, as the paper scenario records


def signals(e, floor=0.0, tau=None, task=0):
    """One signal (a joint, unless ``task``) with deviation ``e(t)``; its step is |e(0)|."""
    e = np.asarray(e, float).reshape(len(T), -1)
    tau = np.full((len(T), 1), 10.0) if tau is None else np.asarray(tau, float).reshape(len(T), -1)
    names = tuple(f"s{i}" for i in range(e.shape[1]))
    return Signals(T, names, e, np.full(e.shape[1], floor), task, np.abs(e[:, 0]) if task else
                   np.full(len(T), 1e-3), tau, tail_start(T[-1], RULES))


def verdict(e, nominal=100.0, **kw):
    return classify(signals(e, **kw), RULES, nominal_peak=nominal)


def test_the_tail_and_its_windows():
    assert tail_start(10.0, RULES) == pytest.approx(7.0)
    assert tail_start(10.0, RULES, disturbance_stop=8.5) == pytest.approx(8.5)  # after the disturbance
    assert tail_start(10.0, RULES, disturbance_stop=9.9) == pytest.approx(8.5)  # half the tail kept
    assert tail_start(10.0, RULES, disturbance_stop=3.0) == pytest.approx(7.0)


def test_decaying_settles():
    v = verdict(np.exp(-T / 0.5))
    assert (v.outcome, v.rule) == ("settled", "band")
    assert v.numbers["band_ratio"] < 1e-3  # e(9) / 0.02 = 6e-6: far inside


def test_slowly_decaying_is_converging():
    v = verdict(np.exp(-T / 3.0))  # e(10) = 0.036: outside the 0.02 band, still falling
    assert (v.outcome, v.rule) == ("converging", "envelope")
    # envelope: peak of the last window e(9) over the first e(7): exp(-2/3), to the 1 ms sampling
    assert v.numbers["envelope_ratio"] == pytest.approx(math.exp(-2 / 3), rel=1e-3)


def test_a_mode_slower_than_the_tail_is_converging_slow():
    v = verdict(0.3 + 0.2 * np.sin(2 * np.pi * T / 60.0))  # still rising at 10 s: no swing in the tail
    assert (v.outcome, v.rule) == ("converging", "slow")


def test_sustained_oscillation_is_unstable():
    v = verdict(np.exp(-T) + 0.1 * np.sin(2 * np.pi * T))
    assert (v.outcome, v.rule) == ("unstable", "oscillation")
    assert v.numbers["envelope_ratio"] == pytest.approx(1.0, abs=0.01)  # 1 Hz: every window has a peak
    assert v.numbers["swings"] >= 5 and "sustained" in v.reason


def test_growing_oscillation_is_unstable():
    v = verdict(np.exp(-T) + 0.01 * np.exp(0.1 * T) * np.sin(2 * np.pi * T))
    assert (v.outcome, v.rule) == ("unstable", "oscillation") and "growing" in v.reason
    # the windows' peaks (a positive or a negative half-wave) lie 1.5 to 2.5 s apart
    assert math.exp(0.1 * 1.5) <= v.numbers["envelope_ratio"] <= math.exp(0.1 * 2.5)


def test_growing_oscillation_inside_its_band_is_unstable():
    v = verdict(np.exp(-T) + 1e-4 * np.exp(0.36 * T) * np.sin(2 * np.pi * 5 * T))  # 3.7e-3 < 0.02 at 10 s
    assert (v.outcome, v.rule) == ("unstable", "growing in band")


def test_blow_up_diverges_and_non_finite_too():
    v = verdict(1e-3 * np.exp(3.0 * T))
    assert (v.outcome, v.rule) == ("diverged", "runaway") and v.numbers["envelope_ratio"] > 100
    e = np.exp(-T)
    e[-5:] = np.nan
    assert verdict(e).outcome == "diverged"


def test_lost_task_and_torques_are_unstable():
    e = 0.2 * np.exp(-T) + 0.25 * (T > 5)  # the task ends further away than it began
    v = verdict(e, task=1)
    assert (v.outcome, v.rule) == ("unstable", "lost") and v.numbers["lost_ratio"] == pytest.approx(1.25, rel=1e-3)
    tau = np.where(T > 8, 2000.0, 10.0)
    v = verdict(np.exp(-T), tau=tau)
    assert (v.outcome, v.rule) == ("unstable", "torque") and v.numbers["torque_ratio"] == pytest.approx(20.0)


def test_noise_at_its_floor_settles_with_the_noise_band():
    rng = np.random.default_rng(7)
    sigma = 1e-5  # a joint the task hardly moves: its step is the 1e-3 minimum, its band 2e-5
    e = 1e-3 * np.exp(-T / 0.2) + sigma * rng.standard_normal(len(T))
    narrow = verdict(e)
    assert narrow.outcome != "settled"  # 2e-5 is 2 sigma: 1e4 samples leave it
    wide = verdict(e, floor=RULES.noise_sigmas * sigma)
    assert (wide.outcome, wide.rule) == ("settled", "band")
    assert wide.numbers["band_ratio"] < 1.0


def test_outcome_table_of_a_study_file():
    text = textwrap.dedent("""
        scenario = "paper"
        [outcome]
        tail_fraction = 0.5
        torque_ratio = 20.0
        floor_joint_rad = 1e-4
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [300.0] }]
    """)
    s = study_from_text(text, "s.toml")
    assert (s.outcome.tail_fraction, s.outcome.torque_ratio, s.outcome.floor_joint_rad) == (0.5, 20.0, 1e-4)
    assert s.outcome.windows == RULES.windows
    assert study_from_text(text.replace("[outcome]\n", "[outcome]\nwindows = 4\n"), "s.toml").outcome.windows == 4
    with pytest.raises(ConfigError, match=r"s.toml: outcome.colour = 1: unknown key"):
        study_from_text(text.replace("torque_ratio = 20.0", "colour = 1"), "s.toml")
    with pytest.raises(ConfigError, match=r"s.toml: outcome.tail_fraction = 1.5: must be in \(0, 1\]"):
        study_from_text(text.replace("0.5", "1.5"), "s.toml")
    with pytest.raises(ConfigError, match=r"s.toml: outcome.windows = 1: must be >= 2"):
        study_from_text(text.replace("[outcome]\n", "[outcome]\nwindows = 1\n"), "s.toml")


def test_noise_floor_of_the_linearised_loop_against_a_noisy_run():
    """The standard deviations of the linearised loop match those of a simulated run at
    its end (the paper arm held at its command, noise on q and dq)."""
    from dataclasses import replace

    from nsctrl.analysis import hold_scenario
    from nsctrl.spec import Noise, load_scenario
    from nsctrl.model import Robot
    from nsctrl.noise_floor import noise_floor
    from nsctrl.simulation import simulate

    base = load_scenario("paper")
    robot = Robot(base.robot)
    q = base.null.q_cmd
    sc = replace(hold_scenario(base, robot, q), duration=12.0,
                 noise=Noise(q_std=(2e-5,) * 4, dq_std=(0.01,) * 4, seed=3))
    floor = noise_floor(sc, robot, q)
    r = simulate(sc, progress=False)
    tail = r.t >= 1.0  # the arm starts at rest at its command: after the first second, stationary
    rms = lambda e: np.sqrt(np.mean(e[tail] ** 2, axis=0))  # noqa: E731
    # 11 s of a process whose slowest modes take ~1 s: a sample RMS within 30 % (seeds 3 and 4
    # measured 3-20 % off on the joints, 16-27 % on the task axes)
    np.testing.assert_allclose(rms(r.q - np.asarray(q)), floor.joints, rtol=0.3)
    np.testing.assert_allclose(rms(r.x - r.x_cmd), floor.task, rtol=0.3)
    assert noise_floor(base, robot) is None


@pytest.mark.slow
def test_the_shipped_maps_unstable_cells_are_unstable():
    """The cells issue 20 names: simulated as the shipped stability map runs them, none is
    settled or converging."""
    from nsctrl.study.plan import prepare
    from nsctrl.study.runner import run_one
    from nsctrl.study.spec import load_study

    prepared = prepare(load_study("stability-map"))
    assert prepared.base.nominal_peak("pid") == pytest.approx(141.0, abs=1.0)  # issue 20's 141 N m
    design = prepared.design
    cells = [
        {"controllers.pid.K_P[0]": 56.2341, "controllers.pid.K_I[0]": 56234.1},
        {"controllers.pid.K_D[0]": 1.77828, "dob.g_dis": 600.0},
        {"controllers.pid.K_P[0]": 3162.28, "controllers.pid.K_I[0]": 316228.0},
    ]
    for want in cells:
        index = next(i for i in range(design.total)
                     if all(np.isclose(design.run(i).params[k], v, rtol=1e-5) for k, v in want.items()))
        row = run_one(prepared.base, index, prepared.scenarios[index])
        assert row["outcome"] not in ("settled", "converging"), (want, row["outcome"], row["reason"])
        # unstable by one of its rules, or diverged: K_D 1.78 / g_dis 600 lies beyond the
        # whole-loop DOB limit (258 rad/s) with torques 1e3 times the nominal run's, a chaotic
        # run that a rounding-level change of the plant's forward dynamics moved from bounded
        # to the end (unstable, 1.9e5 N m) to a divergence at 7.48 s
        assert (row["outcome"] == "unstable" and row["rule"] in ("lost", "torque", "oscillation")
                or row["outcome"] == "diverged"), (want, row["outcome"], row["rule"])
