"""nsctrl.library.Library: the one reader of the manifest and the named calls into csrc/loop.c.

A field of the compiled loop that is missing, unknown, passed by position or of the
wrong size fails with a TypeError naming it; packing names a missing or ill-sized block.
"""

from __future__ import annotations

import numpy as np
import pytest

from nsctrl.spec import load_scenario
from nsctrl.controller import Controller, loop_vectors
from nsctrl.library import Library, offset, pack, size, unpack
from nsctrl.model import Robot
from nsctrl.simulation import n_records


@pytest.fixture(scope="module")
def setup():
    sc = load_scenario("paper")
    robot = Robot(sc.robot)
    return sc, robot, loop_vectors(sc, robot)


def loop_fields(sc, robot, vec, periods=20):
    """Every field of Library.simulate for a short run of the scenario."""
    lib, law, n = robot.lib, vec.law, sc.n
    R = n_records(periods, 1)
    ctrl = Controller(sc, robot, vectors=vec)
    return {**vec.loop_fields(), "k0": 0, "k1": periods + 1, "n_periods": periods,
            "substeps": sc.substeps, "Ts": sc.Ts, "record_every": 1, "dq_limit": 1e3,
            "q": np.array(sc.q0, float), "dq": np.array(sc.dq0, float), "s": ctrl.s.copy(),
            "rec_t": np.zeros(R), "rec_q": np.zeros((R, n)), "rec_dq": np.zeros((R, n)),
            "rec_tau": np.zeros((R, n)), "rec_s": np.zeros((R, lib.size(law, "s"))),
            "rec_y": np.zeros((R, lib.size(law, "y"))), "rec_q_meas": np.zeros((0, n)),
            "rec_dq_meas": np.zeros((0, n))}


def test_named_call_runs_and_matches_the_python_controller(setup):
    """The named call runs the loop; its first torque is the Controller's for the same state
    (bitwise: the same generated function on the same inputs)."""
    sc, robot, vec = setup
    f = loop_fields(sc, robot, vec)
    status, k = robot.lib.simulate(**f)
    assert (status, k) == (0, 21)
    ctrl = Controller(sc, robot)
    assert np.array_equal(f["rec_tau"][0], ctrl.step(np.array(sc.q0), np.array(sc.dq0)))


@pytest.mark.parametrize("field", ["c", "rec_y", "seed", "step"])
def test_a_missing_field_is_named(setup, field):
    sc, robot, vec = setup
    f = loop_fields(sc, robot, vec)
    del f[field]
    with pytest.raises(TypeError, match=rf"'{field}'"):
        robot.lib.simulate(**f)


def test_an_unknown_field_is_named(setup):
    sc, robot, vec = setup
    f = loop_fields(sc, robot, vec)
    f["q_cmd"] = np.zeros(sc.n)
    with pytest.raises(TypeError, match="simulate\\(\\): unknown field 'q_cmd'"):
        robot.lib.simulate(**f)
    f["rec_qm"] = f.pop("rec_q_meas")  # a renamed field
    del f["q_cmd"]
    with pytest.raises(TypeError, match="unknown field 'rec_qm'"):
        robot.lib.simulate(**f)


def test_positional_fields_are_refused(setup):
    sc, robot, vec = setup
    f = loop_fields(sc, robot, vec)
    with pytest.raises(TypeError, match="positional"):
        robot.lib.simulate(f.pop("step"), **f)


@pytest.mark.parametrize("field, bad", [("c", lambda v: v[:-1]), ("p_ctrl", lambda v: np.append(v, 0.0)),
                                        ("d", lambda v: v[:3])])
def test_a_vector_of_the_wrong_size_is_named(setup, field, bad):
    """The size a layout gives is checked against the generated function's (exactly)."""
    sc, robot, vec = setup
    f = loop_fields(sc, robot, vec)
    f[field] = np.ascontiguousarray(bad(f[field]))
    with pytest.raises(TypeError, match=rf"simulate: {field} must be a C-contiguous float64 array "
                                        rf"of {np.size(getattr(vec, field))} entries"):
        robot.lib.simulate(**f)


