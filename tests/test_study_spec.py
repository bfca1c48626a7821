"""Study files, field paths and the run order (nsctrl.study.spec, .fields, .design, .plan),
and the CLI's answer to bad input: one line naming the file, the field and the value,
exit 2, nothing written."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from nsctrl.spec import ConfigError, load_scenario
from nsctrl.study import fields
from nsctrl.study.cli import main
from nsctrl.study.design import Design
from nsctrl.study.plan import prepare
from nsctrl.study.spec import load_study, study_from_text, study_names

HEAD = 'scenario = "paper"\n'
SHORT = "\n[set]\nduration = 0.05\n"  # after the body, whose top-level keys come first


def text(body: str, short: bool = True) -> str:
    return HEAD + textwrap.dedent(body) + (SHORT if short else "")


def study(body: str, tmp_path=None, short: bool = True):
    return study_from_text(text(body, short), "s.toml", str(tmp_path or "."))


# --------------------------------------------------------------------------
# field paths
# --------------------------------------------------------------------------


def test_paths_parse_get_and_assign_without_touching_the_original():
    assert fields.parse("controllers.pid.K_P[0]") == ("controllers", "pid", "K_P", 0)
    for bad in ("", "a..b", "a[x]", "a.[0]", "a b", "[0]", 3):
        with pytest.raises(ValueError):
            fields.parse(bad)
    doc = {"dob": {"g_dis": 300.0}, "work": {"K_P": [1.0, 2.0]}}
    before = copy.deepcopy(doc)
    new = fields.assigned(doc, [("work.K_P[1]", 5.0), ("dob.g_dis", 100.0), ("sensing.quantize", True)])
    assert doc == before
    assert new == {"dob": {"g_dis": 100.0}, "work": {"K_P": [1.0, 5.0]}, "sensing": {"quantize": True}}
    assert fields.get(new, "work.K_P[1]") == 5.0 and fields.get(new, "work.K_P[2]") is None
    with pytest.raises(ValueError, match="out of range"):
        fields.assigned(doc, [("work.K_P[2]", 1.0)])
    with pytest.raises(ValueError, match="no list null.q_cmd"):
        fields.assigned(doc, [("null.q_cmd[0]", 1.0)])
    with pytest.raises(ValueError, match="not a table"):
        fields.assigned(doc, [("dob.g_dis.x", 1.0)])
    assert fields.overlaps("work.K_P", "work.K_P[0]") and not fields.overlaps("work.K_P", "work.K_D")
    assert fields.column_names("work.K_P", [1.0, 2.0]) == [("work.K_P[0]", 1.0), ("work.K_P[1]", 2.0)]


# --------------------------------------------------------------------------
# axes, product, run order
# --------------------------------------------------------------------------


def test_product_and_run_order_first_axis_slowest_controllers_fastest():
    s = study("""
        controllers = ["pid", "nso"]
        [sweeps.a]
        axes = [{ fields = ["work.K_P[0]", "work.K_P[1]"], values = [100, 200] },
                { field = "dob.g_dis", grid = { start = 100.0, stop = 300.0, num = 3 } }]
        [sweeps.b]
        axes = [{ field = "null.q_cmd[0]", values = ["pi/8", 0.5] }]
    """, short=False)
    d = Design(s, ("pid", "nso"), load_doc())
    assert d.total == 2 * 3 * 2 + 2 * 2
    runs = [d.run(i) for i in range(d.total)]
    assert [(r.params["work.K_P[0]"], r.params["dob.g_dis"], r.controller) for r in runs[:6]] == [
        (100, 100.0, "pid"), (100, 100.0, "nso"), (100, 200.0, "pid"), (100, 200.0, "nso"),
        (100, 300.0, "pid"), (100, 300.0, "nso")]
    assert runs[6].params["work.K_P[1]"] == 200 and runs[11].params["dob.g_dis"] == 300.0
    assert [r.sweep for r in runs] == ["a"] * 12 + ["b"] * 4
    # sweep b's rows show the base value of sweep a's fields, and pi expressions are floats
    assert runs[12].params["dob.g_dis"] == 300.0 and runs[12].params["work.K_P[0]"] == 400.0
    assert runs[12].params["null.q_cmd[0]"] == math.pi / 8 and runs[14].params["null.q_cmd[0]"] == 0.5
    assert d.kinds == {"work.K_P[0]": "float", "work.K_P[1]": "float", "dob.g_dis": "float",
                       "null.q_cmd[0]": "float"}
    assert list(d.sweep_runs("b")) == list(range(12, 16))
    with pytest.raises(IndexError):
        d.run(d.total)


def test_log_grid_ends_exact_and_integer_axes_stay_integers():
    s = study("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", grid = { start = 10.0, stop = 1000.0, num = 3, scale = "log" } },
                { field = "substeps", values = [1, 2] }]
    """)
    d = Design(s, ("pid",), load_doc())
    assert [d.run(i).params["dob.g_dis"] for i in (0, 2, 4)] == [10.0, pytest.approx(100.0, rel=1e-12), 1000.0]
    assert d.kinds["substeps"] == "int" and d.run(1).params["substeps"] == 2


