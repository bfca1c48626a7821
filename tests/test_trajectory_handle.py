"""The command table read once (nsctrl/csrc/command.c, ``command_table``; Library.command_table):
Controller.step along a sampled path of 100,000 segments against the compiled loop at the
same instants and against NumPy's rows, the copy's immutability, and a malformed table
refused when it is read, not at a step."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario
from nsctrl.controller import loop_vectors
from nsctrl.trajectory.command import resolve
from nsctrl.trajectory.spec import Trajectory

SEGMENTS = 100_000


@pytest.fixture(scope="module")
def long_path():
    """panda-circle with its path replaced by a sampled circle of SEGMENTS segments (radius
    0.05 m in the y-z plane, relative, the orientation held) over the run: about two
    sampling periods per segment; the run cut to 6.1 s (the loop records every instant of
    it). The resolved scenario, its robot and its loop vectors."""
    sc = load_scenario("panda-circle", controller="pid")
    t = np.linspace(0.0, sc.duration, SEGMENTS + 1)
    a = 2 * np.pi * t / sc.duration
    pts = np.column_stack([np.zeros_like(a), 0.05 * np.sin(a), 0.05 * (np.cos(a) - 1)])
    path = Trajectory("sampled", tuple(t), tuple(map(tuple, pts)), relative=True,
                      source="test: a long path")
    sc = replace(sc, work=replace(sc.work, path=path), duration=6.1)
    robot = Robot(sc.robot)
    sc = resolve(sc, robot)
    return sc, robot, loop_vectors(sc, robot)


def loop_window(sc, robot, vec, s0, k0: int, periods: int) -> dict:
    """The compiled loop (``Library.simulate``, the table read by the loop itself) over the
    instants k0 .. k0 + periods - 1 from the scenario's q(0), dq(0) and the state s0, every
    instant recorded: rows (q_k, dq_k, tau_k, s_k, y_k) of the instants k0 ...."""
    lib, law, n, R = robot.lib, vec.law, sc.n, sc.n_periods + 1
    rec = {"rec_t": np.zeros(R), "rec_q": np.zeros((R, n)), "rec_dq": np.zeros((R, n)),
           "rec_tau": np.zeros((R, n)), "rec_s": np.zeros((R, lib.size(law, "s"))),
           "rec_y": np.zeros((R, lib.size(law, "y"))), "rec_q_meas": np.zeros((0, n)),
           "rec_dq_meas": np.zeros((0, n))}
    state = {"q": np.array(sc.q0, float), "dq": np.array(sc.dq0, float), "s": s0.copy()}
    status, k = lib.simulate(**vec.loop_fields(), **rec, **state, k0=k0, k1=k0 + periods,
                             n_periods=sc.n_periods, substeps=sc.substeps, Ts=sc.Ts,
                             record_every=1, dq_limit=1e3)
    assert (status, k) == (0, k0 + periods)
    return {key[4:]: v[k0:k0 + periods] for key, v in rec.items() if not key.endswith("_meas")}


def test_a_step_on_a_long_path_is_the_loops(long_path):
    """Controller.step along the 100,000-segment path, from an instant deep in the run (the
    table read once, in the constructor), gives the compiled loop's torque, next state and
    diagnostics at every instant, fed the loop's q and dq: bitwise (the same generated step on
    the same inputs; the command by the same C evaluation of the same table). Its r is NumPy's
    Command.samples bitwise (Hermite5 pieces only: same operations, same order, no
    contraction; tests/test_trajectory_table.py), also at instants in random order (the
    segment search jumps)."""
    sc, robot, vec = long_path
    assert vec.command.table.size > 2 * 6 * 3 * SEGMENTS  # position and rotation, 100,000 each
    ctrl = Controller(sc, robot, vectors=vec)
    k0, periods = 60_000, 40  # t = 6 s: segment 27,906 of the position's 100,000
    rec = loop_window(sc, robot, vec, ctrl.s, k0, periods)
    ctrl.k, ctrl.s = k0, rec["s"][0].copy()
    for j in range(periods):
        tau = ctrl.step(rec["q"][j], rec["dq"][j])
        assert tau.tobytes() == rec["tau"][j].tobytes(), j
        assert ctrl.y.tobytes() == rec["y"][j].tobytes(), j
        if j + 1 < periods:
            assert ctrl.s.tobytes() == rec["s"][j + 1].tobytes(), j
        assert np.array_equal(ctrl.r, vec.command.samples((k0 + j) * sc.Ts)[0]), j
    q, dq = np.array(sc.q0, float), np.zeros(sc.n)
    for k in np.random.default_rng(0).integers(0, sc.n_periods + 1, 25):
        ctrl.k = int(k)
        ctrl.step(q, dq)
        assert np.array_equal(ctrl.r, vec.command.samples(k * sc.Ts)[0]), k


def test_the_table_read_is_a_copy_that_cannot_change(long_path):
    """The CommandTable copies the table: overwriting the caller's array afterwards does not
    change its rows (bitwise the rows before); its ``table`` view is read-only and cannot be
    made writable; Command.table itself is read-only."""
    sc, robot, vec = long_path
    table = np.array(vec.command.table)  # a writable copy to overwrite
    cmd = robot.lib.command_table(table, vec.command.size)
    assert cmd.size == vec.command.size == len(vec.command.r0)
    t = np.array([0.0, 3.3, 15.0, 21.0, 30.0])  # the path's t: 0 .. 21.5 s
    before = np.tile(vec.command.r0, (len(t), 1))
    for row, tk in zip(before, t):
        cmd(tk, row)
    table[1:] = 0.0
    after = np.tile(vec.command.r0, (len(t), 1))
    for row, tk in zip(after, t):
        cmd(tk, row)
    assert after.tobytes() == before.tobytes()
    assert np.array_equal(before, vec.command.samples(t))
    view = cmd.table
    assert np.array_equal(view, vec.command.table) and not view.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        view[0] = 2.0
    with pytest.raises(ValueError):
        view.setflags(write=True)
    with pytest.raises(ValueError, match="read-only"):
        vec.command.table[0] = 2.0
    with pytest.raises(TypeError, match="r must be a writable C-contiguous float64 array of"):
        cmd(1.0, np.zeros(vec.command.size - 1))


def test_a_malformed_table_is_refused_when_read():
    """A table whose shape or knots are wrong: one line naming the function, the table and
    what is wrong, raised by command_table and by the Controller's constructor (before any
    step), not later."""
    sc = load_scenario("paper-circle")
    robot = Robot(sc.robot)
    sc = resolve(sc, robot)
    vec = loop_vectors(sc, robot)
    table, size, lib = vec.command.table, vec.command.size, robot.lib
    N = int(table[2])
    knots = table.copy()
    knots[1 + 7 + N // 2] = knots[1 + 7 + N // 2 - 1]  # a repeated knot
    for bad, why in [(table[:-1], "truncated data"), (np.append(table, 0.0), "left over"),
                     (np.array([9.0]), "piece count"), (knots, "knots not strictly increasing"),
                     (np.array([1.0, 5, 1, 2, 0, 2, 4, -1]), "unknown kind")]:
        with pytest.raises(ValueError, match=f"^command_table: command table: .*{why}") as e:
            lib.command_table(np.ascontiguousarray(bad), size)
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="offset outside r"):
        lib.command_table(table, 2)  # r shorter than the table's offsets
    for wrong in (table.reshape(1, -1), table[::2], table.astype(np.float32)):
        with pytest.raises(TypeError, match="command must be a 1-D C-contiguous float64 array"):
            lib.command_table(wrong, size)
    vec.command.table = knots  # the Controller reads the table once, when it is built
    with pytest.raises(ValueError, match="knots not strictly increasing"):
        Controller(sc, robot, vectors=vec)
