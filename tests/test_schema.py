"""The JSON Schemas of robot, scenario and study files (nsctrl.schema): the shipped ones are
what the readers give, every shipped file validates, and bad files fail them; taplo.toml
points editors at them."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import jsonschema
import pytest

from nsctrl import schema
from nsctrl.schema.__main__ import main
from nsctrl.spec import reader

REPO = Path(__file__).resolve().parents[1]
SHIPPED = [(kind, name) for kind in schema.KINDS for name in reader.shipped_names(schema.FOLDERS[kind])]


def _doc(kind: str, name: str) -> dict:
    return tomllib.loads((REPO / "nsctrl" / schema.FOLDERS[kind] / f"{name}.toml").read_text())


def _validator(kind: str):
    s = schema.shipped_schema(kind)
    jsonschema.Draft7Validator.check_schema(s)
    return jsonschema.Draft7Validator(s)


@pytest.mark.parametrize("kind", schema.KINDS)
def test_shipped_schema_is_the_generated_one(kind):
    assert schema.schema_path(kind).read_text() == schema.dumps(schema.generate(kind)), (
        f"nsctrl/schema/{kind}.json is stale: run python -m nsctrl.schema")


def test_check_mode_finds_a_stale_schema(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    assert main(["--check", "--out", str(tmp_path)]) == 0
    (tmp_path / "study.json").write_text("{}\n")
    assert main(["--check", "--out", str(tmp_path)]) == 1
    assert "stale" in capsys.readouterr().err


@pytest.mark.parametrize("kind, name", SHIPPED, ids=[f"{k}-{n}" for k, n in SHIPPED])
def test_every_shipped_file_validates(kind, name):
    errors = [e.message for e in _validator(kind).iter_errors(_doc(kind, name))]
    assert errors == []


@pytest.mark.parametrize("kind", schema.KINDS)
def test_every_example_the_schema_is_made_from_validates(kind):
    v = _validator(kind)
    for label, doc in schema.examples(kind):
        assert [e.message for e in v.iter_errors(doc)] == [], label


# (kind, shipped file, change, the path of the offending value in the document)
BAD = {
    "scenario: unknown top-level key": ("scenario", "paper", {"durations": 1.0}, []),
    "scenario: unknown key in [work]": ("scenario", "paper", {"work": {"K_p": [1.0, 1.0]}}, ["work"]),
    "scenario: duration a boolean": ("scenario", "paper", {"duration": True}, ["duration"]),
    "scenario: Ts not a number or an expression": ("scenario", "paper", {"Ts": "fast"}, ["Ts"]),
    "scenario: g_W negative": ("scenario", "paper", {"work": {"g_W": -1.0}}, ["work"]),
    "scenario: a planar x_cmd of 3": ("scenario", "paper", {"work": {"x_cmd": [0.1, 0.2, 0.3]}}, ["work"]),
    "scenario: observer a string": ("scenario", "paper", {"work": {"observer": "yes"}}, ["work"]),
    "scenario: no such velocity": ("scenario", "paper", {"sensing": {"velocity": "ideal"}}, ["sensing"]),
    "scenario: no such preset": ("scenario", "paper", {"robot": {"preset": "ur5"}}, ["robot"]),
    "scenario: preset and file": ("scenario", "paper", {"robot": {"preset": "paper", "file": "a.toml"}},
                                  ["robot"]),
    "scenario: ppr not integers": ("scenario", "paper", {"robot": {"lengths": [1.0, 1.0], "masses": [1.0, 1.0],
                                   "inertias": [0.1, 0.1], "gravity": 0.0,
                                   "actuators": {"ppr": [1000.5, 1000]}}}, ["robot"]),
    "scenario: missing [dob]": ("scenario", "paper", {"dob": None}, []),
    "scenario: unknown controller": ("scenario", "paper", {"controllers": {"lqr": {}}}, ["controllers"]),
    "scenario: rpy not a list": ("scenario", "panda-pose", {"work": {"rpy": 0.5}}, ["work"]),
    "robot: unknown key": ("robot", "paper", {"colour": "red"}, []),
    "robot: lengths a table": ("robot", "paper", {"lengths": {"a": 1.0}}, []),
    "robot: URDF gravity a string": ("robot", "panda", {"gravity": "down"}, []),
    "robot: payload com of 2": ("robot", "panda", {"payload": {"mass": 1.0, "com": [0.0, 0.1]}}, []),
    "study: unknown key": ("study", "stability-map", {"sweep": {}}, []),
    "study: seed negative": ("study", "stability-map", {"seed": -1}, ["seed"]),
    "study: an axis with a bad key": ("study", "stability-map",
                                      {"sweeps": {"a": {"axes": [{"field": "Ts", "value": [1]}]}}},
                                      ["sweeps", "a", "axes", 0]),
    "study: grid num a float": ("study", "stability-map",
                                {"sweeps": {"a": {"axes": [{"field": "Ts", "grid": {
                                    "start": 1.0, "stop": 2.0, "num": 2.5}}]}}},
                                ["sweeps", "a", "axes", 0]),
    "study: controllers not strings": ("study", "stability-map", {"controllers": [1, 2]}, ["controllers"]),
}


def _changed(doc: dict, change: dict) -> dict:
    out = copy.deepcopy(doc)
    for key, value in change.items():
        if value is None:
            out.pop(key)
        elif isinstance(value, dict) and isinstance(out.get(key), dict) and key != "robot":
            out[key] = _changed(out[key], value)
        else:
            out[key] = value
    return out


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_a_bad_file_fails_the_schema_and_the_reader(case, tmp_path):
    """Each bad document is refused by the schema, at the place of the fault, and by the reader."""
    kind, name, change, where = BAD[case]
    doc = _changed(_doc(kind, name), change)
    errors = list(_validator(kind).iter_errors(doc))
    assert errors, case
    assert any(list(e.absolute_path)[: len(where)] == where for e in errors), \
        [(list(e.absolute_path), e.message) for e in errors]
    with pytest.raises(reader.ConfigError):
        schema.read(kind, f"{schema.LABEL}{name}.toml", doc)


def test_taplo_points_each_kind_of_file_at_its_schema():
    config = tomllib.loads((REPO / "taplo.toml").read_text())
    rules = {rule["schema"]["path"]: rule["include"] for rule in config["rule"]}
    for kind in schema.KINDS:
        path = f"./nsctrl/schema/{kind}.json"
        assert (REPO / path).is_file() and path in rules, rules
        matched = {p.resolve() for pattern in rules[path] for p in REPO.glob(pattern)}
        shipped = {(REPO / "nsctrl" / schema.FOLDERS[kind] / f"{n}.toml").resolve()
                   for n in reader.shipped_names(schema.FOLDERS[kind])}
        assert shipped <= matched, (kind, shipped - matched)
