"""panda-limits closed around MuJoCo's Panda (the independent plant of
tests/test_mujoco_loop.py: the same URDF, RK4 at Ts, no armature, damping, limits or
contacts): without avoidance a joint crosses its limit, with it every joint stays at least
delta/2 from its limits and the task reaches its command within 1 mm."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import numpy as np
import pytest

from nsctrl import Controller, load_scenario
from nsctrl.spec import scenario_from_dict
from nsctrl.null.inside import distance_to_limits
from test_mujoco_loop import mujoco_panda  # MuJoCo's import of the shipped Panda, one home

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is in the test extra (pip install -e '.[test]')")

LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])


def run_on_mujoco(sc):
    """(t, q, e_x) at every period of the scenario on MuJoCo's plant."""
    m = mujoco_panda(sc.Ts)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = sc.q0, sc.dq0
    ctrl = Controller(sc)
    q, e = np.empty((sc.n_periods, 7)), np.empty((sc.n_periods, 3))
    for k in range(sc.n_periods):
        d.qfrc_applied[:] = ctrl.step(d.qpos, d.qvel)
        q[k], e[k] = d.qpos, ctrl.diagnostics["e_x"]
        mujoco.mj_step(m, d)
    return np.arange(sc.n_periods) * sc.Ts, q, e


def without_avoidance(kind):
    d = tomllib.loads((files("nsctrl") / "scenarios" / "panda-limits.toml").read_text())
    d["null"] = {}
    return scenario_from_dict(d, "panda-limits.toml", controller=kind)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_mujoco_panda_limits_without_and_with_avoidance(kind):
    _, q, _ = run_on_mujoco(without_avoidance(kind))
    assert distance_to_limits(q, LOWER, UPPER).min() < -0.1   # crosses a limit by > 0.1 rad
    sc = load_scenario("panda-limits", controller=kind)
    t, q, e = run_on_mujoco(sc)
    assert distance_to_limits(q, LOWER, UPPER).min() >= sc.null.limit_margin[0] / 2
    err = np.linalg.norm(e, axis=1)
    assert err[t >= 1.5].max() <= 1e-3 and err[-1] <= 1e-6
