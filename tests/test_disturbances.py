"""Disturbances and model errors as scenario data: a tip force and joint torques (step or
sine over an interval), seeded measurement noise, a plant that differs from the
controller's model. Each is validated like every other field and recorded in the result."""

from __future__ import annotations

import copy
import subprocess
import sys
import tomllib
from importlib.resources import files

import numpy as np
import pytest

import nsctrl
from nsctrl import Robot, simulate
from nsctrl.construction import perturbed
from nsctrl.spec import ConfigError, scenario_from_dict

BASE = files("nsctrl") / "scenarios"
PAPER = tomllib.loads((BASE / "paper.toml").read_text())


def scenario(changes: dict, duration: float = 2.0, name: str = "paper"):
    d = copy.deepcopy(PAPER if name == "paper" else tomllib.loads((BASE / f"{name}.toml").read_text()))
    d["duration"] = duration
    d.update(copy.deepcopy(changes))
    return scenario_from_dict(d, "dist.toml", base=BASE)


FORCE = {"disturbance": {"tip_force": {"kind": "step", "force": [0.0, -20.0], "start": 1.0,
                                       "stop": 1.5}}}
TORQUE = {"disturbance": {"joint_torque": {"kind": "sine", "torque": [2.0, 0.0, 0.0, 1.0],
                                           "start": 0.5, "stop": 1.5, "frequency": 3.0}}}


def test_tip_force_is_J_transpose_F_inside_its_interval():
    sc = scenario(FORCE)
    res = simulate(sc)
    robot = Robot(sc.robot)
    inside = (res.t >= 1.0) & (res.t < 1.5)
    expected = np.array([robot.J(q).T @ np.array([0.0, -20.0]) for q in res.q[inside]])
    assert np.abs(res.tau_ext[inside] - expected).max() < 1e-12
    assert not res.tau_ext[~inside].any()
    # the arm is pushed off its undisturbed path and the work-space observer brings it back
    off = np.linalg.norm(res.e_x - simulate(scenario({})).e_x, axis=1)
    assert off[res.t < 1.0].max() == 0.0 and off.max() > 1e-4  # measured 0.41 mm (20 N)
    assert off[-1] < off.max() / 10


def test_joint_torque_sine():
    res = simulate(scenario(TORQUE))
    t = res.t
    w = np.where((t >= 0.5) & (t < 1.5), np.sin(2 * np.pi * 3.0 * (t - 0.5)), 0.0)
    assert np.abs(res.tau_ext - np.outer(w, [2.0, 0.0, 0.0, 1.0])).max() < 1e-12


def test_noise_is_seeded_white_and_recorded():
    noise = {"noise": {"q_std": 1e-4, "dq_std": [1e-2, 1e-2, 2e-2, 2e-2], "seed": 11}}
    a, b = simulate(scenario(noise, 1.0)), simulate(scenario(noise, 1.0))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.q_meas, b.q_meas)
    other = simulate(scenario({"noise": {**noise["noise"], "seed": 12}}, 1.0))
    assert not np.array_equal(a.q_meas, other.q_meas)
    nq, ndq = a.q_meas - a.q, a.dq_meas - a.dq
    # 1,001 samples per joint: the sample standard deviation within 10 %
    assert np.allclose(nq.std(0), 1e-4, rtol=0.1)
    assert np.allclose(ndq.std(0), [1e-2, 1e-2, 2e-2, 2e-2], rtol=0.1)
    assert abs(np.corrcoef(nq[:-1, 0], nq[1:, 0])[0, 1]) < 0.1  # white
    assert "q_meas" in a.arrays() and simulate(scenario({}, 0.1)).q_meas is None


def test_plant_error_changes_the_plant_only():
    sc = scenario({"plant": {"mass_scale": 1.3, "inertia_scale": [1.3, 1.3, 1.0, 0.7]}})
    nominal = Robot(sc.robot)
    res = simulate(sc)
    heavy = perturbed(sc.robot, sc.plant)
    assert heavy.masses == pytest.approx([1.3 * m for m in sc.robot.masses], rel=1e-15)
    same = simulate(sc, plant=Robot(heavy), model=nominal)
    assert np.array_equal(res.q, same.q)
    assert not np.array_equal(res.q, simulate(scenario({})).q)
    unity = scenario({"plant": {"mass_scale": 1.0}})
    assert np.array_equal(simulate(unity).q, simulate(scenario({})).q)


def test_panda_payload_as_plant_error_and_tip_force():
    sc = scenario({"plant": {"payload": {"mass": 1.0, "com": [0.0, 0.0, 0.05]}},
                   "disturbance": {"tip_force": {"force": [0.0, 0.0, -15.0], "start": 2.0,
                                                 "stop": 2.5}}},
                  duration=5.0, name="panda-pose")
    res = simulate(sc)
    assert res.tau_ext[(res.t >= 2.0) & (res.t < 2.5)].any()
    off = np.linalg.norm(res.e_x[:, :3], axis=1)
    assert off[(res.t >= 2.0) & (res.t < 3.0)].max() > 1e-4  # measured 0.19 mm (15 N)
    assert off[-1] < 1e-4 and np.linalg.norm(res.e_x[-1, 3:]) < 1e-3


