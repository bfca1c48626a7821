"""JSON Schemas of nsctrl's robot, scenario and study files, derived from their readers.

The schema is not written by hand beside the readers: :func:`generate` reads example
files with the readers of :mod:`nsctrl.spec` and :mod:`nsctrl.study.spec` while a
recorder (:data:`nsctrl.spec.reader.RECORDERS`) notes every table they open (the keys
it allows) and every value they ask of it (the reading function: number, integer,
string and its choices, list and its length, a sub-table; and whether it has a
default). The tables of one place that allow other keys (a planar or a URDF
``[work]``, ``robot.preset`` or ``robot.file`` or the fields inline) become
alternatives (``anyOf``). The examples are the shipped files, every shipped study's
``[set]`` applied to its scenario, and :data:`EXTRA` (the optional tables no shipped
file uses).

What the schema checks: unknown keys, types, choices, list lengths where they are
fixed, simple bounds, required keys. What only the readers check: values that depend
on other values (lengths per joint, a sine's frequency, a grid's ends), the files a
robot points at. A file the schema accepts can still be refused, with the one-line
message, by ``python -m nsctrl.sim``; the schema is for editors (Taplo / Even Better
TOML: ``taplo.toml`` in the repository, or a ``#:schema`` line, docs/configuration.md).

``python -m nsctrl.schema`` writes ``nsctrl/schema/{robot,scenario,study}.json``;
``--check`` fails if they differ from what the readers give.
"""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path

from ..spec import reader
from ..spec.reader import RECORDERS, data_dir
from .recorder import DEFINITIONS, Recorder

__all__ = ["KINDS", "FOLDERS", "LABEL", "EXTRA", "examples", "read", "generate", "schema_path", "shipped_schema", "dumps"]

KINDS = ("robot", "scenario", "study")
LABEL = "<example>/"  # the examples' file names: apart from the robot files a scenario refers to
DRAFT = "http://json-schema.org/draft-07/schema#"
TITLES = {"robot": "nsctrl robot file (nsctrl/robots/*.toml)",
          "scenario": "nsctrl scenario file (nsctrl/scenarios/*.toml)",
          "study": "nsctrl study file (nsctrl/studies/*.toml)"}

#: Examples beyond the shipped files: (kind, shipped file to start from, changes as dotted paths).
EXTRA = (
    ("scenario", "paper", {"robot": {"file": "../robots/paper.toml"}}),
    ("scenario", "paper", {"robot": {"lengths": [0.3, 0.3], "masses": [1.0, 1.0],
                                     "inertias": [0.01, 0.01], "com": [0.15, 0.15], "gravity": 0.0,
                                     "actuators": {"ratio": [0.01, 0.01], "ppr": [1000, 1000],
                                                   "K_t": [1.0, 1.0], "i_max": [1.0, 1.0]}},
                           "initial": {"q": [0.5, 0.5], "dq": [0.0, 0.0]},
                           "null": {"q_cmd": [0.5, 0.5], "blend_time": 1.0},
                           "dob": {"g_dis": 300.0, "J_n": [0.1, 0.1]},
                           "work": {"x_cmd": [0.4, 0.2], "xd_cmd": [0.0, 0.0], "K_P": [1.0, 1.0],
                                    "K_D": [1.0, 1.0], "g_W": 50.0, "observer": False,
                                    "task": "position"},
                           "controllers": {"pid": {"K_P": [1.0, 0.0], "K_I": [1.0, 0.0],
                                                   "K_D": [1.0, 1.0]},
                                           "nso": {"K_P": [1.0, 0.0], "K_D": [1.0, 1.0], "g_N": 10.0},
                                           "torque-pid": {"K_P": [1.0, 1.0], "K_I": [1.0, 1.0],
                                                          "K_D": [1.0, 1.0], "alpha": 1.0}},
                           "sensing": {"quantize": True, "velocity": "pseudo-diff", "g_v": 500.0},
                           "actuation": {"torque_limit": True}, "limits": {"action": "report"},
                           "singularity": {"cond_max": 1e3, "action": "stop", "damping": 0.02},
                           "noise": {"q_std": 1e-4, "dq_std": [1e-3, 1e-3], "seed": 3},
                           "plant": {"mass_scale": 1.1, "inertia_scale": [1.0, 0.9]},
                           "disturbance": {"tip_force": {"kind": "sine", "force": [1.0, 0.0],
                                                         "start": 0.5, "stop": 1.0, "frequency": 2.0},
                                           "joint_torque": {"kind": "step", "torque": [0.1, 0.0]}}}),
    ("scenario", "panda-position", {"plant": {"payload": {"mass": 0.5, "com": [0.0, 0.0, 0.05],
                                                          "inertia": [1e-3, 0, 0, 1e-3, 0, 1e-3]}}}),
    ("robot", "panda", {"base": "panda_link0",
                        "payload": {"mass": 0.5, "com": [0.0, 0.0, 0.05],
                                    "inertia": [1e-3, 0.0, 0.0, 1e-3, 0.0, 1e-3]}}),
    ("study", "stability-map", {"check": {"region": "run", "configurations": 50},
                                "sweeps": {"draw": {"draws": 3, "axes": [
                                    {"field": "dob.g_dis", "normal": {"mean": 300.0, "std": 10.0}},
                                    {"fields": ["noise.seed"], "integers": {"low": 0, "high": 9}},
                                    {"field": "work.g_W", "uniform": {"low": 40.0, "high": 60.0}}]},
                                    "log": {"axes": [{"field": "Ts", "grid": {
                                        "start": 1e-4, "stop": 1e-3, "num": 3, "scale": "log"}}]}},
                                "figures": [{"kind": "outcomes", "name": "o", "sweeps": ["draw"]},
                                            {"kind": "distributions", "name": "d",
                                             "sweeps": ["draw"], "metrics": ["settling_time_s"]}]}),
)


