"""Running studies on the local executor: rows equal the single runs, the same table
bit for bit with any number of workers, outcomes, checks, resume after SIGINT (no run
lost, none twice), a killed worker, figures. Short runs (0.05-1 s of the paper
scenario); no timing is asserted."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from nsctrl.analysis import analyse_scenario
from nsctrl.metrics import compute_metrics
from nsctrl.spec.reader import flatten
from nsctrl.simulation import SimulationError, simulate
from nsctrl.study import run
from nsctrl.study.plan import prepare
from nsctrl.study.spec import load_study, study_from_text

REPO = Path(__file__).resolve().parent.parent

SMALL = """
scenario = "paper"
controllers = ["pid", "nso"]
task_periods = 1500

[set]
duration = 0.1
record_every = 5

[sweeps.gains]
axes = [
  { fields = ["controllers.pid.K_P[0]", "controllers.pid.K_P[3]"], values = [500.0, 1000.0] },
  { field = "dob.g_dis", values = [300.0, 1000.0] },
]

[sweeps.mc]
draws = 3
axes = [{ field = "work.K_D[0]", uniform = { low = 40.0, high = 80.0 } }]
"""


def write(tmp_path: Path, text: str, name: str = "small.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def assert_same_files(a: Path, b: Path) -> None:
    for name in ("results.parquet", "results.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_rows_are_the_single_runs_and_bitwise_equal_for_any_worker_count(tmp_path):
    path = write(tmp_path, SMALL)
    one = run(path, out=tmp_path / "one", workers=1)
    two = run(path, out=tmp_path / "two", workers=2)
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert_same_files(tmp_path / "one", tmp_path / "two")
    assert len(one) == 14 and one["run"].tolist() == list(range(14))
    assert one["controller"].tolist()[:4] == ["pid", "nso", "pid", "nso"]
    assert (one["outcome"] == "diverged").sum() == 4  # g_dis = 1000 rad/s at Ts = 0.1 ms
    # each row is the run as nsctrl.simulate and compute_metrics give it
    prepared = prepare(load_study(path))
    for i in (0, 3, 9):
        sc = prepared.scenarios[i]
        row = one.iloc[i]
        try:
            metrics = flatten(compute_metrics(simulate(sc, progress=False)))
        except SimulationError as exc:
            assert row["outcome"] == "diverged" and row["reason"] == str(exc)
            assert row["t_end_s"] == exc.result.t[-1] and math.isnan(row["final_work_error_m"])
            continue
        for key, value in metrics.items():
            if key != "controller":
                assert row[key] == (math.nan if value is None else value) or (
                    value is None and math.isnan(row[key])), key
    parquet = pd.read_parquet(tmp_path / "one" / "results.parquet")
    pd.testing.assert_frame_equal(parquet, one, check_exact=True)
    csv = pd.read_csv(tmp_path / "one" / "results.csv")
    assert list(csv.columns) == list(one.columns)
    np.testing.assert_array_equal(csv["final_work_error_m"].to_numpy(), one["final_work_error_m"].to_numpy(float))
    summary = json.loads((tmp_path / "two" / "study.json").read_text())
    assert summary["runs"] == 14 and summary["this_session"]["runs"] == 14
    assert summary["executor"] == {"kind": "local", "workers": 2, "restarts": 0}
    assert summary["versions"]["pandas"] and summary["study_file"] == path.read_text()
    assert not (tmp_path / "two" / "parts").exists()
    assert "wall" not in " ".join(one.columns) and "time_s" not in " ".join(c for c in one.columns
                                                                            if not c.startswith(("settling", "reach")))


def test_python_api_without_out_leaves_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    table = run(write(tmp_path, SMALL), workers=2)
    assert len(table) == 14 and table.attrs["study"]["this_session"]["runs"] == 14
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def test_outcomes_settled_converging_stopped(tmp_path):
    path = write(tmp_path, """
        scenario = "paper"
        [set]
        duration = 0.3
        singularity = { action = "stop", cond_max = 200.0 }
        [sweeps.a]
        axes = [{ fields = ["work.x_cmd[0]", "work.x_cmd[1]"], values = [0.5, 0.62] },
                { field = "duration", values = [0.3, 6.0] }]
    """)
    t = run(path, workers=2)
    assert t["outcome"].tolist() == ["converging", "settled", "stopped", "stopped"]
    assert t["rule"].tolist() == ["envelope", "band", "simulator", "simulator"]
    assert t["reason"][0].startswith("outside the band: ") and "envelope ratio" in t["reason"][0]
    assert t["reason"][1].startswith("every signal in its band over the last window")
    assert "near-singular configuration" in t["reason"][2]
    assert t["outcome.envelope_ratio"][0] <= 0.9 and t["outcome.band_ratio"][1] <= 1.0
    assert t[["outcome.envelope_ratio", "outcome.torque_ratio"]].iloc[2:].isna().all().all()


def test_check_columns_are_nsctrl_analysis_for_the_same_gains(tmp_path):
    path = write(tmp_path, """
        scenario = "paper"
        [set]
        duration = 0.2
        [check]
        region = "run"
        configurations = 50
        [sweeps.a]
        axes = [{ fields = ["controllers.pid.K_I[0]", "controllers.pid.K_I[3]"], values = [2500.0, 1.0e6] }]
    """)
    t = run(path, workers=1)
    prepared = prepare(load_study(path))
    for i in range(2):
        sc = prepared.scenarios[i]
        from nsctrl.analysis import region_from_result

        a = analyse_scenario(sc, region_from_result(simulate(sc, progress=False), 50), controller="pid")
        row = t.iloc[i]
        assert row["check.assumption1"] == a.assumptions["1"].holds is False
        assert row["check.assumption3"] == a.assumptions["3"].holds
        assert row["check.alpha_min"] == a.alpha.lo and row["check.alpha_max_torque"] == a.alpha.hi_torque
        assert row["check.dob_observer_limit_rad_s"] == a.dob.max_stable_g_dis
        assert row["check.dob_loop_limit_rad_s"] == a.dob_loop_limit
        assert row["check.dob_loop_ratio"] == (300.0 / a.dob_loop_limit if a.dob_loop_limit else math.inf)
    assert t["check.assumption3"].tolist() == [True, False]  # 8 K_I/(7 K_P) = 1143 > alpha_max
    assert t["check.dob_loop_limit_rad_s"].tolist()[1] == 0.0  # K_I = 1e6: unstable at any g_dis


def cli(*args, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "nsctrl.study", *map(str, args)], cwd=kw.pop("cwd"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def parts_rows(out: Path) -> list[int]:
    return sorted(i for p in (out / "parts").glob("runs-*.parquet")
                  for i in pd.read_parquet(p, columns=["run"])["run"])


def wait_for_parts(out: Path, proc: subprocess.Popen, count: int = 1, limit: float = 120.0) -> None:
    start = time.monotonic()
    while len(list((out / "parts").glob("runs-*.parquet"))) < count:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < limit, "no part appeared"
        time.sleep(0.01)


# LONG_RUNS runs of 1 s (10000 periods), one a task, so one part each: a SIGINT or a killed
# worker lands while most tasks are still to run (the tests act when the first part appears).
# A task costs mostly the parent's handling of it (about 40 ms of its CPU here), not the
# run: these tests pay for the number of tasks, and resuming and replacing a worker need
# many tasks left at that moment, not 160 of them
LONG_RUNS = 80
LONG = """
scenario = "paper"
task_periods = 10000
[set]
duration = 1.0
[sweeps.a]
axes = [{ field = "dob.g_dis", grid = { start = 100.0, stop = 500.0, num = %d } }]
""" % LONG_RUNS


@pytest.fixture(scope="module")
def long_fresh(tmp_path_factory) -> tuple[pd.DataFrame, Path]:
    """LONG run once, uninterrupted, on 2 workers: the table (and its folder) that the
    interrupted-and-resumed and the killed-worker runs must equal bit for bit (the table does
    not depend on the number of workers:
    test_rows_are_the_single_runs_and_bitwise_equal_for_any_worker_count)."""
    root = tmp_path_factory.mktemp("long-fresh")
    path = write(root, LONG, "long.toml")
    return run(path, out=root / "fresh", workers=2), root / "fresh"


def test_resume_after_sigint_loses_no_run_and_runs_none_twice(tmp_path, long_fresh):
    path = write(tmp_path, LONG, "long.toml")
    out = tmp_path / "out"
    proc = cli(path, "--out", out, "--no-plots", "--workers", 2, cwd=tmp_path)
    wait_for_parts(out, proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    kept = parts_rows(out)
    assert 0 < len(kept) < LONG_RUNS and len(set(kept)) == len(kept)
    last = err.strip().splitlines()[-1]
    assert last == (f"python -m nsctrl.study: interrupted: {len(kept)} finished runs are kept in {out}/parts; "
                    "--resume runs only the others"), last
    assert not (out / "results.parquet").exists() and not list(out.rglob("*.tmp"))
    # without --resume the unfinished study is not thrown away
    again = cli(path, "--out", out, "--no-plots", "--quiet", cwd=tmp_path)
    assert again.wait(timeout=120) == 2 and parts_rows(out) == kept
    resumed = cli(path, "--out", out, "--no-plots", "--quiet", "--resume", cwd=tmp_path)
    stdout, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    summary = json.loads((out / "study.json").read_text())
    assert summary["this_session"] == {"runs": LONG_RUNS - len(kept), "already_done": len(kept),
                                       "tasks": summary["this_session"]["tasks"]}
    table = pd.read_parquet(out / "results.parquet")
    assert table["run"].tolist() == list(range(LONG_RUNS))
    fresh, fresh_out = long_fresh
    pd.testing.assert_frame_equal(table, fresh, check_exact=True)
    assert_same_files(out, fresh_out)
    # resuming a finished study runs nothing
    done = cli(path, "--out", out, "--no-plots", "--quiet", "--resume", cwd=tmp_path)
    stdout, err = done.communicate(timeout=120)
    assert done.returncode == 0 and "nothing to resume" in stdout, err


# The Ctrl-C that hung a study in CI, on purpose: inside the pool's wait() (tests/pool_race.py),
# once the first part is written.
STUDY = """
import sys
from pathlib import Path
from nsctrl.study.cli import main

