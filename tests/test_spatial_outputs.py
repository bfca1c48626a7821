"""Metrics, figures and CLI output of the spatial (Panda) scenarios, on shortened runs.

The metrics are checked against the raw arrays of the run, recomputed here without
nsctrl.metrics (closest approach to the limits, torque fractions, settling times,
the orientation error against the tip pose), and the figures by what they contain
(axes, lines, scales) and that they are written. The simulations are deterministic
(no random input); durations are cut with dataclasses.replace to keep this fast.
"""

import matplotlib

matplotlib.use("Agg")

import dataclasses
import json
import math

import matplotlib.figure
import numpy as np
import pytest

from nsctrl import metrics, plots
from nsctrl import sim as cli
from nsctrl.spec import load_scenario
from nsctrl.model import Robot
from nsctrl.simulation import simulate

POSE_DURATION = 1.0      # s: the pose is reached (2 %) at about 0.5 s
POSITION_DURATION = 0.6  # s


def _runs(name, duration):
    sc = dataclasses.replace(load_scenario(name), duration=duration)
    return {c: simulate(sc.with_controller(c)) for c in sc.controller_names()}


@pytest.fixture(scope="module")
def panda():
    return Robot.panda()


@pytest.fixture(scope="module")
def pose_runs():
    return _runs("panda-pose", POSE_DURATION)


@pytest.fixture(scope="module")
def position_runs():
    return _runs("panda-position", POSITION_DURATION)


@pytest.fixture(scope="module")
def pose_metrics(pose_runs, panda):
    return {c: metrics.compute_metrics(r, panda) for c, r in pose_runs.items()}


def _plain(value):
    if isinstance(value, dict):
        return all(_plain(v) for v in value.values())
    return value is None or type(value) in (float, str, bool)


def _last_outside(t, y, y0, y_final):
    """Settling time recomputed: the last sample outside 0.02 max(|y_final - y0|, 1e-3)."""
    band = 0.02 * max(abs(y_final - y0), 1e-3)
    out = [k for k in range(len(t)) if abs(y[k] - y_final) > band]
    return 0.0 if not out else (None if out[-1] == len(t) - 1 else float(t[out[-1]]))


def _rotation_angle(R):
    return math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))


# -- metrics --------------------------------------------------------------------------------


def test_pose_metrics_keys_and_json(pose_metrics):
    for m in pose_metrics.values():
        assert _plain(m) and json.loads(json.dumps(m)) == m
        assert list(m["settling_time_s"]) == ["x", "y", "z", "rx", "ry", "rz", "panda_joint3"]
        assert list(m["final_joint_error_rad"]) == ["panda_joint3"]
        names = [f"panda_joint{j}" for j in range(1, 8)]
        for key in ("peak_tau_Nm", "peak_tau_fraction", "limit_margin_rad", "limit_side"):
            assert list(m[key]) == names, key


def test_pose_errors_from_the_raw_arrays(pose_runs, pose_metrics, panda):
    R_cmd = np.asarray(pose_runs["pid"].scenario.work.R_cmd())
    for c, r in pose_runs.items():
        m = pose_metrics[c]
        assert m["final_work_error_m"] == pytest.approx(np.linalg.norm(r.e_x[-1, :3]), rel=1e-9, abs=1e-15)
        assert m["final_orientation_error_rad"] == pytest.approx(np.linalg.norm(r.e_x[-1, 3:]), rel=1e-12)
        assert m["final_work_error_m"] < 3e-3 and m["final_orientation_error_rad"] < 1e-2
        # the orientation columns are the angle of R_cmd R(q)^T, checked from the tip pose
        for k in range(0, 200, 20):  # the first 0.2 s, angles of 0.52 down to ~0.1 rad
            angle = _rotation_angle(R_cmd @ panda.pose(r.q[k])[:3, :3].T)
            assert np.linalg.norm(metrics.orientation_error(r)[k]) == pytest.approx(angle, abs=1e-9)
        assert metrics.orientation_error(r)[0] == pytest.approx([0, 0, math.pi / 6], abs=1e-9)
        e_o = np.linalg.norm(r.e_x[:, 3:], axis=1)
        first = np.flatnonzero(e_o <= 0.02 * e_o[0])[0]
        assert m["orientation_reach_time_s"] == pytest.approx(r.t[first], abs=1e-12)
        assert m["peak_orientation_deviation_after_reach_rad"] == pytest.approx(e_o[first:].max(), rel=1e-12)


def test_pose_settling_times_recomputed(pose_runs, pose_metrics):
    for c, r in pose_runs.items():
        s = pose_metrics[c]["settling_time_s"]
        for i, axis in enumerate("xyz"):
            assert s[axis] == _last_outside(r.t, r.x[:, i], r.x[0, i], r.x_cmd[-1, i]), axis
        for i, axis in enumerate(("rx", "ry", "rz")):
            assert s[axis] == _last_outside(r.t, r.e_x[:, 3 + i], r.e_x[0, 3 + i], 0.0), axis
        assert s["panda_joint3"] == _last_outside(r.t, r.q[:, 2], r.q[0, 2], r.q_cmd[-1, 2])
        assert 0.3 < s["rz"] < 0.8   # the 30 degree turn about z settles with the position


