"""The moving command evaluated in C (nsctrl/csrc/command.c, nsctrl/trajectory/table.py)
against nsctrl.trajectory's own NumPy evaluation (Command.samples), for every kind of
moving command: the shipped circles (sampled CSV files), waypoints for the task, the
orientation and the null-space joints, and a sampled file with a turning orientation;
then the closed loop with the command evaluated in C against the loop fed NumPy's rows
per chunk (the path of nsctrl.simulate before the table)."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from importlib.resources import files

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario, simulate
from nsctrl.controller import loop_vectors
from nsctrl.simulation import CHUNK, n_records
from nsctrl.spec import matrix_rpy, scenario_from_dict
from nsctrl.trajectory import so3
from nsctrl.trajectory.command import resolve
from nsctrl.trajectory.table import GEODESIC, HEADER

SCENARIOS = files("nsctrl") / "scenarios"


def _toml(name: str) -> dict:
    return tomllib.loads((SCENARIOS / f"{name}.toml").read_text())


def paper_waypoints():
    """The chapter's arm: task waypoints (absolute) and null-space waypoints (relative) on q1, q4."""
    d = _toml("paper")
    d.update(duration=3.0)
    d["work"]["waypoints"] = [{"t": 0.2, "position": [0.5, 0.5]}, {"t": 1.0, "position": [0.55, 0.45]},
                              {"t": 1.7, "position": [0.48, 0.52]}, {"t": 2.5, "position": [0.52, 0.5]}]
    for key in ("q_cmd", "blend_time"):
        d["null"].pop(key, None)
    d["null"].update(relative=True, waypoints=[{"t": 0.0, "q": [0.0, 0.0, 0.0, 0.0]},
                                               {"t": 1.2, "q": [0.3, 0.0, 0.0, 0.2]},
                                               {"t": 2.4, "q": [0.1, 0.0, 0.0, -0.1]}])
    return scenario_from_dict(d, "paper-waypoints.toml")


def panda_waypoints():
    """The Panda's pose task through orientation waypoints (relative): a turn of 177.6 degrees,
    one across the +-pi wrap of yaw (the short way: 4.6 degrees), then a tilted one."""
    d = _toml("panda-circle")
    d.update(duration=5.0)
    del d["work"]["trajectory"]
    d["work"]["waypoints"] = [
        {"t": 0.0, "position": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]},
        {"t": 1.0, "position": [0.02, 0.0, -0.03], "rpy": [0.0, 0.0, 3.1]},
        {"t": 2.0, "position": [0.0, 0.03, -0.05], "rpy": [0.0, 0.0, -3.1]},
        {"t": 3.5, "position": [-0.02, 0.0, -0.02], "rpy": [0.4, -0.3, 2.0]},
        {"t": 4.0, "position": [0.0, 0.0, 0.0], "rpy": [0.4, -0.3, 2.2]}]
    return scenario_from_dict(d, "panda-waypoints.toml")


