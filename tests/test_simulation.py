"""Section 4 of the chapter: the controllers on Table 1's arm, compiled vs NumPy, CLI."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from nsctrl.spec import load_scenario
from nsctrl.controller import Controller, nominal_inertia
from nsctrl.model import Robot
from nsctrl.simulation import SimulationError, simulate
from nsctrl import sim as cli
from reference_controller import ReferenceController

KINDS = ("pid", "nso")


def short(sc, duration, **kw):
    return dataclasses.replace(sc, duration=duration, record_every=1, **kw)


@pytest.fixture(scope="module")
def paper_runs():
    base = load_scenario("paper")
    return {k: simulate(base.with_controller(k)) for k in KINDS}


@pytest.mark.parametrize("kind", KINDS)
def test_paper_converges(paper_runs, kind):
    r = paper_runs[kind]
    assert r.t[-1] == pytest.approx(10.0, abs=1e-12)
    assert np.linalg.norm(r.x[-1] - np.array([0.5, 0.5])) < 1e-4
    assert abs(r.q[-1, 0] - math.pi / 8) < 1e-3
    assert abs(r.q[-1, 3] - math.pi / 12) < 1e-3
    # x reported by the controller is f(q) of the recorded state
    robot = Robot.paper()
    assert np.allclose(r.x[-1], robot.fk(r.q[-1]), atol=1e-14)
    assert r.tracked == (0, 3)


def test_paper_runs_fast(paper_runs):
    # generous bound against a broken (Python-level) loop; speed targets live in `make bench`
    assert paper_runs["pid"].wall_time < 5.0


@pytest.mark.parametrize("kind", KINDS)
def test_work_space_observer_matters(paper_runs, kind):
    """Without the observer the work-space error caused by the null-space input (11) stays."""
    base = load_scenario("paper", controller=kind)
    off = simulate(dataclasses.replace(base, work=dataclasses.replace(base.work, observer=False)))
    on = paper_runs[kind]

    def transient(r):
        e = np.linalg.norm(r.x - r.x_cmd, axis=1)
        return e[r.t > 0.5].max()

    # measured: pid 0.134 m vs 0.0153 m, nso 0.097 m vs 0.0039 m
    assert transient(off) > 5 * transient(on)
    assert transient(off) > 0.05


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("scenario", ["paper", "paper-realistic"])
def test_compiled_controller_equals_numpy(kind, scenario):
    """Step for step, the generated C equals docs/controller.md written in NumPy."""
    sc = short(load_scenario(scenario, controller=kind), 0.2)
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    ref = ReferenceController(sc, robot, nominal_inertia(sc, robot), kind)
    q, dq = np.array(sc.q0, float), np.array(sc.dq0, float)
    worst = 0.0
    for _ in range(sc.n_periods):
        tau, tau_ref = ctrl.step(q, dq), ref.step(q, dq)
        worst = max(worst, np.max(np.abs(tau - tau_ref)) / max(1.0, np.max(np.abs(tau_ref))))
        q, dq = robot.rk4_step(q, dq, tau, sc.Ts)
    assert worst < 1e-12
    assert np.all(np.isfinite(q))


@pytest.mark.parametrize("kind", KINDS)
def test_python_stepped_controller_equals_compiled_loop(kind):
    sc = short(load_scenario("paper", controller=kind), 0.3)
    res = simulate(sc)
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0, float), np.array(sc.dq0, float)
    qs = [q]
    for _ in range(sc.n_periods):
        tau = ctrl.step(q, dq)
        q, dq = robot.rk4_step(q, dq, tau, sc.Ts)
        qs.append(q)
    assert np.array_equal(np.array(qs), res.q)
    assert ctrl.k == sc.n_periods
    assert set(ctrl.state) == {"w", "eta_W", "xi_d", "z" if kind == "pid" else "xi_N"}


@pytest.mark.parametrize("kind", KINDS)
def test_realistic_converges(kind):
    """Quantised encoders, pseudo-differentiated velocity and torque limits: looser tolerance."""
    sc = load_scenario("paper-realistic", controller=kind)
    r = simulate(sc)
    lim = np.asarray(sc.robot.tau_max())
    assert np.all(np.abs(r.tau) <= lim + 1e-12)
    assert np.linalg.norm(r.x[-1] - r.x_cmd[-1]) < 1e-3
    assert abs(r.q[-1, 0] - math.pi / 8) < 5e-3
    assert abs(r.q[-1, 3] - math.pi / 12) < 5e-3


def test_controller_initial_state_is_rest_consistent():
    sc = load_scenario("paper")
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    st = ctrl.state
    J_n = nominal_inertia(sc, robot)
    assert np.allclose(st["xi_d"], robot.g(sc.q0), rtol=1e-14)  # dq0 = 0: estimate = g(q0)
    assert np.allclose(st["w"], sc.q0) and np.allclose(st["eta_W"], 0) and np.allclose(st["z"], 0)
    assert np.allclose(J_n, np.diag(robot.R(sc.q0)))


def test_divergence_is_reported_with_time_and_cause():
    base = load_scenario("paper")
    sc = dataclasses.replace(base, dob=dataclasses.replace(base.dob, g_dis=1000.0), duration=1.0)
    with pytest.raises(SimulationError, match=r"diverged at t = 0\.\d+ s.*sampling margin") as info:
        simulate(sc)
    assert info.value.result is not None and not info.value.result.completed


def test_cli_writes_everything(tmp_path, capsys):
    out = tmp_path / "res"
    assert cli.main(["paper", "--controller", "both", "--out", str(out), "--quiet"]) == 0
    for name in ("pid.npz", "nso.npz", "pid.csv", "nso.csv", "metrics.json", "pid_responses.png",
                 "pid_arm.png", "nso_responses.png", "nso_arm.png", "comparison.png"):
        assert (out / name).stat().st_size > 0, name
    with np.load(out / "pid.npz") as z:
        for key in ("t", "q", "dq", "x", "x_cmd", "q_cmd", "tau", "xdd_dis_hat", "tau_dis_hat"):
            assert key in z.files
        assert z["q"].shape == (10001, 4)
    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m["pid"]["final_work_error_m"] < 1e-4 and m["nso"]["final_work_error_m"] < 1e-4
    header = (out / "pid.csv").read_text().splitlines()[0]
    assert header.startswith("t,q1,q2,q3,q4,dq1")
    assert not list(out.glob(".*.tmp"))


def test_cli_divergence_exit_1(tmp_path, capsys):
    text = (load_scenario("paper").path and open(load_scenario("paper").path).read())
    bad = tmp_path / "fast_dob.toml"
    bad.write_text(text.replace('preset = "paper"', 'preset = "paper"').replace(
        "g_dis = 300.0", "g_dis = 1000.0").replace("duration = 10.0", "duration = 0.5"))
    assert cli.main([str(bad), "--controller", "pid", "--out", str(tmp_path / "o"), "--quiet",
                     "--no-plots"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "diverged at t =" in err[0] and "g_dis" in err[0]


def test_cli_bad_input_exit_2(tmp_path, capsys):
    assert cli.main(["nosuch-scenario", "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()
    assert cli.main(["paper", "--controller", "lqr", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "lqr" in err