def test_peak_torques_and_effort_fractions(pose_runs, pose_metrics, panda):
    effort = panda.limits.effort
    for c, r in pose_runs.items():
        m = pose_metrics[c]
        peak = np.abs(r.tau).max(axis=0)
        assert list(m["peak_tau_Nm"].values()) == pytest.approx(peak, rel=1e-12)
        assert list(m["peak_tau_fraction"].values()) == pytest.approx(peak / effort, rel=1e-12)
        assert m["peak_tau_fraction_max"] == pytest.approx(max(peak / effort), rel=1e-12)
        assert m["peak_tau_fraction_max"] <= 1 + 1e-12    # the effort limits clip tau


def test_closest_approach_to_the_limits(pose_runs, pose_metrics, panda):
    lo, hi = panda.limits.lower, panda.limits.upper
    for c, r in pose_runs.items():
        m = pose_metrics[c]
        for j, name in enumerate(panda.joint_names):
            to_lo = min(r.q[k, j] - lo[j] for k in range(len(r.t)))
            to_hi = min(hi[j] - r.q[k, j] for k in range(len(r.t)))
            assert m["limit_margin_rad"][name] == pytest.approx(min(to_lo, to_hi), abs=1e-15)
            assert m["limit_side"][name] == ("lower" if to_lo <= to_hi else "upper")
        closest = min(m["limit_margin_rad"], key=m["limit_margin_rad"].get)
        assert m["closest_limit_joint"] == closest == "panda_joint4"
        assert m["closest_limit_margin_rad"] == m["limit_margin_rad"][closest] > 0
        assert m["left_limits"] is False


def test_a_joint_outside_its_range_is_reported(pose_runs, panda):
    r = pose_runs["nso"]
    q = r.q.copy()
    upper6 = panda.limits.upper[5]
    q[50:60, 5] = upper6 + 0.01                     # joint 6 beyond its upper limit for 10 samples
    m = metrics.compute_metrics(dataclasses.replace(r, q=q), panda)
    assert m["left_limits"] is True
    assert m["closest_limit_joint"] == "panda_joint6" and m["limit_side"]["panda_joint6"] == "upper"
    assert m["closest_limit_margin_rad"] == pytest.approx(-0.01, abs=1e-12)


def test_position_task_metrics(position_runs, panda):
    for c, r in position_runs.items():
        m = metrics.compute_metrics(r)             # the robot from the result's scenario
        assert "final_orientation_error_rad" not in m and "orientation_reach_time_s" not in m
        assert list(m["settling_time_s"]) == ["x", "y", "z", "panda_joint1", "panda_joint3",
                                              "panda_joint5", "panda_joint7"]
        assert m["final_work_error_m"] == pytest.approx(np.linalg.norm(r.x[-1] - r.x_cmd[-1]), rel=1e-12)
        e_null = r.q_cmd[:, [0, 2, 4, 6]] - r.q[:, [0, 2, 4, 6]]
        assert m["rms_null_error_rad"] == pytest.approx(np.sqrt(np.mean(np.sum(e_null**2, axis=1))), rel=1e-12)


def test_planar_metrics_keep_their_keys():
    sc = dataclasses.replace(load_scenario("paper"), duration=0.5)
    m = metrics.compute_metrics(simulate(sc))
    assert list(m) == ["controller", "final_work_error_m", "final_joint_error_rad", "reach_time_s",
                       "peak_work_deviation_after_reach_m", "settling_time_s", "rms_null_error_rad",
                       "peak_tau_Nm", "peak_tau_max_Nm"]
    assert list(m["settling_time_s"]) == ["x", "y", "q1", "q4"]
    assert list(m["peak_tau_Nm"]) == ["tau1", "tau2", "tau3", "tau4"]


def test_summary_table_shows_both_kinds(pose_metrics):
    text = metrics.format_metrics(pose_metrics, summary=True)
    rows = {line.split()[0]: line.split()[1:] for line in text.splitlines()[2:]}
    assert list(rows)[:2] == ["final_work_error_m", "final_orientation_error_rad"]
    assert rows["closest_limit_joint"] == ["panda_joint4", "panda_joint4"]
    assert rows["left_limits"] == ["no", "no"]
    assert "peak_tau_Nm.panda_joint1" not in rows      # per-joint torques: full table only
    assert "peak_tau_Nm.panda_joint1" in metrics.format_metrics(pose_metrics)


# -- figures --------------------------------------------------------------------------------


def _save(fig, path):
    fig.savefig(path)
    assert path.stat().st_size > 20_000, path
    return fig


