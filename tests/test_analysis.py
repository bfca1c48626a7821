"""Stability analysis (Section 3.2): Assumptions 1-4, the loop (23) and (27)-(30), the DOB
margin, ``python -m nsctrl.check`` and the torque-level runs of ``python -m nsctrl.sim``."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from nsctrl import analysis as an
from nsctrl import check
from nsctrl import sim as sim_cli
from nsctrl.spec import PIDGains, load_scenario
from nsctrl.controller import nominal_inertia
from nsctrl.null.potential import limit_values
from nsctrl.model import Robot
from nsctrl.simulation import SimulationError, simulate
from nsctrl.torque_pid import simulate_torque_pid

PAPER_Q0 = np.array([math.pi / 3, -math.pi / 6, math.pi / 6, math.pi / 6])


@pytest.fixture(scope="module")
def runs():
    """The two torque-level runs of (23): horizontal (g0 = 0) and with gravity."""
    return {name: simulate_torque_pid(load_scenario(name))
            for name in ("paper-torque-pid", "paper-torque-pid-gravity")}


@pytest.fixture(scope="module")
def checked(runs):
    """Their analyses over the configurations they visit."""
    return {name: an.analyse_scenario(r.scenario, an.region_from_result(r)) for name, r in runs.items()}


# -- the torque-level loop (23) and the Lyapunov candidate (27) ------------------------------


@pytest.mark.parametrize("name", ["paper-torque-pid", "paper-torque-pid-gravity"])
def test_every_step_is_recorded(runs, name):
    r = runs[name]
    sc = r.scenario
    assert len(r.t) == sc.n_periods * sc.substeps + 1
    assert np.allclose(np.diff(r.t), sc.Ts / sc.substeps, rtol=1e-9)
    assert np.all(np.isfinite(r.S27)) and np.all(np.isfinite(r.dS28))


@pytest.mark.parametrize("name", ["paper-torque-pid", "paper-torque-pid-gravity"])
def test_ad_rate_of_27_equals_28_at_every_step(runs, name):
    """dS/dt along the vector field of (23), by CasADi's AD of (27) in the generated C,
    equals the chapter's (28) at every recorded state, to 1e-9 relative."""
    r = runs[name]
    scale = np.maximum(np.abs(r.dS_ad), np.abs(r.dS28))
    assert np.all(np.abs(r.dS_ad - r.dS28) <= 1e-9 * scale)
    assert an.lyapunov_summary(r).ad_vs_28 < 1e-9


@pytest.mark.parametrize("name", ["paper-torque-pid", "paper-torque-pid-gravity"])
@pytest.mark.parametrize("rate", ["dS28", "dS_ad"])
def test_integral_of_the_rate_reproduces_the_change_of_27(runs, name, rate):
    r = runs[name]
    d = getattr(r, rate)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(r.t))])
    assert np.max(np.abs(integral - (r.S27 - r.S27[0]))) <= 1e-4 * np.ptp(r.S27)
    assert an.lyapunov_summary(r).integral_error <= 1e-4


def test_horizontal_run_satisfies_assumptions_and_bound29(runs, checked):
    """g0 = 0 with gains satisfying Assumptions 1-4: (28) <= (29) at every step."""
    r, result = runs["paper-torque-pid"], checked["paper-torque-pid"]
    assert check.proposition1(result) is True
    assert all(a.margin > 0.5 for k, a in result.assumptions.items() if k in "34")
    assert np.all(r.dS28 <= r.bound29 + 1e-12 * np.abs(r.dS28))
    s = an.lyapunov_summary(r)
    assert s.violations29 == 0 and s.t29 is None
    # where (30) holds: the run reports it. Here (28) <= (30) at every step, although the
    # cross term that (30) drops is positive on most steps: (30) is not (29) minus a
    # negative term, it holds by the slack of (25)-(26) at this alpha.
    assert s.violations30 == int(np.sum(r.dS28 > r.bound30)) == 0
    assert s.cross_positive == int(np.sum(r.cross > 0)) > len(r.t) // 2
    assert s.final_error < 1e-6 and s.S_final < 1e-9 and s.S_equilibrium == 0.0