def panda_turning_csv(tmp_path):
    """The Panda's pose task from a sampled file with roll, pitch, yaw columns: the flange
    turns 2.5 rad about a tilted axis while it moves (relative to the start pose)."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.02)
    u = np.clip(t / 3.0, 0, 1)
    ang = 2.5 * u**3 * (10 - 15 * u + 6 * u**2)
    axis = np.array([0.3, -0.4, 0.866]) / np.linalg.norm([0.3, -0.4, 0.866])
    rows = ["t,x,y,z,roll,pitch,yaw"]
    for tk, a in zip(t, ang):
        rpy = matrix_rpy(so3.exp(a * axis).tolist())
        rows.append(",".join(f"{v:.15g}" for v in (tk, 0.03 * np.sin(a), 0.0, -0.02 * a, *rpy)))
    (tmp_path / "turn.csv").write_text("\n".join(rows) + "\n")
    d = _toml("panda-circle")
    d.update(duration=3.5)
    d["work"]["trajectory"] = "turn.csv"
    return scenario_from_dict(d, str(tmp_path / "panda-turn.toml"), base=tmp_path)


def shipped(name):
    return lambda tmp_path: load_scenario(name)


CASES = {"panda-circle": shipped("panda-circle"), "paper-circle": shipped("paper-circle"),
         "paper-waypoints": lambda tmp_path: paper_waypoints(),
         "panda-waypoints": lambda tmp_path: panda_waypoints(), "panda-turning-csv": panda_turning_csv}


def command_of(sc):
    robot = Robot(sc.robot)
    sc = resolve(sc, robot)
    return sc, robot, loop_vectors(sc, robot).command


def c_rows(robot, cmd, t):
    r = np.tile(cmd.r0, (len(t), 1))
    robot.lib.command(command=cmd.table, t=np.ascontiguousarray(t, float), r=r)
    return r


def times(sc, cmd, seed=0):
    """Every sampling instant of the run, each knot exactly and 1e-9 s either side, a time
    before the first and after the last knot, in a seeded random order (the C search of the
    segment starts from the last one, so an unordered stream exercises both directions)."""
    knots = [p.t for p in (sc.work.path, sc.null.path) if p is not None]
    k = np.concatenate([np.asarray(x, float) for x in knots])
    t = np.concatenate([np.arange(sc.n_periods + 1) * sc.Ts, k, k - 1e-9, k + 1e-9, [-1.0, k.max() + 5]])
    return t, np.random.default_rng(seed).permutation(t)


@pytest.mark.parametrize("case", list(CASES))
def test_the_c_command_is_numpys(case, tmp_path):
    """The table's C evaluation against Command.samples at every instant of the run (in time
    order, as the loop evaluates it) and at the knots and in random order.

    Tolerance: the position, joint and sampled-rotation pieces (Hermite5) are evaluated by the
    same operations in the same order in IEEE double without contraction, so they must be
    bitwise NumPy's. The orientation waypoints' timing s(u) = u^3 (10 - 15u + 6u^2) takes u^3
    from the C library's pow against NumPy's power, each within an ulp of the exact cube,
    so those columns may differ by a few ulps: bounded by 1e-14 times each column's largest
    magnitude (about 45 ulps). (With glibc they are bitwise too: its pow(u, 3) was NumPy's
    u**3 at 100001 points of [0, 1].)
    """
    sc, robot, cmd = command_of(CASES[case](tmp_path))
    assert not cmd.constant and cmd.table[0] >= 1
    geodesic = np.zeros(cmd.size, bool)
    k = 1
    for _ in range(int(cmd.table[0])):
        kind, N, d, *off = cmd.table[k:k + HEADER].astype(int)
        if kind == GEODESIC:
            for o in off[:3]:
                geodesic[o:o + 3] = True
            geodesic[off[3]:off[3] + 9] = True
        k += HEADER + N + 1 + (6 * N * d if kind != GEODESIC else 3 * N + 9 * (N + 1))
    assert k == cmd.table.size
    for t in times(sc, cmd):
        A, B = cmd.samples(t), c_rows(robot, cmd, t)
        assert np.array_equal(A[:, ~geodesic], B[:, ~geodesic]), np.abs(A - B)[:, ~geodesic].max()
        scale = np.maximum(np.abs(A[:, geodesic]).max(axis=0), 1.0)
        assert np.all(np.abs(A[:, geodesic] - B[:, geodesic]) <= 1e-14 * scale)
    if case == "panda-waypoints":  # the wrap: the short way round, 0.08 rad, not 6.2 rad
        R = cmd.rotation_matrices(np.array([1.0, 2.0]))
        assert np.linalg.norm(so3.log(R[1] @ R[0].T)) == pytest.approx(2 * np.pi - 6.2, abs=1e-12)


def test_the_controller_steps_with_the_c_command():
    """Controller.step and Controller.period evaluate the same table: r at each step is
    Command.samples' (bitwise, a sampled path)."""
    sc = load_scenario("panda-circle")
    robot = Robot(sc.robot)
    ctrl = Controller(sc, robot)
    q, dq = np.array(sc.q0, float), np.zeros(sc.n)
    ks = [0, 1, 5000, 5001, 12345, 40000, 215000, 300000, 7]
    for k in ks:
        ctrl.k = k
        ctrl.step(q, dq)
        assert np.array_equal(ctrl.r, ctrl.command.samples(k * sc.Ts)[0]), k
    tau, _, _ = ctrl.period(q, dq, ctrl.s, 2.0)
    tau_ref, _, _ = ctrl.period(q, dq, ctrl.s, 2.0, ctrl.command.samples(2.0)[0])
    assert np.array_equal(tau, tau_ref)