def test_responses_figure_pose(pose_runs, panda, tmp_path):
    r = pose_runs["pid"]
    fig = _save(plots.figure_responses(r, robot=panda), tmp_path / "responses.png")
    axes = fig.get_axes()
    assert len(axes) == 7 and "pose task" in fig.get_suptitle()
    labels = [a.get_ylabel() for a in axes]
    assert labels[0] == "position error [mm]" and "orientation error" in labels[1]
    assert [axes[i].get_yscale() for i in (2, 3)] == ["log", "log"]   # the norms
    np.testing.assert_allclose(axes[0].get_lines()[1].get_ydata(), 1e3 * (r.x_cmd[:, 1] - r.x[:, 1]))
    np.testing.assert_allclose(axes[1].get_lines()[2].get_ydata(), r.e_x[:, 5])
    joints, limits, torques = axes[4:]
    assert len(joints.get_lines()) == 7 + 1        # every joint and the joint-3 command
    lo, hi = panda.limits.lower, panda.limits.upper
    np.testing.assert_allclose(limits.get_lines()[0].get_ydata(), 100 * (r.q[:, 0] - lo[0]) / (hi[0] - lo[0]))
    assert limits.get_ylim() == (-5, 105)
    np.testing.assert_allclose(torques.get_lines()[3].get_ydata(), r.tau[:, 3] / 87.0)


def test_responses_figure_position(position_runs, tmp_path):
    fig = _save(plots.figure_responses(position_runs["nso"]), tmp_path / "responses.png")
    assert len(fig.get_axes()) == 5 and "position task" in fig.get_suptitle()
    assert not any("orientation" in a.get_ylabel() for a in fig.get_axes())


@pytest.mark.parametrize("task, frames", [("pose", 3), ("position", 2)])
def test_arm_figure(pose_runs, position_runs, panda, tmp_path, task, frames):
    r = (pose_runs if task == "pose" else position_runs)["pid"]
    fig = _save(plots.figure_arm(r, robot=panda, instants=5), tmp_path / "arm.png")
    ax3, top, front = fig.get_axes()
    assert ax3.name == "3d" and top.name == front.name == "rectilinear"
    lines = ax3.get_lines()
    # base, 5 arms, tip path, target, then 3 axes per frame (target (pose), initial, final)
    assert len(lines) == 1 + 5 + 1 + 1 + 3 * frames
    np.testing.assert_allclose(np.array(lines[1].get_data_3d()).T, r.points[0])
    np.testing.assert_allclose(np.array(lines[5].get_data_3d()).T, r.points[-1])
    final_x = np.array(lines[-3].get_data_3d())     # the final tip frame's x axis, red
    np.testing.assert_allclose(final_x[:, 0], r.x[-1], atol=1e-12)
    np.testing.assert_allclose(final_x[:, 1] - final_x[:, 0], 0.1 * panda.pose(r.q[-1])[:3, 0], atol=1e-12)
    assert lines[-3].get_color() == "tab:red"
    spans = [np.diff(lim)[0] for lim in (ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3, rel=1e-9)   # equal scales
    assert top.get_xlabel() == "x [m]" and top.get_ylabel() == "y [m]"
    assert front.get_xlabel() == "y [m]" and front.get_ylabel() == "z [m]"


def test_comparison_figure(pose_runs, position_runs, tmp_path):
    fig = _save(plots.figure_comparison(pose_runs), tmp_path / "pose.png")
    axes = fig.get_axes()
    assert len(axes) == 4 and [a.get_yscale() for a in axes] == ["log", "log", "linear", "log"]
    assert [len(a.get_lines()) for a in axes] == [3, 3, 2, 2]   # two controllers (+ the 2 % line)
    fig = _save(plots.figure_comparison(position_runs), tmp_path / "position.png")
    assert len(fig.get_axes()) == 3
    assert len(fig.get_axes()[1].get_lines()) == 2 * 4         # four null-space joints each


def test_planar_results_get_the_planar_figures():
    sc = dataclasses.replace(load_scenario("paper"), duration=0.2)
    r = simulate(sc)
    assert len(plots.figure_responses(r).get_axes()) == 3
    assert plots.figure_arm(r).get_axes()[0].name == "rectilinear"


# -- the CLI --------------------------------------------------------------------------------


def test_cli_writes_the_spatial_outputs(tmp_path, capsys):
    text = open(load_scenario("panda-pose").path).read()
    assert "duration = 10.0" in text
    (tmp_path / "short.toml").write_text(text.replace("duration = 10.0", "duration = 0.3"))
    out = tmp_path / "res"
    assert cli.main([str(tmp_path / "short.toml"), "--out", str(out), "--quiet"]) == 0
    for name in ("pid.npz", "nso.npz", "pid.csv", "nso.csv", "metrics.json", "pid_responses.png",
                 "pid_arm.png", "nso_responses.png", "nso_arm.png", "comparison.png"):
        assert (out / name).stat().st_size > 0, name
    with np.load(out / "pid.npz") as z:
        assert z["e_x"].shape == (301, 6) and z["points"].shape == (301, 8, 3)
    header = (out / "nso.csv").read_text().splitlines()[0].split(",")
    assert [h for h in header if h.startswith("e_x")] == [f"e_x{i}" for i in range(1, 7)]
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["pid"]["limit_side"]["panda_joint4"] == "lower" and m["nso"]["left_limits"] is False
    stdout = capsys.readouterr().out
    assert "final_orientation_error_rad" in stdout and "closest_limit_joint" in stdout
    assert f"all metrics: {out / 'metrics.json'}" in stdout