def test_30_holds_within_the_cross_term_radius(runs):
    """(30) drops alpha e^T(-Rdot/2 + S) dq, cubic: |e| |dq|^2. With (25)-(26) and g0 = 0,
    (28) <= (30) at every velocity while |e| <= cross_term_radius; checked with the
    generated (28), (30) at random states of a joint-space box, velocities up to 1e3 rad/s."""
    r = runs["paper-torque-pid"]
    robot = Robot(r.scenario.robot)
    region = an.region_box(robot, samples=200, seed=5)
    radius = an.cross_term_radius(robot, r.K_D, r.alpha, region)
    assert radius > np.linalg.norm(r.q_cmd - r.q, axis=1).max()  # so no (30) violation in the run
    lib = robot.lib
    rng = np.random.default_rng(11)
    no_limits = limit_values(r.scenario.null, robot.limits.lower, robot.limits.upper)  # U_L off
    worst = -np.inf
    for q in region:
        e = rng.normal(size=4)
        e *= radius * rng.uniform() / np.linalg.norm(e)
        c = lib.pack("tpid", "c", {"q_cmd": q + e, "K_P": r.K_P, "K_I": r.K_I, "K_D": r.K_D,
                                   "alpha": r.alpha, **no_limits})
        dq = rng.normal(size=4) * 10 ** rng.uniform(-2, 3)
        y = lib.unpack("tpid", "y", lib.function(lib.name("tpid", "out"), robot.p, c)(
            np.concatenate([rng.normal(size=4), q, dq])))
        worst = max(worst, float((y["dS28"] - y["bound30"])[0] / abs(y["bound30"][0])))
    assert worst <= 1e-12
    # at the top of (26) the velocity terms have no slack left: the radius is 0
    top = an.alpha_interval(robot, r.K_P, r.K_I, r.K_D, region).hi_torque
    assert an.cross_term_radius(robot, r.K_D, top, region) == 0.0


def test_gravity_variant_violates_24_near_the_equilibrium(runs, checked):
    r, result = runs["paper-torque-pid-gravity"], checked["paper-torque-pid-gravity"]
    a2 = result.assumptions["2"]
    assert a2.holds is False and a2.g_cmd > 1.0 and 0 < a2.fail_radius < math.pi
    assert "near the equilibrium" in a2.detail
    # the failure along -g(q_cmd), computed here directly
    robot = Robot(r.scenario.robot)
    q_cmd, K_P = np.asarray(r.scenario.null.q_cmd), r.K_P
    u = robot.g(q_cmd) / np.linalg.norm(robot.g(q_cmd))
    for s in (1e-6, 1e-3, a2.fail_radius / 2):
        e = s * u
        assert e @ (K_P * e) < 16 * e @ robot.g(q_cmd - e)
    # the gravity-difference form holds with these gains; 1, 3, 4 still hold
    assert a2.difference_holds and a2.difference_margin >= 0 and a2.K_P_needed < K_P.min()
    assert all(result.assumptions[k].holds for k in "134")
    assert check.proposition1(result) is False
    # along the run (28) > (29) from some time on to the very end: near the equilibrium,
    # where alpha e^T g(q) is linear in e; S rises to S(K_I^-1 g(q_cmd), q_cmd, 0) != 0
    s = an.lyapunov_summary(r, robot)
    assert s.violations29 > 0 and s.t29[1] == r.t[-1]
    assert s.S_min < s.S_final == pytest.approx(s.S_equilibrium, rel=1e-5)
    assert abs(s.S_equilibrium) > 1.0


# -- Assumptions 1-4 on the chapter's gains ----------------------------------------------------


@pytest.fixture(scope="module")
def paper_robot():
    return Robot.paper()


def test_assumption1_paper_gains_are_semidefinite():
    a = an.assumption1([1000, 0, 0, 1000], [2500, 0, 0, 2500], [60] * 4)
    assert a.holds is False and a.margin == 0 and a.joints == (0, 3)
    assert a.positive["K_D"] == (True,) * 4 and a.positive["K_P"] == (True, False, False, True)
    assert "semidefinite" in a.detail and "joints 1, 4" in a.detail
    assert an.assumption1([1] * 3, [1] * 3, [1] * 3).holds is True


def test_alpha_interval_both_readings(paper_robot):
    iv = an.alpha_interval(paper_robot, [1000, 0, 0, 1000], [2500, 0, 0, 2500], [60] * 4, [PAPER_Q0])
    assert iv.lo == pytest.approx(8 * 2500 / (7 * 1000))
    lam = np.linalg.eigvalsh(paper_robot.R(PAPER_Q0))[-1]
    assert iv.torque == pytest.approx((20 / 7, 45 / lam))
    assert iv.acceleration == pytest.approx((20 / 7, 45.0))
    # K_I too large for K_D: empty in both readings
    empty = an.alpha_interval(paper_robot, [10] * 4, [100] * 4, [10] * 4, [PAPER_Q0])
    assert empty.torque is None and empty.acceleration is None
    a3, a4 = an.assumptions34(empty)
    assert a3.margin < 0 and a4.margin < 0 and not (a3.holds and a4.holds)
    # integral action on a joint without K_P: (25) impossible
    never = an.alpha_interval(paper_robot, [0, 1, 1, 1], [1] * 4, [10] * 4, [PAPER_Q0])
    assert never.lo == math.inf and never.torque is None
    assert an.assumptions34(never)[0].holds is None


