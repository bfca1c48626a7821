"""Long runs (issue 19): a run recorded to disk chunk by chunk (nsctrl/recording.py) holds one
chunk in memory, gives the in-memory run's arrays and metrics bit for bit, and the CLI's
files of a multi-chunk run are the in-memory run's byte for byte; bad input fails in one
line with nothing half-written."""

from __future__ import annotations

import dataclasses
import errno
import json
import tracemalloc

import numpy as np
import pytest

from nsctrl import load_scenario, simulate
from nsctrl import sim as cli
from nsctrl.io import atomic_path
from nsctrl.metrics import compute_metrics
from nsctrl.metrics.pairwise import PairwiseSum
from nsctrl.metrics.stream import stream_metrics
from nsctrl.model import Robot
from nsctrl.recording import Recorder
from nsctrl.simulation import SimulationError

NAMES = ("t", "q", "dq", "tau", "x", "e_x", "xd", "x_cmd", "q_cmd", "xdd_dis_hat", "tau_dis_hat",
         "qdd_ref_work", "qdd_ref_null", "qdd_dis_hat", "z", "cond_JJT", "tau_ext", "state",
         "points", "q_meas", "dq_meas")


def short(name: str, duration: float, **kw):
    sc = load_scenario(name, controller=kw.pop("controller", None))
    return dataclasses.replace(sc, duration=duration, **kw)


def assert_same_arrays(a, b):
    """Every recorded array of b equals a's, bitwise (NaN where NaN), same shape."""
    for k in NAMES:
        x, y = getattr(a, k), getattr(b, k)
        assert (x is None) == (y is None), k
        if x is not None:
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), k


@pytest.mark.parametrize("name", ["paper", "paper-realistic", "paper-circle"])
def test_stored_run_equals_the_in_memory_run_bitwise(name, tmp_path):
    """paper (constant command), paper-realistic (noise: q_meas, quantised q), paper-circle (a
    moving command): 1501 rows in chunks of 37 (41 chunks, the last a partial one)."""
    sc = short(name, 1.5)
    a = simulate(sc, progress=False)
    b = simulate(sc, progress=False, store=tmp_path, chunk_rows=37, preview_points=100)
    assert b.store.rows == len(a.t) == 1501 and isinstance(b.q, np.memmap)
    assert_same_arrays(a, b)
    p = b.preview()  # every 16th row (ceil(1501 / 100)) and the last
    assert p.store is None and np.array_equal(p.t, np.r_[a.t[::16], a.t[-1:]])
    assert np.array_equal(p.points, np.concatenate([a.points[::16], a.points[-1:]]))


def test_a_diverged_stored_run_keeps_the_same_rows(tmp_path):
    """A run stopped by divergence (g_dis = 1000 rad/s at Ts = 0.1 ms, tests/test_simulation.py)
    at t = 2.6 ms, in the middle of a chunk: the same error and the same recorded rows."""
    base = short("paper", 1.0, controller="pid", record_every=1)
    sc = dataclasses.replace(base, dob=dataclasses.replace(base.dob, g_dis=1000.0))
    with pytest.raises(SimulationError) as mem:
        simulate(sc, progress=False)
    with pytest.raises(SimulationError) as disk:
        simulate(sc, progress=False, store=tmp_path, chunk_rows=7)
    assert str(mem.value) == str(disk.value)
    assert len(disk.value.result.t) == len(mem.value.result.t) == 26  # 3 chunks and 5 rows
    assert_same_arrays(mem.value.result, disk.value.result)