def test_monte_carlo_draws_are_seeded_and_drawn_together():
    body = """
        seed = {seed}
        [sweeps.mc]
        draws = 50
        axes = [{{ field = "work.K_D[0]", uniform = {{ low = 40.0, high = 80.0 }} }},
                {{ field = "substeps", values = [1, 2] }},
                {{ field = "dob.g_dis", normal = {{ mean = 300.0, std = 10.0 }} }}]
    """
    a = Design(study(body.format(seed=7), short=False), ("pid",), load_doc())
    b = Design(study(body.format(seed=7), short=False), ("pid",), load_doc())
    c = Design(study(body.format(seed=8), short=False), ("pid",), load_doc())
    assert a.total == 100
    draws = [(a.run(i).params["work.K_D[0]"], a.run(i).params["dob.g_dis"]) for i in range(0, 100, 2)]
    assert draws == [(b.run(i).params["work.K_D[0]"], b.run(i).params["dob.g_dis"]) for i in range(0, 100, 2)]
    assert draws != [(c.run(i).params["work.K_D[0]"], c.run(i).params["dob.g_dis"]) for i in range(0, 100, 2)]
    # the random block is one factor: consecutive runs share a draw and differ in substeps
    assert a.run(0).params["work.K_D[0]"] == a.run(1).params["work.K_D[0]"]
    assert (a.run(0).params["substeps"], a.run(1).params["substeps"]) == (1, 2)
    kd = np.array([d[0] for d in draws])
    assert np.all((kd >= 40.0) & (kd < 80.0))
    g = np.array([d[1] for d in draws])
    assert abs(g.mean() - 300.0) < 5.0 and 5.0 < g.std() < 15.0  # 50 draws: wide, seeded bounds


def test_integer_draws_seed_each_run_both_ends_included(tmp_path):
    """``integers = { low, high }``: seeded integer draws (a noise seed per run), an Int64
    column, the same draw for every controller of a point, accepted by the scenario."""
    body = """
        controllers = ["pid", "nso"]
        seed = 3
        [set.noise]
        q_std = 1e-5
        [sweeps.mc]
        draws = 40
        axes = [{ field = "noise.seed", integers = { low = 0, high = 3 } },
                { field = "work.K_D[0]", uniform = { low = 40.0, high = 80.0 } }]
    """
    p = prepare(study(body, tmp_path))
    seeds = [p.design.run(i).params["noise.seed"] for i in range(80)]
    assert all(type(v) is int for v in seeds) and set(seeds) == {0, 1, 2, 3}  # 40 draws of 4
    assert seeds[0::2] == seeds[1::2]  # pid and nso of a point share the draw
    assert p.design.kinds["noise.seed"] == "int"
    assert [sc.noise.seed for sc in p.scenarios] == seeds
    again = Design(study(body, tmp_path), ("pid", "nso"), load_doc())
    assert [again.run(i).params["noise.seed"] for i in range(80)] == seeds
    wide = study(body.replace("high = 3", "high = 9223372036854775807"), tmp_path)
    big = Design(wide, ("pid",), load_doc())
    assert all(0 <= big.run(i).params["noise.seed"] < 2**63 for i in range(40))
    for bad, field, value in (("high = 3", "high = 0", "0"), ("high = 3", "high = 3.5", "3.5")):
        with pytest.raises(ConfigError) as e:
            study(body.replace(bad, field), tmp_path)
        assert e.value.field == "sweeps.mc.axes[0].integers.high" and repr(e.value.value) == value