def test_gravity_difference_form_holds_at_16_k_g(paper_robot):
    """lambda_min(K_P) >= 16 k_g makes e^T K_P e >= 16 e^T (g(q) - g(q_cmd)) on the region."""
    region = an.region_box(paper_robot, samples=500, seed=3)
    probe = an.assumption2(paper_robot, [1.0] * 4, PAPER_Q0, region)
    K_P = [probe.K_P_needed] * 4
    a2 = an.assumption2(paper_robot, K_P, PAPER_Q0, region)
    assert a2.difference_holds and a2.difference_margin >= 0
    assert a2.holds is False  # (24) as written still fails: g(q_cmd) != 0
    horizontal = an.assumption2(paper_robot.with_gravity(0.0), [1.0] * 4, PAPER_Q0, region)
    assert horizontal.holds and horizontal.fail_radius == 0 and horizontal.k_g == 0


def test_regions(paper_robot):
    box = an.region_box(paper_robot, -1.0, [1, 2, 3, 4], samples=300, seed=7)
    assert box.shape == (300, 4) and np.all(box >= -1) and np.all(box <= [1, 2, 3, 4])
    assert np.array_equal(box, an.region_box(paper_robot, -1.0, [1, 2, 3, 4], samples=300, seed=7))
    with pytest.raises(ValueError):
        an.region_box(paper_robot, 1.0, -1.0)
    run = simulate(dataclasses.replace(load_scenario("paper"), duration=0.2, record_every=1))
    region = an.region_from_result(run, max_points=101)
    assert len(region) == 101 and np.array_equal(region[0], PAPER_Q0)
    assert np.array_equal(region[-1], run.q[-1])


# -- the joint DOB's sampling margin ---------------------------------------------------------


def _hold(g_dis_factor: float, velocity_feedback: bool = True):
    """The paper scenario holding q(0): x_cmd = f(q0), q_cmd = q0, no blend; a tiny initial
    velocity (1e-6 rad/s) excites the observer mode, which an exact rest would leave at 0."""
    sc = load_scenario("paper")
    robot = Robot(sc.robot)
    hold = dataclasses.replace(sc, duration=0.5, dq0=(1e-6,) * 4,
                               work=dataclasses.replace(sc.work, x_cmd=tuple(robot.fk(sc.q0))),
                               null=dataclasses.replace(sc.null, q_cmd=sc.q0, blend_time=0.0))
    if not velocity_feedback:
        g = hold.gains
        hold = dataclasses.replace(
            hold, work=dataclasses.replace(hold.work, observer=False, K_D=(1e-9, 1e-9)),
            controllers=(("pid", PIDGains(g.K_P, g.K_I, (0.0,) * 4)),))
    limit = an.dob_margin(robot, nominal_inertia(hold, robot), hold.Ts, hold.dob.g_dis,
                         [hold.q0]).max_stable_g_dis
    return dataclasses.replace(hold, dob=dataclasses.replace(hold.dob, g_dis=g_dis_factor * limit))


def test_dob_limit_matches_divergence():
    """0.9x the predicted largest stable g_dis stays bounded (and settles), 1.1x diverges."""
    res = simulate(_hold(0.9))
    assert np.abs(res.q - res.q[0]).max() < 1e-6 and np.abs(res.dq[-100:]).max() < 1e-6
    with pytest.raises(SimulationError, match="sampling margin"):
        simulate(_hold(1.1))