def _peak_bytes(sc, tmp_path, **kw) -> int:
    tracemalloc.start()
    try:
        simulate(sc, progress=False, store=tmp_path, **kw)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def test_a_stored_run_holds_one_chunk_whatever_its_length(tmp_path, monkeypatch):
    """By construction: the loop's rec_* arrays have chunk_rows + 1 rows (inspected as the
    recorder is made), and the peak of the traced allocations (NumPy reports its data to
    tracemalloc) of a run of 160 chunks exceeds that of 20 chunks by less than one chunk's
    signals, while in memory it grows by the recorded arrays (7x more rows)."""
    made = []
    real = Recorder.__init__

    def spy(self, rec, *a, **kw):
        made.append({k: v.shape[0] for k, v in rec.items() if v.size})
        real(self, rec, *a, **kw)

    monkeypatch.setattr(Recorder, "__init__", spy)
    sc = short("paper", 0.2, controller="pid", record_every=1)  # 2001 rows
    long = dataclasses.replace(sc, duration=1.6)  # 16001 rows
    _peak_bytes(sc, tmp_path / "w", chunk_rows=100, preview_points=10)  # warm: libraries loaded
    short_peak = _peak_bytes(sc, tmp_path / "a", chunk_rows=100, preview_points=10)
    long_peak = _peak_bytes(long, tmp_path / "b", chunk_rows=100, preview_points=10)
    assert all(set(m.values()) == {101} for m in made)
    r = simulate(long, progress=False, store=tmp_path / "c", chunk_rows=100, preview_points=10)
    row_bytes = sum(8 * np.prod(getattr(r, k).shape[1:], dtype=int) for k in NAMES
                    if getattr(r, k) is not None)
    chunk_bytes = 101 * row_bytes
    assert long_peak - short_peak < chunk_bytes, (long_peak, short_peak, chunk_bytes)
    tracemalloc.start()
    try:
        simulate(long, progress=False)
        memory_peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert memory_peak - long_peak > 14_000 * row_bytes  # the test can tell the two apart


@pytest.mark.parametrize("n, parts", [(1, 1), (7, 2), (129, 3), (8193, 5), (100_003, 9)])
def test_pairwise_sum_equals_numpy_bitwise(n, parts):
    """Fed in random parts, the sum is numpy.add.reduce's exactly (and so the mean np.mean's)."""
    rng = np.random.default_rng(n)
    a = rng.random(n) ** 2 * 10.0 ** rng.uniform(-6, 6, n)
    s = PairwiseSum(n)
    for part in np.split(a, np.sort(rng.integers(0, n, parts - 1))):
        s.add(part)
    assert s.value == np.add.reduce(a) and s.value / n == np.mean(a)


