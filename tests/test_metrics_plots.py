"""Tests of nsctrl.metrics and nsctrl.plots on synthetic results with analytic signals.

Every signal converges exponentially, so the metrics are known in closed form:
with e(t) = e0 exp(-t/tc), |e| <= 0.02 e0 from t* = tc ln 50 on, so the reach time
is the first sample at or after t*, and the settling time (last sample outside the
band) is the last sample before t*. Sampled means are geometric series.
"""

import matplotlib

matplotlib.use("Agg")

import json
import math
from types import SimpleNamespace

import matplotlib.figure
import numpy as np
import pytest

from nsctrl import metrics, plots  # noqa: E402
from nsctrl.spec import load_scenario  # noqa: E402

T, N = 10.0, 10001                       # 1 ms sampling
DT = T / (N - 1)
LINKS = np.array([0.2650, 0.2450, 0.1950, 0.1785])
Q0 = np.array([np.pi / 3, -np.pi / 6, np.pi / 6, np.pi / 6])
Q_FINAL = np.array([np.pi / 8, -np.pi / 6, np.pi / 6, np.pi / 6 + 1e-4])  # q4 moves 0.1 mrad
TC_Q = np.array([0.5, 1.0, 1.0, 0.8])    # joint time constants, s
X0 = np.array([0.3, 0.6])
X_CMD = np.array([0.5, 0.5])
TC_X = 0.4                               # work-space time constant, s
TAU_PEAK = np.array([12.0, 5.0, 2.0, 0.5])
LN50 = math.log(50.0)


def forward_points(q):
    """Base, joints 2..n and tip of the planar arm, (N, n+1, 2)."""
    angles = np.cumsum(q, axis=1)
    steps = LINKS[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return np.concatenate([np.zeros((len(q), 1, 2)), np.cumsum(steps, axis=1)], axis=1)


def synthetic_result(controller="pid", tc_x=TC_X):
    t = np.linspace(0.0, T, N)
    decay_q = np.exp(-t[:, None] / TC_Q)
    q = Q_FINAL + (Q0 - Q_FINAL) * decay_q
    x = X_CMD + (X0 - X_CMD) * np.exp(-t[:, None] / tc_x)
    zeros = np.zeros((N, 4))
    return SimpleNamespace(
        scenario=load_scenario("paper"), controller=controller, t=t, q=q, dq=-(Q0 - Q_FINAL) * decay_q / TC_Q,
        x=x, xd=np.gradient(x, t, axis=0), x_cmd=np.tile(X_CMD, (N, 1)),
        q_cmd=np.tile(Q_FINAL, (N, 1)), tau=-TAU_PEAK * np.exp(-t[:, None]),
        xdd_dis_hat=np.zeros((N, 2)), tau_dis_hat=zeros, qdd_ref_null=zeros,
        points=forward_points(q), tracked=(0, 3),
    )


@pytest.fixture(scope="module")
def result():
    return synthetic_result()


@pytest.fixture(scope="module")
def m(result):
    return metrics.compute_metrics(result)


def _assert_plain(value):
    """Only JSON-native Python types, no numpy scalars."""
    if isinstance(value, dict):
        for v in value.values():
            _assert_plain(v)
    else:
        assert value is None or type(value) in (float, str), (value, type(value))


def test_metrics_are_plain_json(m):
    _assert_plain(m)
    assert json.loads(json.dumps(m)) == m


def test_final_errors(m):
    e0 = np.linalg.norm(X0 - X_CMD)
    assert m["final_work_error_m"] == pytest.approx(e0 * math.exp(-T / TC_X), rel=1e-9)
    step = np.abs(Q0 - Q_FINAL)
    assert m["final_joint_error_rad"].keys() == {"q1", "q4"}
    assert m["final_joint_error_rad"]["q1"] == pytest.approx(step[0] * math.exp(-T / TC_Q[0]), rel=1e-9)
    assert m["final_joint_error_rad"]["q4"] == pytest.approx(step[3] * math.exp(-T / TC_Q[3]), rel=1e-6)


def test_reach_time_and_peak_after_reach(m):
    t_star = TC_X * LN50
    assert t_star <= m["reach_time_s"] < t_star + DT
    e0 = np.linalg.norm(X0 - X_CMD)
    # monotone decay: the peak after reach is the error at the reach sample, just under 2 %
    assert m["peak_work_deviation_after_reach_m"] == pytest.approx(
        e0 * math.exp(-m["reach_time_s"] / TC_X), rel=1e-9)
    assert 0.02 * e0 * math.exp(-DT / TC_X) < m["peak_work_deviation_after_reach_m"] <= 0.02 * e0


def test_settling_times(m):
    s = m["settling_time_s"]
    assert s.keys() == {"x", "y", "q1", "q4"}
    for axis in ("x", "y"):
        assert TC_X * LN50 - DT < s[axis] < TC_X * LN50
    assert TC_Q[0] * LN50 - DT < s["q1"] < TC_Q[0] * LN50
    # q4 moves 1e-4 rad < 1e-3 rad: band 0.02 * 1e-3, left when 1e-4 exp(-t/tc) <= 2e-5
    t4 = TC_Q[3] * math.log(5.0)
    assert t4 - DT < s["q4"] < t4


def test_rms_null_error(m):
    # mean over samples of sum_j a_j^2 exp(-2 t_k / tc_j): geometric series in k
    a = np.abs(Q0 - Q_FINAL)[[0, 3]]
    r = np.exp(-2 * DT / TC_Q[[0, 3]])
    mean_sq = np.sum(a**2 * (1 - r**N) / (N * (1 - r)))
    assert m["rms_null_error_rad"] == pytest.approx(math.sqrt(mean_sq), rel=1e-9)
    continuous = np.sum(a**2 * TC_Q[[0, 3]] / (2 * T) * (1 - np.exp(-2 * T / TC_Q[[0, 3]])))
    assert m["rms_null_error_rad"] == pytest.approx(math.sqrt(continuous), rel=1e-3)


def test_peak_torques(m):
    assert m["peak_tau_Nm"] == pytest.approx({f"tau{j + 1}": v for j, v in enumerate(TAU_PEAK)}, rel=1e-12)
    assert m["peak_tau_max_Nm"] == pytest.approx(TAU_PEAK.max(), rel=1e-12)


def test_not_reached_not_settled_and_never_outside():
    slow = synthetic_result(tc_x=100.0)          # x still far from x_cmd at T
    slow.q[:, 3] = slow.q_cmd[:, 3] = Q0[3]      # q4 on its command throughout
    m = metrics.compute_metrics(slow)
    assert m["reach_time_s"] is None
    assert m["peak_work_deviation_after_reach_m"] is None
    assert m["settling_time_s"]["x"] is None and m["settling_time_s"]["y"] is None
    assert m["settling_time_s"]["q4"] == 0.0
    json.dumps(m)


def test_format_metrics(m):
    other = dict(m, controller="nso", reach_time_s=None)
    text = metrics.format_metrics({"pid": m, "nso": other})
    lines = text.splitlines()
    assert lines[0].split() == ["metric", "pid", "nso"]
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:]}
    assert "controller" not in rows
    assert rows["reach_time_s"] == [f"{m['reach_time_s']:.4g}", "-"]
    assert rows["settling_time_s.q1"][0] == f"{m['settling_time_s']['q1']:.4g}"
    assert rows["peak_tau_Nm.tau4"] == ["0.5", "0.5"]
    # right-aligned columns: every value row ends at the header's width
    assert {len(line) for line in lines[2:]} == {len(lines[0])}


