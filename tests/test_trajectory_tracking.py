"""Tracking on the plant (issue 16): panda-circle and paper-circle with both controllers, the
feedforward law tracking to the joint observer's accuracy once the null-space terms are off,
every task dimension (m = 2, 3, 6), and a constant path reducing bit for bit to the step."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from importlib.resources import files

import numpy as np
import pytest

from nsctrl import Robot, load_scenario, simulate
from nsctrl.spec import scenario_from_dict
from nsctrl.trajectory.tracking import tracking_metrics

# Tracking errors of the shipped scenarios (metrics of nsctrl.trajectory.tracking; measured:
# paper-circle pid RMS 10.0 mm, peak 17.9 mm, lag 28.5 ms; nso 3.5 mm, 5.7 mm, 14.4 ms;
# panda-circle pid 0.55 mm, 1.04 mm, 1.1 mrad, nso 0.49 mm, 0.87 mm, 0.94 mrad). The bounds
# are those with a margin of about 25 %: most of the error is the chapter's null-space
# terms acting on the whole dq (J_vn = I, not projected), which the work-space observer
# only partly cancels (docs/controller.md, "Trajectories").
BOUNDS = {
    ("paper-circle", "pid"): dict(rms_position_error_m=0.0125, peak_position_error_m=0.0225, lag_s=0.036),
    ("paper-circle", "nso"): dict(rms_position_error_m=0.0045, peak_position_error_m=0.0072, lag_s=0.018),
    ("panda-circle", "pid"): dict(rms_position_error_m=7e-4, peak_position_error_m=1.3e-3,
                                  rms_orientation_error_rad=1.4e-3, peak_orientation_error_rad=2.7e-3),
    ("panda-circle", "nso"): dict(rms_position_error_m=6.2e-4, peak_position_error_m=1.1e-3,
                                  rms_orientation_error_rad=1.2e-3, peak_orientation_error_rad=2.2e-3),
}


@pytest.mark.slow
@pytest.mark.parametrize("name,kind", list(BOUNDS))
def test_shipped_circles_are_tracked(name, kind):
    sc = load_scenario(name, controller=kind)
    res = simulate(sc)
    m = tracking_metrics(res, Robot(sc.robot))
    for key, bound in BOUNDS[(name, kind)].items():
        assert 0 <= m[key] < bound, (key, m[key])
    # the commanded null-space joints stay near their commands (rad)
    assert max(j["peak_rad"] for j in m["null_joints"].values()) < (0.2 if name == "paper-circle" else 0.08)


def no_null_terms(sc):
    """The scenario with the null-space controller's gains zero (no K_P, K_I, K_D)."""
    def zero(g):
        return replace(g, **{k: (0.0,) * sc.n for k in ("K_P", "K_I", "K_D") if hasattr(g, k)})
    return replace(sc, controllers=tuple((k, zero(g)) for k, g in sc.controllers))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
@pytest.mark.parametrize("name,task", [("paper-circle", "position"), ("panda-circle", "position"),
                                       ("panda-circle", "pose")])
def test_feedforward_tracks_to_the_joint_observers_accuracy(name, task, kind):
    """Without the null-space terms the law with feedforward tracks the circle to ~10 um, with
    no lag: what is left is the joint observer's finite bandwidth (g_dis = 300 rad/s)."""
    sc = no_null_terms(load_scenario(name, controller=kind))
    if task != sc.work.task:
        sc = replace(sc, work=replace(sc.work, task=task, rpy=None, K_P=sc.work.K_P[:3],
                                      K_D=sc.work.K_D[:3], xd_cmd=(0.0,) * 3,
                                      motion_limits=None,
                                      path=replace(sc.work.path, rotation=None)))
    sc = replace(sc, duration=8.0 if name == "paper-circle" else 10.0)
    m = tracking_metrics(simulate(sc), Robot(sc.robot))
    assert m["rms_position_error_m"] < 5e-5 and abs(m["lag_s"]) < 1e-3, m
    if task == "pose":
        assert m["rms_orientation_error_rad"] < 1e-4, m


def test_a_constant_path_is_bitwise_the_step_command():
    """Waypoints that stay at the step command, evaluated every period (one r row per instant
    through the compiled loop), give the step scenario's results bit for bit."""
    base = load_scenario("paper")
    sc = replace(base, duration=0.5)
    wp = [{"t": 0.0, "position": list(sc.work.x_cmd)}, {"t": 0.3, "position": list(sc.work.x_cmd)}]
    d = tomllib.loads((files("nsctrl") / "scenarios" / "paper.toml").read_text())
    d["duration"] = 0.5
    d["work"]["waypoints"] = wp
    moving = scenario_from_dict(d, "paper-waypoints.toml")
    assert moving.work.path is not None
    for kind in ("pid", "nso"):
        a = simulate(sc.with_controller(kind))
        b = simulate(moving.with_controller(kind))
        for key, x in a.arrays().items():
            assert x.tobytes() == b.arrays()[key].tobytes(), key
