"""Joint-limit avoidance in closed loop (docs/interpretation.md section 7): panda-limits
without and with avoidance, the priorities (a posture command inside a margin, a task
reachable only inside the margins), (27)/(28) with U_L along the torque-level loop (23),
and every shipped scenario bit for bit unchanged by margins that no joint reaches."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from importlib.resources import files

import numpy as np
import pytest

from nsctrl import Robot, load_scenario, simulate
from nsctrl.analysis import lyapunov_summary
from nsctrl.spec import scenario_names, scenario_from_dict
from nsctrl.metrics import compute_metrics
from nsctrl.null.bound import limit_task_bound
from nsctrl.null.inside import distance_to_limits
from nsctrl.null.reach import reach_check
from nsctrl.torque_pid import simulate_torque_pid

PANDA_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
PANDA_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
READY = [0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4]


def doc(name: str) -> dict:
    return tomllib.loads((files("nsctrl") / "scenarios" / f"{name}.toml").read_text())


def without_avoidance(d: dict) -> dict:
    d["null"] = {k: v for k, v in d["null"].items() if not k.startswith("limit_")}
    return d


@pytest.fixture(scope="module")
def panda():
    return Robot.panda()


@pytest.fixture(scope="module")
def runs(panda):
    """panda-limits with and without avoidance, both controllers, nsctrl's plant."""
    out = {}
    for kind in ("pid", "nso"):
        out["with", kind] = simulate(load_scenario("panda-limits", controller=kind))
        out["without", kind] = simulate(scenario_from_dict(without_avoidance(doc("panda-limits")),
                                                           "panda-limits.toml", controller=kind))
    return out


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_without_avoidance_a_joint_crosses_its_limit(runs, panda, kind):
    m = compute_metrics(runs["without", kind], panda)
    assert m["left_limits"] and m["closest_limit_margin_rad"] < -0.1  # by more than 0.1 rad
    assert m["final_work_error_m"] < 1e-6  # the task itself is met: the drift is self-motion


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_with_avoidance_joints_stay_half_a_margin_away_and_the_task_is_met(runs, panda, kind):
    r = runs["with", kind]
    delta = r.scenario.null.limit_margin[0]
    d = distance_to_limits(r.q, PANDA_LOWER, PANDA_UPPER)
    assert d.min() >= delta / 2
    m = compute_metrics(r, panda)
    assert m["inside_margin"] and m["time_inside_margin_s"][m["inside_margin_joint"]] > 0  # it acted
    # the step command (0.49 m away) is reached within 1 mm by t = 1.5 s and stays there
    e = np.linalg.norm(r.e_x, axis=1)
    assert e[r.t >= 1.5].max() <= 1e-3 and e[-1] <= 1e-6


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_task_error_of_the_term_is_bounded_by_the_observer_rejection(runs, panda, kind):
    """Peak task deviation after the reach, with avoidance, is at most the one without plus
    ||h||_1 max |J a_L| per axis (nsctrl.null.bound), the observer-rejection bound."""
    with_, without = runs["with", kind], runs["without", kind]
    b = limit_task_bound(with_, panda)
    assert np.all(b["peak_push"] > 0)  # the term acted
    after = with_.t >= 0.3  # past the first (common) transient of the step
    peak_with = np.abs(with_.e_x[after]).max(axis=0)
    peak_without = np.abs(without.e_x[after]).max(axis=0)
    assert np.all(peak_with <= peak_without + b["bound"])


def test_reach_check_finds_panda_limits_reachable(panda):
    rep = reach_check(load_scenario("panda-limits"), panda)
    assert rep.reachable and rep.position_error <= 1e-3


def _posture_inside(kind: str) -> dict:
    """Hold the ready position; the null-space controller commands joint 4 to -0.1 rad,
    0.27 rad inside the 0.3 rad margin of its upper limit -0.0698 rad."""
    d = doc("panda-position")
    d["duration"] = 6.0
    d["work"]["position"] = [0.30689057, 0.0, 0.59028205]
    d["null"] = {"q_cmd": [*READY[:3], -0.1, *READY[4:]], "blend_time": 2.0,
                 "limit_margin": 0.3, "limit_gain": 4000.0}
    for c in ("pid", "nso"):
        d["controllers"][c]["K_P"] = [0, 0, 0, 400.0, 0, 0, 0]
    d["controllers"]["pid"]["K_I"] = [0, 0, 0, 400.0, 0, 0, 0]
    return d


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_limit_wins_over_a_posture_command_inside_the_margin(panda, kind):
    sc = scenario_from_dict(_posture_inside(kind), "posture.toml", controller=kind)
    r = simulate(sc)
    q4 = r.q[:, 3]
    d = PANDA_UPPER[3] - q4
    assert d.min() >= 0.15                    # at least delta/2 from the limit
    assert abs(q4[-1] - (-0.1)) > 0.1         # it stopped at the margin, not at the command
    assert np.abs(np.diff(q4[r.t >= 5.0])).max() < 1e-6  # at rest there: no wind-up creep
    if kind == "pid":  # the integral is frozen while the joint is in the margin
        z4 = r.z[:, 3]
        assert np.ptp(z4[r.t >= 4.0]) == 0.0
    assert np.linalg.norm(r.e_x[-1]) < 1e-6   # the task is kept


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_task_only_reachable_inside_the_margins_is_reported(panda, kind):
    """Close to the base: the elbow (joint 4) must fold into its 1 rad margin above the
    lower limit (every configuration reaching (0.25, 0, 0.3) m has q4 < -2.07 rad). The
    reach check says so before the run; the task wins (the term acts in the null space
    only) and the metrics say which joint went inside, how deep and for how long."""
    d = doc("panda-limits")
    d["work"]["position"] = [0.25, 0.0, 0.3]
    d["null"]["limit_margin"] = [0.1, 0.1, 0.1, 1.0, 0.1, 0.1, 0.1]
    d["duration"] = 3.0
    sc = scenario_from_dict(d, "near.toml", controller=kind)
    rep = reach_check(sc, panda)
    assert not rep.reachable and rep.bound_joints == (3,) and "inside its limit margin" in rep.detail
    r = simulate(sc)
    m = compute_metrics(r, panda)
    assert m["final_work_error_m"] < 1e-4 and not m["left_limits"]
    assert m["inside_margin"] and m["inside_margin_joint"] == "panda_joint4"
    assert m["time_inside_margin_s"]["panda_joint4"] > 2.5   # of the 3 s
    assert m["deepest_in_margin_rad"]["panda_joint4"] > 0.3