def load_doc() -> dict:
    import tomllib
    from importlib import resources

    return tomllib.loads((resources.files("nsctrl") / "scenarios" / "paper.toml").read_text())


def test_every_run_is_validated_and_the_fingerprint_follows_the_values(tmp_path):
    body = """
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [200.0, 300.0] }]
    """
    p = prepare(study(body, tmp_path))
    assert p.design.total == 2 and p.periods.tolist() == [500, 500]
    assert p.robots == (load_scenario("paper").robot,)
    assert prepare(study(body, tmp_path)).fingerprint == p.fingerprint
    assert prepare(study(body.replace("300.0", "301.0"), tmp_path)).fingerprint != p.fingerprint
    sc = p.base.scenario(p.design.run(1))
    assert sc.dob.g_dis == 300.0 and sc.duration == 0.05 and sc.robot == load_scenario("paper").robot


def test_robot_fields_are_axes_when_the_preset_is_the_same_robot(tmp_path):
    p = prepare(study("""
        [sweeps.a]
        axes = [{ field = "robot.masses[3]", values = [0.4, 0.8] }]
    """, tmp_path))
    assert p.base.scenario(p.design.run(1)).robot.masses == (2.7, 2.0, 1.0, 0.8)


def test_shipped_study_loads_and_every_run_validates():
    assert "stability-map" in study_names()
    s = load_study("stability-map")
    assert [sw.name for sw in s.sweeps] == ["gains", "observer"] and s.check.region == "base"
    p = prepare(s)
    assert p.design.total == 17 * 21 + 13 * 17
    assert p.base.region is not None and p.base.region.shape == (200, 4)


# --------------------------------------------------------------------------
# bad study files: one line, exit 2, nothing written
# --------------------------------------------------------------------------