def test_dob_formula_neglects_the_sampled_velocity_feedback():
    """The formula Ts g_dis rho(J_n R^-1) < 2 is the observer mode alone. The controllers'
    velocity feedback (K_D of (31), K_D^work and the work-space observer's g_W xd) passes
    through the same J_n R^-1 and moves that mode further out: measured on this hold run,
    the limit is about 0.92x the formula (linearised sampled loop); without velocity
    feedback the formula is sharp."""
    with pytest.raises(SimulationError):
        simulate(_hold(0.97))
    simulate(_hold(0.97, velocity_feedback=False))  # bounded
    with pytest.raises(SimulationError):
        simulate(_hold(1.1, velocity_feedback=False))


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_linearised_loop_limit_is_sharp(kind):
    """The linearised whole sampled loop predicts the divergence within 2 %: 0.98x its
    limit settles, 1.02x diverges (the observer-only formula is 8-13 % optimistic)."""
    sc = load_scenario("paper", controller=kind)
    robot = Robot(sc.robot)
    limit = an.sampled_loop_limit(sc, robot, sc.q0)
    formula = an.dob_margin(robot, nominal_inertia(sc, robot), sc.Ts, sc.dob.g_dis,
                           [sc.q0]).max_stable_g_dis
    assert 0.8 * formula < limit < formula  # measured: pid 0.924x, nso 0.871x
    hold = dataclasses.replace(an.hold_scenario(sc, robot, sc.q0), duration=2.0, dq0=(1e-6,) * 4)

    def at(factor):
        return dataclasses.replace(hold, dob=dataclasses.replace(hold.dob, g_dis=factor * limit))

    res = simulate(at(0.98))
    assert np.abs(res.dq[-100:]).max() < 1e-7
    with pytest.raises(SimulationError, match="sampling margin"):
        simulate(at(1.02))


def test_dob_margin_of_the_paper_run():
    sc = load_scenario("paper")
    robot = Robot(sc.robot)
    region = an.region_from_result(simulate(sc))
    d = an.dob_margin(robot, nominal_inertia(sc, robot), sc.Ts, sc.dob.g_dis, region)
    assert d.stable and 0.9 < d.margin < 1.0
    assert d.max_stable_g_dis == pytest.approx(2 * 300 / d.margin)
    assert d.margin == pytest.approx(d.per_q.max()) and d.worst_q.shape == (4,)


# -- python -m nsctrl.check -----------------------------------------------------------------


def _json(capsys, *argv):
    assert check.main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def paper_json():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert check.main(["--json"]) == 0
    return json.loads(buf.getvalue())


def test_check_json_keys_and_types(paper_json):
    j = paper_json
    assert set(j["assumptions"]) == {"1", "2", "3", "4"}
    for a in j["assumptions"].values():
        assert isinstance(a["holds"], bool)
        assert a["margin"] is None or isinstance(a["margin"], float)
        assert isinstance(a["detail"], str) and a["detail"]
    assert set(j["alpha_interval"]) == {"torque", "acceleration"}
    for pair in j["alpha_interval"].values():
        assert pair is None or (len(pair) == 2 and all(isinstance(v, float) for v in pair))
    d = j["dob"]
    assert isinstance(d["margin"], float) and isinstance(d["stable"], bool)
    assert isinstance(d["max_stable_g_dis"], float)
    assert len(d["worst_q"]) == 4 and all(isinstance(v, float) for v in d["worst_q"])


def test_check_paper_verdicts(paper_json):
    """The chapter's own gains: K_P = diag(1000, 0, 0, 1000) is only semidefinite, (24) fails
    with gravity, an alpha for (25)-(26) exists in both readings."""
    A = paper_json["assumptions"]
    assert A["1"]["holds"] is False and "semidefinite" in A["1"]["detail"]
    assert A["2"]["holds"] is False and A["2"]["margin"] < 0
    assert A["3"]["holds"] is True and A["4"]["holds"] is True
    assert paper_json["alpha_interval"]["torque"] == pytest.approx([20 / 7, 31.048], rel=1e-4)
    assert paper_json["alpha_interval"]["acceleration"] == pytest.approx([20 / 7, 45.0])
    assert paper_json["dob"]["stable"] is True
    assert paper_json["dob"]["max_stable_g_dis"] == pytest.approx(618.35, rel=1e-4)
    # docs/usage.md states 566 rad/s (measured 565.9): the bisection ends within 1e-4 of it
    assert paper_json["dob"]["max_stable_g_dis_loop"] == pytest.approx(565.9, rel=2e-4)
    assert paper_json["proposition1"] is False
    assert paper_json["region"]["configurations"] == 10001


def test_check_table(capsys):
    assert check.main([]) == 0
    out = capsys.readouterr().out
    assert "assumption  holds?  margin" in out and "alpha intervals" in out
    assert "[2.857, 31.05]" in out and "[2.857, 45]" in out and "618.4" in out
    assert "Proposition 1 does not cover these gains" in out


def test_check_torque_scenarios(capsys):
    j = _json(capsys, "paper-torque-pid")
    assert all(a["holds"] for a in j["assumptions"].values()) and j["proposition1"] is True
    assert j["alpha"] == 6.5 and j["kind"] == "torque-pid"
    j = _json(capsys, "paper-torque-pid-gravity", "--region", "box", "--samples", "300")
    assert j["assumptions"]["2"]["holds"] is False and j["gravity_difference"]["holds"] is True
    assert j["region"]["configurations"] == 300


