"""The chapter's controllers on the 7-joint Panda: pose (m = 6) and position (m = 3) tasks.

The compiled law equals docs/controller.md written in NumPy (with Pinocchio's log3 for
the orientation error), the orientation error is the shortest rotation near 0 and pi,
orientation commands up to 179 degrees converge the short way without a jump of the
error angle, and a payload the controller does not know still converges.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from nsctrl import Controller, Robot, load_scenario, simulate
from nsctrl.spec import matrix_rpy
from nsctrl.controller import nominal_inertia
from reference_controller import ReferenceController

SCENARIOS = ("panda-pose", "panda-position")
READY = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])


def short(sc, duration, **kw):
    return dataclasses.replace(sc, duration=duration, **kw)


@pytest.fixture(scope="module")
def panda():
    return Robot.panda()


@pytest.mark.parametrize("kind", ["pid", "nso"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_compiled_controller_equals_numpy(panda, name, kind):
    """Step for step over 0.2 s (2,000 periods, the step command's largest torques)."""
    sc = short(load_scenario(name, controller=kind), 0.2)
    ctrl = Controller(sc, panda)
    ref = ReferenceController(sc, panda, nominal_inertia(sc, panda), kind)
    q, dq = READY.copy(), np.zeros(7)
    worst = 0.0
    for _ in range(sc.n_periods):
        tau, tau_ref = ctrl.step(q, dq), ref.step(q, dq)
        worst = max(worst, np.max(np.abs(tau - tau_ref)) / max(1.0, np.max(np.abs(tau_ref))))
        q, dq = panda.rk4_step(q, dq, tau, sc.Ts)
    assert worst < 1e-9, worst  # measured: ~1e-13
    assert np.all(np.isfinite(q))


def _orientation_error(panda, sc, q):
    """The controller's orientation error at q (its diagnostics, first step from rest)."""
    ctrl = Controller(sc, panda)
    ctrl.reset(q, np.zeros(7))
    ctrl.step(q, np.zeros(7))
    return ctrl.diagnostics["e_x"][3:]


def _with_rotation(sc, R_cmd):
    return dataclasses.replace(sc, work=dataclasses.replace(sc.work, rpy=matrix_rpy(R_cmd.tolist())))


@pytest.mark.parametrize("angle_deg", [0.0, 1e-7, 1e-3, 30.0, 90.0, 150.0, 154.0, 160.0, 179.0,
                                       179.999, 180.0])
def test_orientation_error_is_the_rotation_log(panda, angle_deg):
    """e_o = log(R_cmd R^T) against Pinocchio's log3 for rotations about random axes; at
    exactly pi either sign of the axis is the shortest rotation."""
    rng = np.random.default_rng(int(angle_deg * 1000) % 2**32)
    sc = load_scenario("panda-pose")
    for _ in range(5):
        q = READY + rng.uniform(-0.3, 0.3, 7)
        R = panda.pose(q)[:3, :3]
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        dR = pin.exp3(np.radians(angle_deg) * axis)
        e = _orientation_error(panda, _with_rotation(sc, dR @ R), q)
        expected = pin.log3(dR)
        if angle_deg == 180.0:
            assert np.linalg.norm(e) == pytest.approx(np.pi, abs=1e-9)
            assert min(np.linalg.norm(e - expected), np.linalg.norm(e + expected)) < 1e-6
        else:
            # rpy round trip and R R^T products: 1e-13 in the rotation; near pi the axis
            # from the symmetric part is accurate to sqrt(eps)-like relative terms
            assert np.linalg.norm(e - expected) < 1e-7 * max(1.0, angle_deg), (angle_deg, e, expected)


def _turn(sc, panda, axis, angle_deg):
    R0 = panda.pose(READY)[:3, :3]
    R_cmd = pin.exp3(np.radians(angle_deg) * np.asarray(axis, float)) @ R0
    return _with_rotation(dataclasses.replace(
        sc, work=dataclasses.replace(sc.work, x_cmd=tuple(panda.fk(READY)))), R_cmd)


@pytest.mark.slow
@pytest.mark.parametrize("axis, angle_deg", [
    ("tool", 0.0), ("tool", 90.0), ("tool", 179.0), ("tool", -179.0), ((0, 0, 1), 90.0),
    ((1, 0, 0), 30.0)])
def test_orientation_commands_converge_the_short_way(panda, axis, angle_deg):
    """Turning the flange in place: the error angle decreases from the commanded angle
    to zero without a jump (never through the long way round)."""
    R0 = panda.pose(READY)[:3, :3]
    ax = R0[:, 2] if axis == "tool" else np.asarray(axis, float)
    base = load_scenario("panda-pose", controller="nso")
    base = dataclasses.replace(base, null=dataclasses.replace(base.null, q_cmd=base.q0),
                               limits=dataclasses.replace(base.limits, action="report"))
    sc = short(_turn(base, panda, ax, angle_deg), 4.0)
    res = simulate(sc)
    angle = np.linalg.norm(res.e_x[:, 3:], axis=1)
    assert angle[0] == pytest.approx(np.radians(abs(angle_deg)), abs=1e-9)
    assert np.max(np.abs(np.diff(angle))) < 0.05  # no jump between 1 ms samples
    if angle_deg:
        # the short way: the error angle never exceeds the commanded one, and the error
        # vector keeps its direction while the turn is under way (a small overshoot of
        # the coupled axes near zero is allowed)
        assert np.max(angle) <= angle[0] + 1e-6
        e0 = res.e_x[0, 3:] / angle[0]
        moving = angle > 0.05 * angle[0]
        assert np.all(res.e_x[moving, 3:] @ e0 > 0)
    assert angle[-1] < 1e-3 and np.linalg.norm(res.e_x[-1, :3]) < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_unknown_payload_still_converges(panda, kind):
    """The plant carries 1.5 kg at the flange that the controller's model does not know."""
    sc = load_scenario("panda-pose", controller=kind)
    heavy = Robot.from_urdf(panda.spec.urdf, tip="panda_link8",
                            payload={"mass": 1.5, "com": [0.0, 0.0, 0.08],
                                     "inertia": [2e-3, 0, 0, 2e-3, 0, 1e-3]})
    assert heavy.model_id == panda.model_id and not np.array_equal(heavy.p, panda.p)
    res = simulate(sc, plant=heavy, model=panda)
    assert np.linalg.norm(res.e_x[-1, :3]) < 1e-4
    assert np.linalg.norm(res.e_x[-1, 3:]) < 1e-3
    assert abs(res.q_cmd[-1, 2] - res.q[-1, 2]) < 1e-3


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_panda_pose_settles(kind):
    res = simulate(load_scenario("panda-pose", controller=kind))
    assert np.linalg.norm(res.e_x[-1, :3]) < 1e-5
    assert np.linalg.norm(res.e_x[-1, 3:]) < 1e-4
    assert abs(res.q_cmd[-1, 2] - res.q[-1, 2]) < 1e-3


def test_check_works_for_the_panda(capsys):
    """python -m nsctrl.check on a spatial scenario: Assumptions 1-4 with the Panda's R(q),
    the alpha intervals and both DOB limits over the run."""
    import json

    from nsctrl import check

    assert check.main(["panda-pose", "--json"]) == 0
    j = json.loads(capsys.readouterr().out)
    a = j["assumptions"]
    # semidefinite gains (PID on joint 3 only) and gravity: 1 and 2 fail, as for the chapter's own
    assert not a["1"]["holds"] and "positive definite on the span of joints 3" in a["1"]["detail"]
    assert a["3"]["holds"] and a["4"]["holds"]
    lo, hi = j["alpha_interval"]["torque"]
    assert lo == pytest.approx(8 * 400 / (7 * 400)) and 5 < hi < 10  # measured 7.43 1/s
    d = j["dob"]
    assert d["stable"] and d["margin"] < 0.5 and len(d["worst_q"]) == 7  # measured 0.118
    assert 0 < d["max_stable_g_dis_loop"] <= d["max_stable_g_dis"]  # measured 5068 <= 5080 rad/s


def _panda_toml(tmp_path, old, new, name="panda-pose"):
    from importlib.resources import files

    text = (files("nsctrl") / "scenarios" / f"{name}.toml").read_text()
    assert old in text
    (tmp_path / "sc.toml").write_text(text.replace(old, new))
    return tmp_path / "sc.toml"


def _sim_cli(tmp_path, *args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "nsctrl.sim", *map(str, args), "--no-plots",
                           "--out", "out"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("old, new, expected", [
    ("position = [0.30689057, 0.1, 0.49028205]", "position = [1.5, 0.1, 0.5]",
     "sc.toml: work.position = (1.5, 0.1, 0.5): out of reach: "),
    ('q = [0.0, "-pi/4", 0.0, "-3*pi/4", 0.0, "pi/2", "pi/4"]',
     'q = [0.0, "-pi/4", 0.0, 0.0, 0.0, "pi/2", "pi/4"]',
     "sc.toml: initial.q[3] = 0.0: outside the position limits [-3.0718, -0.0698] of panda_joint4"),
    ('task = "pose"', 'task = "position"', "sc.toml: work.rpy = ['pi', 0.0, '-pi/12']: only for task"),
    ("K_D = [60.0, 60.0, 60.0, 60.0, 60.0, 60.0]", "K_D = [60.0, 60.0, 60.0]",
     "sc.toml: work.K_D = [60.0, 60.0, 60.0]: expected 6 entries"),
])
def test_spatial_scenario_errors_exit_2(tmp_path, old, new, expected):
    r = _sim_cli(tmp_path, _panda_toml(tmp_path, old, new))
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.splitlines()
    assert expected in line, line
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_joint_limit_stops_the_run_or_is_reported(tmp_path):
    """Joint 7 (its rotation does not move the flange origin: null space of the position
    task) commanded beyond its range (2.8973 rad): limits.action = "stop" ends the run with
    exit 1 naming the joint and the time; "report" lets it run on."""
    path = _panda_toml(tmp_path, 'q_cmd = [-0.19271061, "-pi/4", 0.4, "-3*pi/4", 0.29871394, '
                       '"pi/2", 0.28123279]', 'q_cmd = [-0.19271061, "-pi/4", 0.4, "-3*pi/4", '
                       '0.29871394, "pi/2", 3.2]', name="panda-position")
    r = _sim_cli(tmp_path, path, "--controller", "nso")
    assert r.returncode == 1, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "panda-position/nso: stopped at t = " in line and "joint panda_joint7 left its " \
        "position limits [-2.8973, 2.8973]" in line, line
    sc = load_scenario(path, controller="nso")
    res = simulate(dataclasses.replace(sc, duration=8.0,
                                       limits=dataclasses.replace(sc.limits, action="report")))
    assert res.completed and res.q[:, 6].max() > 2.8973