@pytest.fixture
def ax():
    return matplotlib.figure.Figure().subplots()


def test_plot_work_position(result):
    for axis in (0, 1):
        a = matplotlib.figure.Figure().subplots()
        assert plots.plot_work_position(a, result, axis=axis) is a
        solid, cmd = a.get_lines()
        assert cmd.get_linestyle() == "--" and solid.get_color() == cmd.get_color()
        np.testing.assert_array_equal(cmd.get_ydata(), result.x_cmd[:, axis])
        assert "[m]" in a.get_ylabel() and "[s]" in a.get_xlabel()


def test_plot_joint_angles(ax, result):
    assert plots.plot_joint_angles(ax, result) is ax
    lines = ax.get_lines()
    assert len(lines) == 4 + 2
    for line, j in zip(lines[4:], result.tracked):
        assert line.get_linestyle() == "--"
        assert line.get_color() == lines[j].get_color()


def test_plot_arm(ax, result):
    assert plots.plot_arm(ax, result, instants=5) is ax
    lines = ax.get_lines()
    assert len(lines) == 5 + 2                       # arms, tip path, target
    np.testing.assert_allclose(lines[0].get_xydata(), result.points[0])
    np.testing.assert_allclose(lines[4].get_xydata(), result.points[-1])
    assert ax.get_aspect() == 1.0


def test_plot_work_and_null_error(result):
    results = {"pid": result, "nso": synthetic_result("nso")}
    a = matplotlib.figure.Figure().subplots()
    assert plots.plot_work_error(a, results) is a
    assert len(a.get_lines()) == 2 and a.get_yscale() == "log"
    b = matplotlib.figure.Figure().subplots()
    assert plots.plot_null_error(b, results) is b
    assert len(b.get_lines()) == 2 * 2


def test_plot_torques(ax, result):
    assert plots.plot_torques(ax, result) is ax
    assert len(ax.get_lines()) == 4


@pytest.mark.parametrize("build, title", [
    (lambda: plots.figure_responses(synthetic_result("pid")), "null-space PID"),
    (lambda: plots.figure_responses(synthetic_result("nso")), "null-space observer"),
    (lambda: plots.figure_arm(synthetic_result("nso")), "null-space observer"),
    (lambda: plots.figure_comparison({"pid": synthetic_result("pid"),
                                      "nso": synthetic_result("nso")}), "Comparison"),
])
def test_figures_save_to_png(tmp_path, build, title):
    fig = build()
    assert isinstance(fig, matplotlib.figure.Figure)
    assert title in fig.get_suptitle()
    path = tmp_path / "figure.png"
    fig.savefig(path)
    assert path.stat().st_size > 1000