def test_integrate_names_its_fields(setup):
    sc, robot, _ = setup
    lib = robot.lib
    with pytest.raises(TypeError, match="'rec_y'"):
        lib.integrate(rk4="tpid_rk4", out="tpid_out", n_steps=1, dt=1e-3,
                      x=np.zeros(lib.size("tpid", "x")), p=robot.p, c=np.zeros(lib.size("tpid", "c")),
                      rec_x=np.zeros((2, lib.size("tpid", "x"))))
    with pytest.raises(KeyError, match="no generated function tpid_rk5"):
        lib.integrate(rk4="tpid_rk5", out="tpid_out", n_steps=1, dt=1e-3, x=np.zeros(1), p=robot.p,
                      c=np.zeros(1), rec_x=np.zeros(1), rec_y=np.zeros(1))


def test_layouts_pack_unpack_offset_follow_the_manifest(setup):
    """Every layout of the manifest: pack(unpack(v)) == v, offsets are cumulative sizes."""
    _, robot, _ = setup
    lib = robot.lib
    params = lib.manifest["params"]
    rng = np.random.default_rng(3)
    for group, entry in params.items():
        vectors = [None] if group == "robot" else list(entry)
        for v in vectors:
            lay = lib.layout(group, v)
            assert lay == [tuple(b) for b in (entry if v is None else entry[v])]
            x = rng.normal(size=size(lay))
            assert np.array_equal(lib.pack(group, v, lib.unpack(group, v, x)), x)
            sizes = np.cumsum([0] + [s for _, s in lay])
            assert [lib.offset(group, v, b) for b, _ in lay] == sizes[:-1].tolist()


def test_pack_names_a_missing_or_ill_sized_block(setup):
    _, robot, _ = setup
    lib = robot.lib
    values = {"F": np.zeros(2), "F_on": (0, 1), "F_freq": 0.0, "T": np.zeros(4), "T_on": (0, 1)}
    with pytest.raises(ValueError, match="disturbance.d: T_freq: missing"):
        lib.pack("disturbance", "d", values)
    with pytest.raises(ValueError, match="disturbance.d: T: expected 4 entries, got 3"):
        lib.pack("disturbance", "d", {**values, "T_freq": 0.0, "T": np.zeros(3)})
    with pytest.raises(ValueError, match="robot: expected 29 entries, got 8"):  # 4 l, lc, m, I; g0; 4 armature, damping, friction
        lib.unpack("robot", None, np.zeros(8))
    with pytest.raises(KeyError, match="no generated 'pid_pose'"):
        lib.layout("pid_pose", "c")
    with pytest.raises(KeyError, match="no block 'z'"):
        offset([("w", 2)], "z")
    with pytest.raises(KeyError, match="no generated function 'qddd'"):
        lib.function("qddd")
    assert np.array_equal(unpack(pack({"a": 1.0, "b": (2, 3)}, [("a", 1), ("b", 2)]),
                                 [("a", 1), ("b", 2)])["b"], [2.0, 3.0])


def test_names_are_built_in_one_place(setup):
    _, robot, _ = setup
    lib = robot.lib
    assert Library.name("pid_position", "step") == "pid_position_step"
    assert lib.c_name("rk4") == f"nsctrl_{robot.model_id}_rk4"
    assert all(lib.has_function(Library.name("pid_position", p)) for p in ("step", "init"))


def test_period_is_the_pure_map_step_runs(setup):
    """Controller.period leaves the controller untouched; step is period on its state and clock."""
    sc, robot, _ = setup
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0) + 0.01, np.array(sc.dq0) + 0.1
    s0 = ctrl.s.copy()
    tau, s1, y = ctrl.period(q, dq, s0, 0.0)
    assert np.array_equal(ctrl.s, s0) and ctrl.k == 0
    assert np.array_equal(ctrl.step(q, dq), tau) and np.array_equal(ctrl.s, s1)
    assert np.array_equal(ctrl.y, y)
    tau2, _, _ = ctrl.period(q, dq, s1, sc.Ts)
    assert np.array_equal(ctrl.step(q, dq), tau2)