def test_check_scenario_without_pid(tmp_path, capsys):
    text = open(load_scenario("paper").path).read()
    only_nso = text.split("[controllers.pid]")[0] + "[controllers.nso]" + text.split("[controllers.nso]")[1]
    path = tmp_path / "nso_only.toml"
    path.write_text(only_nso.replace('controller = "pid"', 'controller = "nso"').replace(
        "duration = 10.0", "duration = 0.5"))
    j = _json(capsys, str(path))
    assert all(a["holds"] is None for a in j["assumptions"].values())
    assert "null-space observer" in j["assumptions"]["1"]["detail"]
    assert j["alpha_interval"] == {"torque": None, "acceleration": None}
    assert j["dob"]["stable"] is True and isinstance(j["dob"]["margin"], float)
    assert check.main([str(path)]) == 0
    assert "no PID controller" in capsys.readouterr().out


def test_check_diverging_scenario_still_reports(tmp_path, capsys):
    text = open(load_scenario("paper").path).read()
    path = tmp_path / "fast_dob.toml"
    path.write_text(text.replace("g_dis = 300.0", "g_dis = 1000.0").replace("duration = 10.0", "duration = 0.5"))
    j = _json(capsys, str(path))
    assert j["dob"]["stable"] is False and j["dob"]["margin"] > 2
    assert "diverged" in j["region"]["label"]


@pytest.mark.parametrize("argv", [["nosuch-scenario"], ["paper", "--controller", "lqr"],
                                  ["paper", "--region", "moon"], ["paper", "--samples", "x"],
                                  ["paper", "--region", "box", "--samples", "0"]])
def test_check_bad_input_exit_2(capsys, argv):
    assert check.main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m nsctrl.check: error:")
    assert "Traceback" not in captured.err and not captured.out


def test_check_plot(tmp_path, capsys):
    path = tmp_path / "alpha.png"
    assert check.main(["paper", "--plot", str(path)]) == 0
    assert path.stat().st_size > 0


# -- python -m nsctrl.sim on the torque-level scenarios -------------------------------------


def test_sim_writes_pid_npz(tmp_path, capsys):
    out = tmp_path / "tp"
    assert sim_cli.main(["paper-torque-pid", "--out", str(out), "--quiet"]) == 0
    sc = load_scenario("paper-torque-pid")
    steps = sc.n_periods * sc.substeps + 1
    with np.load(out / "pid.npz") as z:
        for key in ("t", "q", "dq", "q_cmd", "tau", "z", "S27", "dS28", "bound29"):
            assert z[key].shape[0] == steps, key
        assert float(z["alpha"]) == 6.5 and float(z["gravity"]) == 0.0
        assert z["K_P"].tolist() == [400.0] * 4 and z["K_I"].shape == (4,) and z["K_D"].shape == (4,)
        assert sum(v.nbytes for v in z.values()) < 50e6
    header = (out / "pid.csv").read_text().split("\n", 1)[0]
    assert header.startswith("t,z1,z2,z3,z4,q1") and "S27" in header and "alpha" not in header
    assert json.loads((out / "metrics.json").read_text())["lyapunov"]["torque-pid"]["violations29"] == 0
    for name in ("pid_lyapunov.png", "pid_alpha.png"):
        assert (out / name).stat().st_size > 0
    assert "(28) > (29) at 0 of" in capsys.readouterr().out


def test_loop_limit_of_a_robot_scenario_searches_from_its_own_g_dis():
    """fr3-pose: J_n (0.1-1 kg m^2) far above the arm's inertia at joint 7 needs a fast
    observer: the linearised loop is unstable at g_dis = 0.5 rad/s (radius 1.00001 measured)
    and stable at the scenario's 200 (0.9975); the limit is searched from there (measured
    1404 rad/s, below the observer-only 1426), not reported as 0."""
    sc = load_scenario("fr3-pose", controller="pid")
    robot = Robot(sc.robot, sc.plant)  # as nsctrl.check: R + the drives' armature
    q = np.array(sc.q0)
    assert an.sampled_loop_radius(sc, robot, q, 0.5) > 1.0
    assert an.sampled_loop_radius(sc, robot, q) < 0.999
    limit = an.sampled_loop_limit(sc, robot, q)
    formula = an.dob_margin(robot, nominal_inertia(sc, robot), sc.Ts, sc.dob.g_dis, [q]).max_stable_g_dis
    assert sc.dob.g_dis < limit < formula  # measured 1404 < 1426
    assert an.sampled_loop_radius(sc, robot, q, 1.02 * limit) >= 1.0