out = Path(sys.argv[2])

def ready():
    return any((out / "parts").glob("runs-*.parquet"))

sys.exit(main([sys.argv[1], "--out", str(out), "--no-plots", "--quiet", "--workers", "2"]))
"""


def test_a_sigint_inside_the_pools_wait_ends_the_study(tmp_path):
    from pool_race import run_interrupted

    path = write(tmp_path, LONG, "long.toml")
    out = tmp_path / "out"
    code, err = run_interrupted(STUDY, path, out, cwd=tmp_path, what="the study")
    assert code == 130, err
    kept = parts_rows(out)
    assert 0 < len(kept) < LONG_RUNS and err.strip().splitlines()[-1] == (
        f"python -m nsctrl.study: interrupted: {len(kept)} finished runs are kept in {out}/parts; "
        "--resume runs only the others")
    kept = parts_rows(out)
    assert 0 < len(kept) < LONG_RUNS and len(set(kept)) == len(kept)
    assert err.strip().splitlines()[-1] == (
        f"python -m nsctrl.study: interrupted: {len(kept)} finished runs are kept in {out}/parts; "
        "--resume runs only the others")


def test_parts_of_another_study_are_refused(tmp_path):
    path = write(tmp_path, LONG, "long.toml")
    out = tmp_path / "out"
    (out / "parts").mkdir(parents=True)
    (out / "parts" / "manifest.json").write_text(json.dumps({"fingerprint": "0" * 64}))
    with pytest.raises(ValueError, match="not of this study"):
        run(path, out=out, resume=True)
    assert sorted(p.name for p in (out / "parts").iterdir()) == ["manifest.json"]


def test_a_killed_local_worker_is_replaced_and_the_study_completes(tmp_path, long_fresh):
    import psutil

    path = write(tmp_path, LONG, "long.toml")
    out = tmp_path / "out"
    proc = cli(path, "--out", out, "--no-plots", "--quiet", "--workers", 2, cwd=tmp_path)
    wait_for_parts(out, proc)
    workers = psutil.Process(proc.pid).children()
    assert workers, "no pool workers"
    os.kill(workers[0].pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    summary = json.loads((out / "study.json").read_text())
    assert summary["executor"]["restarts"] == 1 and summary["this_session"]["runs"] == LONG_RUNS
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), long_fresh[0],
                                  check_exact=True)


def test_shipped_stability_map_small_with_figures(tmp_path):
    """The shipped study with coarser grids and 0.5 s runs: its figures are written."""
    text = (REPO / "nsctrl" / "studies" / "stability-map.toml").read_text()
    text = text.replace("duration = 10.0", "duration = 0.5").replace("num = 17", "num = 3") \
               .replace("num = 21", "num = 3").replace("num = 13", "num = 2")
    study = study_from_text(text, "stability-map.toml", str(REPO / "nsctrl" / "scenarios"))
    table = run(study, out=tmp_path, workers=2, plots=True)
    assert len(table) == 9 + 6
    assert table["check.proposition1"].tolist() == [False] * 15  # Assumption 1 fails: K_P[1] = 0
    for name in ("gains-map.png", "observer-map.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert json.loads((tmp_path / "study.json").read_text())["figures"] == ["gains-map.png", "observer-map.png"]


def test_plot_functions_take_an_axis_and_return_it():
    from matplotlib.figure import Figure

    from nsctrl.study import figures

    table = pd.DataFrame({"a": [1.0, 2.0, 1.0, 2.0], "b": [10.0, 10.0, 100.0, 100.0],
                          "outcome": ["settled", "diverged", "unstable", "stopped"],
                          "final_joint_error_rad.q1": [1e-3, np.nan, 1e-1, np.nan]})
    ax = Figure().subplots()
    assert figures.plot_outcome_map(ax, table, "a", "b") is ax
    assert figures.plot_metric_map(ax, table, "a", "b", "final_joint_error_rad")[0] is ax
    assert figures.plot_conditions(ax, table, "a", "b") == (ax, [])
    edge_ax, edge = figures.plot_edge(ax, table, "a", "b")
    assert edge_ax is ax and edge[0].get_label().startswith("simulated edge: settled or converging")
    with pytest.raises(ValueError, match="one run per cell"):
        figures.grid(pd.concat([table, table]), "a", "b")
    mc = pd.DataFrame({"sweep": ["n", "n", "m", "m", "m", "m"], "controller": ["pid", "nso"] * 3,
                       "outcome": ["settled", "settled", "converging", "diverged", "settled", "settled"],
                       "reason": ["", "", "outside the band: x, q1; x at 3 x its band, envelope ratio 0.5",
                                  "diverged", "", ""],
                       "e_m": [1e-6, 2e-6, 1e-3, np.nan, 1e-4, 3e-5],
                       "g_rad.q1": [1e-3, 1e-3, 2e-3, np.nan, 1e-4, 1e-2], "g_rad.q4": [2e-3, 0, 1e-3, np.nan, 1e-2, 1e-4]})
    ax = Figure().subplots()
    assert figures.plot_outcome_shares(ax, mc) is ax
    assert [t.get_text() for t in ax.get_yticklabels()] == ["n: pid", "n: nso", "m: pid", "m: nso"]
    assert any("outside: q1 1, x 1" in t.get_text() for t in ax.texts)
    ax = Figure().subplots()
    assert figures.plot_distributions(ax, mc, "e_m") is ax and ax.get_yscale() == "log"
    assert ax.texts[0].get_text() == "no value (diverged or stopped): m, nso: 1 of 2 runs"
    assert figures.metric_values(mc, "g_rad").tolist()[:3] == [2e-3, 1e-3, 2e-3]
    ax = Figure().subplots()
    assert figures.plot_distributions(ax, mc, "g_rad", sweeps=["m"], log=False) is ax
    assert ax.get_yscale() == "linear" and [t.get_text() for t in ax.get_xticklabels()] == ["m"]
    with pytest.raises(ValueError, match="no metric 'x_m'"):
        figures.plot_distributions(ax, mc, "x_m")


def test_a_urdf_arm_study_keeps_its_text_and_flag_metrics(tmp_path):
    """The Panda's metrics include joint names (closest_limit_joint, limit_side.*) and a flag
    (left_limits): string and boolean columns, the same in every part, also next to a run
    that ends early (no metrics; g_dis far beyond its limit) in its own task."""
    path = write(tmp_path, """
        scenario = "panda-pose"
        controllers = ["nso"]
        task_periods = 2000
        [set]
        duration = 0.2
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [30000.0, 300.0, 250.0] }]
    """)
    one = run(path, out=tmp_path / "one", workers=1)
    two = run(path, out=tmp_path / "two", workers=2)
    pd.testing.assert_frame_equal(one, two, check_exact=True)
    assert_same_files(tmp_path / "one", tmp_path / "two")
    assert one["outcome"].iloc[0] in ("diverged", "stopped") and one["outcome"].iloc[1] == "converging"
    assert str(one["closest_limit_joint"].dtype) == "string" and str(one["left_limits"].dtype) == "boolean"
    assert str(one["limit_side.panda_joint4"].dtype) == "string"
    assert one["closest_limit_joint"].isna().tolist() == [True, False, False]
    assert one["limit_side.panda_joint4"].iloc[1] in ("lower", "upper") and not one["left_limits"].iloc[1]
    assert str(one["final_work_error_m"].dtype) == "float64"