BAD = {
    "unknown field": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [100.0], colour = "red" }]
    """, "sweeps.a.axes[0].colour", "'red'"),
    "unknown top-level key": ("""
        sweeps_ = 1
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [100.0] }]
    """, "sweeps_", "1"),
    "empty axis": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [] }]
    """, "sweeps.a.axes[0].values", "[]"),
    "empty grid": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", grid = { start = 1.0, stop = 2.0, num = 0 } }]
    """, "sweeps.a.axes[0].grid.num", "0"),
    "unknown controller": ("""
        controllers = ["pid", "pdi"]
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [100.0] }]
    """, "controllers[1]", "'pdi'"),
    "a value the scenario rejects": ("""
        [sweeps.a]
        axes = [{ field = "controllers.pid.K_I[0]", values = [10.0, -5.0] }]
    """, "controllers.pid.K_I[0]", "-5.0"),
    "an unknown scenario field": ("""
        [sweeps.a]
        axes = [{ field = "dob.gdis", values = [100.0] }]
    """, "dob.gdis", "100.0"),
    "an unreachable command": ("""
        [sweeps.a]
        axes = [{ field = "work.x_cmd[0]", values = [0.5, 3.0] }]
    """, "work.x_cmd", "(3.0, 0.5)"),
    "a field with no place in the scenario": ("""
        [sweeps.a]
        axes = [{ field = "null.q_cmd[9]", values = [0.1] }]
    """, "sweeps.a.axes[0]", "'null.q_cmd[9]'"),
    "a bad [set]": ("""
        [set.dob]
        g_dis = -1.0
        [sweeps.a]
        axes = [{ field = "work.K_P[0]", values = [100.0] }]
    """, "dob.g_dis", "-1.0"),
    "a random axis without draws": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", uniform = { low = 100.0, high = 200.0 } }]
    """, "sweeps.a.draws", "<missing>"),
    "a field set twice": ("""
        [sweeps.a]
        axes = [{ field = "work.K_P", values = [[1.0, 1.0]] }, { field = "work.K_P[0]", values = [2.0] }]
    """, "sweeps.a.axes[1]", "'work.K_P[0]'"),
    "a map of one axis": ("""
        [sweeps.a]
        axes = [{ fields = ["work.K_P[0]", "work.K_P[1]"], values = [100.0, 200.0] }, { field = "dob.g_dis", values = [200.0] }]
        [[figures]]
        sweep = "a"
        x = "work.K_P[0]"
        y = "work.K_P[1]"
    """, "figures[0].y", "'work.K_P[1]'"),
    "a figure of no such kind": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [200.0] }]
        [[figures]]
        kind = "violin"
    """, "figures[0].kind", "'violin'"),
    "distributions without metrics": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [200.0] }]
        [[figures]]
        kind = "distributions"
    """, "figures[0].metrics", "<missing>"),
    "a map's key in an outcomes figure": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [200.0] }]
        [[figures]]
        kind = "outcomes"
        x = "dob.g_dis"
    """, "figures[0].x", "'dob.g_dis'"),
    "a figure naming no such sweep": ("""
        [sweeps.a]
        axes = [{ field = "dob.g_dis", values = [200.0] }]
        [[figures]]
        kind = "distributions"
        sweeps = ["a", "b"]
        metrics = ["final_work_error_m"]
    """, "figures[0].sweeps[1]", "'b'"),
    "not TOML": ("""
        [sweeps.a
    """, "<file>", "'s.toml'"),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_study_file_one_line_exit_2_nothing_written(case, tmp_path, capsys, monkeypatch):
    body, field, value = BAD[case]
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(text(body))
    out = tmp_path / "out"
    assert main(["s.toml", "--out", str(out), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"python -m nsctrl.study: error: s.toml: {field} = {value}: "), lines[0]
    assert not out.exists()


def test_bad_executor_choices_and_unknown_study(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(text('[sweeps.a]\naxes = [{ field = "dob.g_dis", values = [100.0] }]\n'))
    out = tmp_path / "out"
    for argv in ([str(tmp_path / "s.toml"), "--workers", "0"],
                 [str(tmp_path / "s.toml"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
                 [str(tmp_path / "s.toml"), "--no-such-option"],
                 ["no-such-study"]):
        assert main([*argv, "--out", str(out), "--quiet"]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and err[0].startswith("python -m nsctrl.study: error: "), err
    assert not out.exists()


def test_unreachable_scheduler_is_a_value_error():
    import socket

    from nsctrl.study.executors import DaskExecutor

    with socket.socket() as s:  # a free port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ValueError, match=f"cannot reach the Dask scheduler tcp://127.0.0.1:{port}"):
        DaskExecutor(f"tcp://127.0.0.1:{port}", timeout=1.0)  # the CLI: exit 2, before any file


def test_module_entry_point_and_help_lists_the_shipped_studies():
    r = subprocess.run([sys.executable, "-m", "nsctrl.study", "--help"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "stability-map" in r.stdout and "--resume" in r.stdout


def test_config_errors_are_value_errors():
    with pytest.raises(ConfigError):
        study("[sweeps]\n")


def test_docs_study_example_is_a_valid_study():
    from pathlib import Path

    page = (Path(__file__).resolve().parent.parent / "docs" / "study-results.md").read_text()
    block = page.split("```toml\n", 1)[1].split("```", 1)[0]
    p = prepare(study_from_text(block, "docs/study-results.md"))
    assert p.design.total == (9 * 3 + 200) * 2
    assert all(0.3 <= sc.robot.masses[3] < 0.6 for sc in p.scenarios[-400:])