FOLDERS = {"robot": "robots", "scenario": "scenarios", "study": "studies"}


def _doc(kind: str, name: str) -> dict:
    return tomllib.loads((data_dir(FOLDERS[kind]) / f"{name}.toml").read_text())


def _merged(doc: dict, changes: dict) -> dict:
    """``doc`` with ``changes`` laid over it (tables merged, anything else replaced)."""
    out = copy.deepcopy(doc)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and key != "robot":
            out[key] = _merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def examples(kind: str) -> list[tuple[str, dict]]:
    """The documents the schema of ``kind`` is recorded from: (file label, parsed TOML)."""
    from ..study import fields

    docs = [(f"{LABEL}{name}.toml", _doc(kind, name)) for name in reader.shipped_names(FOLDERS[kind])]
    if kind == "scenario":
        for name in reader.shipped_names("studies"):
            study = _doc("study", name)
            base = _doc("scenario", study["scenario"])
            pairs = list(reader.flatten(study.get("set", {})).items())
            docs.append((f"{LABEL}{study['scenario']}.toml", fields.assigned(base, pairs)))
    docs += [(f"{LABEL}{name}.toml", _merged(_doc(k, name), changes)) for k, name, changes in EXTRA
             if k == kind]
    return docs


def read(kind: str, label: str, doc: dict) -> None:
    """Read one example with the reader of its kind (a ConfigError is a broken example)."""
    if kind == "scenario":
        from ..spec.scenario import scenario_from_dict

        scenario_from_dict(doc, label, base=data_dir("scenarios"))
    elif kind == "robot":
        from ..spec.robot import robot_file_from_dict

        robot_file_from_dict(doc, label, data_dir("robots"))
    else:
        from ..study.spec import study_from_dict

        study_from_dict(doc, label, "", data_dir("scenarios"))


def generate(kind: str) -> dict:
    """The JSON Schema (draft 7) of the files of ``kind`` (``robot``, ``scenario``, ``study``)."""
    recorder = Recorder()
    RECORDERS.append(recorder)
    try:
        for label, doc in examples(kind):
            recorder.file = label
            read(kind, label, doc)
    finally:
        RECORDERS.remove(recorder)
    return {"$schema": DRAFT, "title": TITLES[kind], "definitions": DEFINITIONS, **recorder.schema()}


def schema_path(kind: str) -> Path:
    """The shipped schema file of ``kind`` (``nsctrl/schema/<kind>.json``)."""
    return Path(__file__).resolve().parent / f"{kind}.json"


def dumps(schema: dict) -> str:
    """The text of a schema file (sorted keys, two-space indent, final newline)."""
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"


def shipped_schema(kind: str) -> dict:
    """The shipped schema of ``kind``."""
    return json.loads(schema_path(kind).read_text())