def test_lyapunov_27_28_with_U_L_along_the_torque_level_loop(panda):
    """(23) with U_L on the Panda (g0 = 0): joint 4 starts 0.18 rad inside its margin, the
    command outside every margin; the AD rate of (27) + U_L equals (28) + alpha e^T dU_L/dq,
    that term is <= 0 (U_L convex) and (29), (30) still bound (28)."""
    d = doc("panda-pose")
    d.update(duration=1.0, Ts=5e-4, substeps=5, controller="torque-pid")
    d["initial"]["q"] = [*READY[:3], -0.25, *READY[4:]]
    d["null"] = {"q_cmd": READY, "limit_margin": 0.3, "limit_gain": 2000.0}
    d["controllers"] = {"torque-pid": {"K_P": [400.0] * 7, "K_I": [800.0] * 7, "K_D": [40.0] * 7,
                                       "alpha": 5.0}}
    sc = scenario_from_dict(d, "tpid.toml")
    sc = replace(sc, robot=replace(sc.robot, gravity=0.0))
    r = simulate_torque_pid(sc)
    assert r.U_L[0] > 0 and r.U_L[-1] == 0.0
    s = lyapunov_summary(r)
    assert s.ad_vs_28 <= 1e-9          # AD against the formula: rounding only
    assert s.integral_error <= 1e-4    # trapezoidal rule at 1e-4 s steps
    assert np.all(r.dS_L <= 1e-12 * np.abs(r.dS28).max())
    assert s.violations29 == 0 and s.violations30 == 0


def _unreached(d: dict, n: int, margin: float) -> dict:
    d.setdefault("null", {}).update(limit_margin=margin, limit_gain=1000.0)
    d["duration"] = min(d["duration"], 1.0)
    return d


@pytest.mark.slow
@pytest.mark.parametrize("name", [s for s in scenario_names() if s != "panda-limits"])
def test_unreached_margins_leave_every_shipped_scenario_bitwise_unchanged(name):
    """Margins of 0.05 rad, which no joint of these runs comes near (their closest approach
    is 0.47 rad), give the same arrays bit for bit (1 s of each run)."""
    base = doc(name)
    base["duration"] = min(base["duration"], 1.0)
    where = files("nsctrl") / "scenarios"  # a path's files (trajectory CSVs) beside the scenario
    plain = scenario_from_dict(base, f"{name}.toml", base=where)
    limited = scenario_from_dict(_unreached(doc(name), plain.n, 0.05), f"{name}.toml", base=where)
    assert limited.null.limit_margin is not None
    for kind in plain.controller_names():
        a_sc, b_sc = plain.with_controller(kind), limited.with_controller(kind)
        if a_sc.gains.kind == "torque-pid":
            a, b = simulate_torque_pid(a_sc).arrays(), simulate_torque_pid(b_sc).arrays()
        else:
            a, b = simulate(a_sc).arrays(), simulate(b_sc).arrays()
        for key, v in a.items():
            assert np.asarray(v).tobytes() == np.asarray(b[key]).tobytes(), (name, kind, key)


def test_check_reports_the_assumptions_with_U_L(capsys):
    """python -m nsctrl.check panda-limits: the U_L conditions over the run's configurations."""
    import json

    from nsctrl.check import main

    assert main(["panda-limits", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lim = out["limit_avoidance"]
    assert lim["cmd_outside"] and lim["inside_configurations"] > 0
    assert lim["max_limit_term"] <= 0.0          # alpha e^T dU_L/dq <= 0: (24) implies its U_L form
    assert lim["a2_failures_L"] <= lim["a2_failures"]
    assert lim["a3_lo_L"] <= lim["a3_lo"]        # K_P + H_L only relaxes (25)