def run_loop(sc, robot, vec, rows: bool):
    """The compiled loop over the whole run in chunks of CHUNK periods, the command from the
    table (rows False: what nsctrl.simulate does) or as NumPy's rows of each chunk with a
    table of no pieces (rows True: nsctrl.simulate before the table). The recorded arrays."""
    ctrl = Controller(sc, robot, vectors=vec)
    N, R, n, lib, law = sc.n_periods, n_records(sc.n_periods, sc.record_every), sc.n, robot.lib, vec.law
    rec = {"rec_t": np.zeros(R), "rec_q": np.zeros((R, n)), "rec_dq": np.zeros((R, n)),
           "rec_tau": np.zeros((R, n)), "rec_s": np.zeros((R, lib.size(law, "s"))),
           "rec_y": np.zeros((R, lib.size(law, "y"))), "rec_q_meas": np.zeros((0, n)),
           "rec_dq_meas": np.zeros((0, n))}
    state = {"q": np.array(sc.q0, float), "dq": np.array(sc.dq0, float), "s": ctrl.s.copy()}
    fields = vec.loop_fields()
    k, status = 0, 0
    while k <= N and status == 0:
        k1 = min(k + CHUNK, N + 1)
        if rows:
            fields.update(command=np.zeros(1), r=vec.command.samples(np.arange(k, k1) * sc.Ts))
        status, k = lib.simulate(**fields, **rec, **state, k0=k, k1=k1, n_periods=N,
                                 substeps=sc.substeps, Ts=sc.Ts, record_every=sc.record_every,
                                 dq_limit=1e3)
    assert status == 0
    return rec


@pytest.mark.parametrize("case,kind,seconds", [("paper-circle", "pid", 4.0), ("paper-circle", "nso", 4.0),
                                               ("panda-circle", "pid", 3.0), ("panda-circle", "nso", 3.0),
                                               ("paper-waypoints", "pid", 3.0),
                                               ("panda-waypoints", "nso", 2.5)])
def test_the_closed_loop_is_todays(case, kind, seconds, tmp_path):
    """The loop with the command evaluated in C gives the recorded signals of the loop fed
    NumPy's rows per chunk: bitwise where every piece is a Hermite5 (the circles, the paper
    waypoints); with orientation waypoints to 1e-9 in every signal, for a C library whose
    pow(u, 3) is not NumPy's cube: the orientation rows scaled by 1 + 4e-16 (2 ulps) moved the
    recorded signals (torques, observer states) by at most 8e-13 over this 2.5 s run (measured;
    with glibc the run is bitwise too). nsctrl.simulate records the table's run."""
    sc = replace(CASES[case](tmp_path).with_controller(kind), duration=seconds)
    sc, robot, _ = command_of(sc)
    vec = loop_vectors(sc, robot)
    assert vec.command.table.size > 1
    a, b = run_loop(sc, robot, vec, rows=False), run_loop(sc, robot, vec, rows=True)
    for key in a:
        if case == "panda-waypoints":
            np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-9, err_msg=key)
        else:
            assert a[key].tobytes() == b[key].tobytes(), key
    res = simulate(sc)
    assert np.array_equal(res.q, a["rec_q"]) and np.array_equal(res.tau, a["rec_tau"])


def test_a_malformed_table_is_refused():
    """The C reader checks the table's structure and names what is wrong (ValueError)."""
    sc, robot, cmd = command_of(load_scenario("paper-circle"))
    t = np.zeros(1)
    for bad, why in [(cmd.table[:-1], "truncated data"), (np.append(cmd.table, 0.0), "left over"),
                     (np.array([9.0]), "piece count"),
                     (np.array([1.0, 5, 1, 2, 0, 2, 4, -1]), "unknown kind")]:
        with pytest.raises(ValueError, match=f"command: command table: .*{why}"):
            robot.lib.command(command=np.ascontiguousarray(bad), t=t, r=cmd.r0.copy())
    shifted = cmd.table.copy()
    shifted[1 + 3] = cmd.size  # the position offset past the end of r
    with pytest.raises(ValueError, match="offset outside r"):
        robot.lib.command(command=shifted, t=t, r=cmd.r0.copy())
    with pytest.raises(TypeError, match="'r'"):
        robot.lib.command(command=cmd.table, t=t)
