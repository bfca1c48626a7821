"""Bad trajectory input (issue 16): one line naming the file, the field (and the waypoint or
row), exit 2, nothing written; the shipped circle files are what their generator gives."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import pytest

from nsctrl.sim import main
from nsctrl.trajectory.circle import circle_csv

PAPER = tomllib.loads((files("nsctrl") / "scenarios" / "paper.toml").read_text())


def _toml(value) -> str:
    if isinstance(value, dict):
        raise TypeError
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def write_scenario(path, work_extra: str = "", null_extra: str = "", null=True) -> None:
    """paper.toml with extra lines in [work] and [null] (written out as TOML)."""
    d = PAPER
    lines = [f"{k} = {_toml(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for table, body in d.items():
        if not isinstance(body, dict) or table in ("work", "null", "controllers"):
            continue
        lines += [f"[{table}]"] + [f"{k} = {_toml(v)}" for k, v in body.items()]
    lines += ["[work]"] + [f"{k} = {_toml(v)}" for k, v in d["work"].items()] + [work_extra]
    if null:
        lines += ["[null]"] + [f"{k} = {_toml(v)}" for k, v in d["null"].items()] + [null_extra]
    else:
        lines += [null_extra]
    for name, g in d["controllers"].items():
        lines += [f"[controllers.{name}]"] + [f"{k} = {_toml(v)}" for k, v in g.items()]
    path.write_text("\n".join(lines) + "\n")


WP = "[[work.waypoints]]\nt = {t}\nposition = {p}\n"
CASES = [
    # (work lines, null lines, csv text, the field named, what the message says)
    (WP.format(t=0.0, p=[0.5, 0.5]) + WP.format(t=0.0, p=[0.5, 0.4]), "", None,
     "work.waypoints[1].t", "strictly increasing"),
    (WP.format(t=0.0, p=[0.5, 0.5]), "", None, "work.waypoints", "at least two"),
    (WP.format(t=0.0, p=[0.5, 0.5]) + WP.format(t=1.0, p=[3.0, 0.5]), "", None,
     "work.waypoints[1].position", "reachable annulus"),
    ("", "relative = true\n[[null.waypoints]]\nt = 0.0\nq = [0.0, 0.0, 0.0, 0.0]\n"
     "[[null.waypoints]]\nt = 1.0\nq = [0.1, 0.0, 0.0, 0.1]\n", None, "null.q_cmd", "not with null.waypoints"),
    ('trajectory = "c.csv"', "", "t,x,y\n0,0.5,0.5\n0.1,nan,0.5\n", "x (row 3)", "finite"),
    ('trajectory = "c.csv"', "", "t,x,y\n0,0.5,0.5\n0.1,0.5\n", "row 3", "expected 3 columns"),
    ('trajectory = "c.csv"', "", "t,x\n0,0.5\n0.1,0.5\n", "<header>", "expected the columns"),
    ("[work.motion_limits]\nvelocity = 0.5\nacceleration = 0.0\njerk = 10.0", "", None,
     "work.motion_limits.acceleration[0]", "must be > 0"),
]


@pytest.mark.parametrize("work,null,csv,field,problem", CASES)
def test_bad_trajectory_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, work, null, csv,
                                                                   field, problem):
    sc = tmp_path / "s.toml"
    write_scenario(sc, work, null)
    if csv is not None:
        (tmp_path / "c.csv").write_text(csv)
    out = tmp_path / "out"
    code = main([str(sc), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1, err
    assert field in err[0] and problem in err[0], err[0]
    assert ("c.csv" if csv is not None and field != "work.motion_limits" else "s.toml") in err[0]
    assert not out.exists()


def test_a_null_waypoint_outside_the_joint_limits_is_named(tmp_path, capsys):
    import json

    spec = json.dumps  # noqa: F841  (the panda scenario, joint 4's upper limit is -0.0698 rad)
    d = tomllib.loads((files("nsctrl") / "scenarios" / "panda-circle.toml").read_text())
    text = (files("nsctrl") / "scenarios" / "panda-circle.toml").read_text()
    text = text.replace('trajectory = "panda-circle.csv"', f'trajectory = "{files("nsctrl") / "scenarios" / "panda-circle.csv"}"')
    text = text.replace("[null]                 # joint 3 held at its start: q_cmd = q(0), no blend",
                        "[null]\n[[null.waypoints]]\nt = 0.0\nq = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]\n"
                        "[[null.waypoints]]\nt = 1.0\nq = [0.0, -0.785, 0.0, 0.5, 0.0, 1.571, 0.785]")
    assert d["name"] == "panda-circle"
    sc = tmp_path / "p.toml"
    sc.write_text(text)
    out = tmp_path / "out"
    code = main([str(sc), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert "p.toml" in err[0] and "null.waypoints[1].q[3]" in err[0] and "position limits" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("name,args", [
    ("panda-circle", (0.5, 0.25, 3, 4.0, 0.1, (0, 0, -0.1), (0, 0, 1), (0, 1, 0), 0.01, 20.5, True)),
    ("paper-circle", (2.0, 0.5, 3, 2.0, 0.05, (0.5, 0.5), (1, 0), (0, 1), 0.01, 12.0)),
])
def test_shipped_circle_files_are_their_generators_output(name, args):
    text = (files("nsctrl") / "scenarios" / f"{name}.csv").read_text()
    body = "".join(line + "\n" for line in text.splitlines() if not line.startswith("#"))
    assert body == circle_csv(*args)