@pytest.mark.parametrize("changes, field, problem", [
    ({"disturbance": {"tip_force": {"force": [1.0, 2.0, 3.0]}}}, "disturbance.tip_force.force",
     "expected 2 entries (x, y)"),
    ({"disturbance": {"tip_force": {"force": [1.0, 2.0], "start": 2.0, "stop": 1.0}}},
     "disturbance.tip_force.stop", "must be > start"),
    ({"disturbance": {"joint_torque": {"kind": "sine", "torque": [1, 0, 0, 0]}}},
     "disturbance.joint_torque.frequency", "a sine needs a frequency > 0"),
    ({"disturbance": {"joint_torque": {"kind": "pulse", "torque": [1, 0, 0, 0]}}},
     "disturbance.joint_torque.kind", "expected one of"),
    ({"disturbance": {"wind": {}}}, "disturbance.wind", "unknown key"),
    ({"noise": {"q_std": -1e-3}}, "noise.q_std", "must be >= 0"),
    ({"noise": {"dq_std": [0.1, 0.1]}}, "noise.dq_std", "expected 4 entries"),
    ({"noise": {"seed": -1}}, "noise.seed", "must be in 0 .. 2**63 - 1"),
    ({"plant": {"mass_scale": 0.0}}, "plant.mass_scale", "must be > 0"),
    ({"plant": {"payload": {"mass": 1.0}}}, "plant.payload", "a payload needs a URDF arm"),
])
def test_bad_disturbance_fields(changes, field, problem):
    with pytest.raises(ConfigError) as e:
        scenario(changes)
    assert e.value.field == field and problem in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


def test_cli_bad_disturbance_exit_2(tmp_path):
    text = (BASE / "paper.toml").read_text().replace('preset = "paper"', 'preset = "paper"') + \
        '\n[noise]\nq_std = "lots"\n'
    (tmp_path / "sc.toml").write_text(text)
    r = subprocess.run([sys.executable, "-m", "nsctrl.sim", "sc.toml", "--no-plots", "--out", "out"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    (line,) = r.stderr.splitlines()
    assert "sc.toml: noise.q_std = 'lots'" in line, line
    assert not (tmp_path / "out").exists()


def test_metrics_peak_deviations_after_the_disturbance_start():
    from nsctrl.metrics import compute_metrics

    both = {"disturbance": {**FORCE["disturbance"], **TORQUE["disturbance"]}}
    res = simulate(scenario(both))
    m = compute_metrics(res)
    after = res.t >= 0.5  # the earlier start: the joint torque's
    assert m["disturbance_start_s"] == 0.5
    e_x = np.linalg.norm(res.x - res.x_cmd, axis=1)
    assert m["peak_work_deviation_after_disturbance_m"] == e_x[after].max()
    assert m["peak_joint_deviation_after_disturbance_rad"] == {
        f"q{j + 1}": np.abs(res.q[after, j] - res.q_cmd[after, j]).max() for j in (0, 3)}
    assert "disturbance_start_s" not in compute_metrics(simulate(scenario({}, 0.5)))
    late = {"disturbance": {"tip_force": {"force": [0.0, -1.0], "start": 3.0, "stop": 4.0}}}
    m = compute_metrics(simulate(scenario(late)))  # the run ends at 2 s, before the force
    assert m["peak_work_deviation_after_disturbance_m"] is None
    assert m["peak_joint_deviation_after_disturbance_rad"] == {"q1": None, "q4": None}
    pose = compute_metrics(simulate(scenario(
        {"disturbance": {"tip_force": {"force": [0.0, 0.0, -5.0], "start": 0.5}}}, 1.0, "panda-pose")))
    assert pose["peak_orientation_deviation_after_disturbance_rad"] > 0
    assert list(pose["peak_joint_deviation_after_disturbance_rad"]) == ["panda_joint3"]


@pytest.mark.parametrize("name", ["paper", "panda-pose"])
def test_no_disturbance_equals_a_zero_one_bit_for_bit(name):
    """nsctrl/csrc/loop.c skips the disturbance function when d is all zero (no
    [disturbance]); a disturbance of zero force and torque over an interval (d not all zero:
    the function is called every period and gives +0.0) must give the same run bit for bit
    (tolerance 0: the skipped call's tau_ext is +0.0 exactly, as the call's)."""
    m = 3 if name.startswith("panda") else 2
    zero = {"disturbance": {"tip_force": {"force": [0.0] * m, "start": 0.1, "stop": 0.3},
                            "joint_torque": {"kind": "sine", "torque": [0.0] * (7 if m == 3 else 4),
                                             "start": 0.2, "frequency": 5.0}}}
    a, b = simulate(scenario({}, 0.5, name)), simulate(scenario(zero, 0.5, name))
    assert a.completed and b.completed and len(a.t) == len(b.t) == 501
    for field in ("q", "dq", "tau", "e_x", "tau_dis_hat", "cond_JJT"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