SHIPPED = ["paper", "paper-realistic", "paper-circle", "panda-pose", "panda-position",
           "panda-limits", "panda-circle", "fr3-pose", "fr3-null-sweep"]


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_stream_metrics_equal_compute_metrics_on_every_shipped_scenario(name, tmp_path):
    """Each shipped sampled scenario, as shipped, both controllers: the metrics (and the CLI's
    tracking metrics) of the run stored in 7 chunks equal the in-memory run's exactly."""
    base = load_scenario(name)
    robot = Robot(base.robot)
    for ctrl in base.controller_names():
        sc = base.with_controller(ctrl)
        a = simulate(sc, progress=False)
        b = simulate(sc, progress=False, store=tmp_path / ctrl, chunk_rows=len(a.t) // 7 + 3)
        assert stream_metrics(b, robot) == compute_metrics(a, robot)
        ma, mb = cli.run_metrics(a, robot), cli.run_metrics(b, robot)
        ma.pop("wall_time_s"), mb.pop("wall_time_s")
        assert ma == mb


def run_cli(tmp_path, name, *args):
    return cli.main(["paper", "--controller", "pid", "--out", str(tmp_path / name), "--quiet",
                     "--csv", "yes", *args])


def test_cli_multi_chunk_outputs_equal_in_memory(tmp_path, capsys):
    """paper/pid, 1001 rows: in chunks of 97 (11 chunks) the npz and csv are the in-memory
    run's byte for byte, metrics.json equal but for the wall time, figures drawn, and no
    chunk left in the output directory."""
    assert run_cli(tmp_path, "mem") == 0
    assert run_cli(tmp_path, "disk", "--chunk-rows", "97") == 0
    assert "recorded in chunks of 97 rows" in capsys.readouterr().out
    for f in ("pid.npz", "pid.csv"):
        assert (tmp_path / "mem" / f).read_bytes() == (tmp_path / "disk" / f).read_bytes(), f
    m = [json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("mem", "disk")]
    for x in m:
        del x["metrics"]["pid"]["wall_time_s"]
    assert m[0] == m[1]
    assert sorted(p.name for p in (tmp_path / "disk").iterdir()) == \
        sorted(p.name for p in (tmp_path / "mem").iterdir())
    assert (tmp_path / "disk" / "pid_responses.png").exists()


@pytest.mark.parametrize("bad", ["0", "-5"])
def test_bad_chunk_size_one_line_nothing_written(tmp_path, capsys, bad):
    assert run_cli(tmp_path, "out", "--chunk-rows", bad) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--chunk-rows {bad}" in err[0]
    assert not (tmp_path / "out").exists()


def test_unwritable_output_dir_one_line(tmp_path, capsys):
    """--out under a regular file (cannot be made, also as root): exit 2, one line naming it."""
    (tmp_path / "file").write_text("x")
    assert cli.main(["paper", "--out", str(tmp_path / "file" / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "output directory" in err[0] and "file/out" in err[0]


def test_a_write_failure_leaves_nothing_half_written(tmp_path, capsys, monkeypatch):
    """The disk full while the npz of a multi-chunk run is written: exit 2, one line, and no
    file, temporary or chunk left in the output directory."""
    def npz_then_full(path, arrays):
        with atomic_path(path) as tmp:
            tmp.write_bytes(b"partial")
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(cli, "write_npz", npz_then_full)
    assert run_cli(tmp_path, "out", "--chunk-rows", "97") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left" in err[0]
    assert list((tmp_path / "out").iterdir()) == []


def test_the_loop_records_only_inside_its_chunk_of_rows():
    """csrc/loop.c with rec_row0: a call whose rows are not all in the arrays is refused
    (ValueError naming both ranges) before it runs; one that fits writes entry r - rec_row0."""
    from nsctrl.controller import Controller, loop_vectors

    sc = load_scenario("paper", controller="pid")
    robot = Robot(sc.robot)
    vec = loop_vectors(sc, robot)
    lib, law, n = robot.lib, vec.law, sc.n
    ctrl = Controller(sc, robot, vectors=vec)
    rows = 5
    f = {**vec.loop_fields(), "n_periods": 100, "substeps": 1, "Ts": sc.Ts, "record_every": 1,
         "dq_limit": 1e3, "q": np.array(sc.q0, float), "dq": np.array(sc.dq0, float),
         "s": ctrl.s.copy(), "rec_t": np.full(rows, -1.0), "rec_q": np.zeros((rows, n)),
         "rec_dq": np.zeros((rows, n)), "rec_tau": np.zeros((rows, n)),
         "rec_s": np.zeros((rows, lib.size(law, "s"))), "rec_y": np.zeros((rows, lib.size(law, "y"))),
         "rec_q_meas": np.zeros((0, n)), "rec_dq_meas": np.zeros((0, n))}
    with pytest.raises(ValueError, match=r"hold rows 0 \.\. 4, this call records 0 \.\. 20"):
        lib.simulate(**f, k0=0, k1=21)
    assert np.all(f["rec_t"] == -1.0)  # nothing written
    assert lib.simulate(**f, k0=0, k1=5) == (0, 5)
    assert lib.simulate(**f, k0=5, k1=10, rec_row0=5) == (0, 10)
    assert np.array_equal(f["rec_t"], np.arange(5, 10) * sc.Ts)  # rows 5..9 at entries 0..4
    with pytest.raises(ValueError, match=r"hold rows 12 \.\. 16, this call records 10 \.\. 14"):
        lib.simulate(**f, k0=10, k1=15, rec_row0=12)
