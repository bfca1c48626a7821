"""Tests of nsctrl.spec (robot and scenario files): shipped files, pi expressions, validation, fuzzing."""

from __future__ import annotations

import copy
import dataclasses
import datetime
import math
import tomllib
from importlib import resources

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nsctrl import spec as config
from nsctrl.spec import (
    ConfigError,
    NSOGains,
    PIDGains,
    RobotSpec,
    Scenario,
    TorquePIDGains,
    load_robot,
    load_scenario,
    paper_robot,
    scenario_from_dict,
    scenario_names,
)

PI = math.pi
PAPER = tomllib.loads(
    (resources.files("nsctrl") / "scenarios" / "paper.toml").read_text(encoding="utf-8")
)
PAPER_ROBOT = tomllib.loads(
    (resources.files("nsctrl") / "robots" / "paper.toml").read_text(encoding="utf-8")
)


# --------------------------------------------------------------------------
# A tiny TOML writer (tomli_w is not installed): every table inline.
# --------------------------------------------------------------------------


def _key(k) -> str:
    return _string(str(k))


def _string(s: str) -> str:
    def char(c: str) -> str:
        if c in '"\\':
            return "\\" + c
        return f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c
    return '"' + "".join(map(char, s)) + '"'


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, datetime.date):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(map(toml_value, v)) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def toml_dumps(d: dict) -> str:
    return "".join(f"{_key(k)} = {toml_value(v)}\n" for k, v in d.items())


def write(tmp_path, d: dict, name: str = "s.toml"):
    path = tmp_path / name
    path.write_text(toml_dumps(d), encoding="utf-8")
    return path


def paper(**changes) -> dict:
    """The paper scenario dict with dotted-path changes; value DELETE removes the key."""
    d = copy.deepcopy(PAPER)
    for dotted, value in changes.items():
        *head, last = dotted.split("__")
        node = d
        for k in head:
            node = node.setdefault(k, {})
        if value is DELETE:
            del node[last]
        else:
            node[last] = value
    return d


DELETE = object()


def test_toml_writer_round_trips():
    assert tomllib.loads(toml_dumps(PAPER)) == PAPER
    assert tomllib.loads(toml_dumps(PAPER_ROBOT)) == PAPER_ROBOT


# --------------------------------------------------------------------------
# Shipped files
# --------------------------------------------------------------------------


def test_scenario_names():
    assert {"paper", "paper-realistic"} <= set(scenario_names())
    for name in scenario_names():
        assert isinstance(load_scenario(name), Scenario)


def test_paper_scenario_values():
    s = load_scenario("paper")
    assert s.name == "paper" and s.n == 4 and s.robot.name == "paper"
    expected_q0 = (PI / 3, -PI / 6, PI / 6, PI / 6)
    assert all(abs(a - b) <= 1e-15 for a, b in zip(s.q0, expected_q0, strict=True))
    assert s.dq0 == (0.0,) * 4
    assert s.Ts == 1e-4 and s.duration == 10.0 and s.n_periods == 100000
    assert s.substeps == 1 and s.record_every == 10
    assert s.controller == "pid" and s.controller_names() == ("pid", "nso")
    assert s.gains == PIDGains(K_P=(1000.0, 0.0, 0.0, 1000.0), K_I=(2500.0, 0.0, 0.0, 2500.0),
                               K_D=(60.0,) * 4)
    assert s.gains.kind == "pid"
    assert s.tracked == (0, 3)
    nso = dict(s.controllers)["nso"]
    assert nso == NSOGains(K_P=(400.0, 0.0, 0.0, 400.0), K_D=(60.0,) * 4, g_N=50.0)
    assert s.work == config.WorkSpace((0.5, 0.5), (0.0, 0.0), (400.0, 400.0), (60.0, 60.0),
                                      50.0, True)
    assert s.dob == config.JointDOB(300.0, None)
    assert s.null.q_cmd == pytest.approx((PI / 8, 0.0, 0.0, PI / 12), abs=1e-15)
    assert s.null.blend_time == 5.0
    assert s.sensing == config.Sensing(False, "measured", 1000.0)
    assert s.actuation == config.Actuation(False)
    assert s.path is not None and s.path.endswith("paper.toml")


def test_paper_robot_values():
    r = paper_robot()
    assert isinstance(r, RobotSpec) and r.n == 4
    assert r.lengths == (0.2650, 0.2450, 0.1950, 0.1785)
    assert r.masses == (2.7, 2.0, 1.0, 0.4)
    assert r.inertias == (0.019, 0.0038, 0.081, 0.043)
    assert r.com == tuple(l / 2 for l in r.lengths)
    assert r.gravity == 9.81
    assert r.ratio == (0.01,) * 4 and r.ppr == (1024, 1000, 1000, 1000)
    assert r.K_t == (20.6, 0.213, 5.76, 4.91) and r.i_max is None
    assert r.quantum() == pytest.approx([2 * PI * 0.01 / (4 * p) for p in r.ppr], rel=1e-15)
    with pytest.raises(ConfigError, match="actuators.i_max"):
        r.tau_max()
    assert load_robot(resources.files("nsctrl") / "robots" / "paper.toml") == r


def test_realistic_scenario():
    s = load_scenario("paper-realistic")
    p = load_scenario("paper")
    assert s.sensing == config.Sensing(True, "pseudo-diff", 1000.0)
    assert s.actuation.torque_limit is True
    assert s.robot.tau_max() == pytest.approx((40.0, 20.0, 10.0, 5.0), rel=1e-14)
    # everything else as in paper.toml
    same_robot = dataclasses.replace(s.robot, name="paper", description=p.robot.description,
                                     i_max=None)
    assert same_robot == p.robot
    assert dataclasses.replace(s, name=p.name, description=p.description, path=p.path,
                               robot=p.robot, sensing=p.sensing, actuation=p.actuation) == p


def test_types_are_tuples():
    s = load_scenario("paper")
    for obj in (s, s.robot, s.work, s.dob, s.null, s.gains):
        for f in dataclasses.fields(obj):
            assert not isinstance(getattr(obj, f.name), list), f.name
    assert isinstance(s.controllers, tuple) and isinstance(s.robot.ppr[0], int)


def test_frozen():
    s = load_scenario("paper")
    for obj, name in ((s, "Ts"), (s.robot, "lengths"), (s.work, "g_W"), (s.gains, "K_P"),
                      (s.dob, "g_dis"), (s.sensing, "quantize")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 1.0)


# --------------------------------------------------------------------------
# Numbers and pi expressions
# --------------------------------------------------------------------------


@pytest.mark.parametrize("text, value", [
    ("pi/3", PI / 3), ("-pi/6", -PI / 6), ("2*pi/3", 2 * PI / 3), ("0.5*pi", 0.5 * PI),
    (" pi / 4 ", PI / 4), ("(pi + 1)**2", (PI + 1) ** 2), ("+pi", PI), ("1.5", 1.5),
    ("-(2*pi - pi)", -PI), ("1e-3*pi", 1e-3 * PI), ("-" * 151 + "1", -1.0),
    ("(" * 90 + "pi" + ")" * 90, PI), (3, 3.0), (-0.25, -0.25),
])
def test_pi_expressions(tmp_path, text, value):
    s = load_scenario(write(tmp_path, paper(initial__q=[text, 0, 0, 0])))
    assert s.q0[0] == pytest.approx(value, rel=1e-15) and type(s.q0[0]) is float


@pytest.mark.parametrize("text", [
    "__import__('os')", "e", "pi/0", "2**pi**1000", "pi(3)", "pi if 1 else 2", "[pi]",
    "1j", "(-8)**(1/3)", "", "pi/", "True", "x" * 300, "1e999", "math.pi",
    "pi % 2", "pi // 2", "'pi'", "lambda: 0",
])
def test_bad_pi_expressions(tmp_path, text):
    with pytest.raises(ConfigError) as e:
        load_scenario(write(tmp_path, paper(initial__q=[text, 0, 0, 0])))
    assert e.value.field == "initial.q[0]" and e.value.value == text


# --------------------------------------------------------------------------
# Bad scenarios: each gives a ConfigError naming the field
# --------------------------------------------------------------------------

INLINE = {k: v for k, v in PAPER_ROBOT.items() if k != "actuators"}

BAD = [
    # unknown keys
    (dict(foo=1), "foo", "unknown key"),
    (dict(work__K_PP=400.0), "work.K_PP", "allowed: x_cmd"),
    (dict(controllers__pid__K_X=[1, 2, 3, 4]), "controllers.pid.K_X", "unknown key"),
    (dict(controllers__lqr={"K": [1]}), "controllers.lqr", "allowed: pid, nso, torque-pid"),
    (dict(sensing__noise=0.1), "sensing.noise", "unknown key"),
    (dict(robot={**INLINE, "colour": "red"}), "robot.colour", "unknown key"),
    # missing keys
    (dict(duration=DELETE), "duration", "missing"),
    (dict(initial=DELETE), "initial", "missing"),
    (dict(initial__q=DELETE), "initial.q", "missing"),
    (dict(work__g_W=DELETE), "work.g_W", "missing"),
    (dict(controllers__nso__g_N=DELETE), "controllers.nso.g_N", "missing"),
    (dict(robot=DELETE), "robot", "missing"),
    (dict(controllers={}), "controllers", "at least one"),
    # wrong lengths
    (dict(controllers__pid__K_D=[60, 60, 60]), "controllers.pid.K_D",
     "expected 4 entries (one per joint), got 3"),
    (dict(initial__q=[0.0] * 5), "initial.q", "expected 4 entries"),
    (dict(null__q_cmd=[]), "null.q_cmd", "expected 4 entries"),
    (dict(work__x_cmd=[0.5, 0.5, 0.0]), "work.x_cmd", "expected 2 entries"),
    (dict(dob__J_n=[0.1]), "dob.J_n", "expected 4 entries"),
    # wrong types
    (dict(initial__q="pi/3"), "initial.q", "expected a list"),
    (dict(initial__q=[[1.0], 0, 0, 0]), "initial.q[0]", "expected a number"),
    (dict(initial__q={"a": 1}), "initial.q", "expected a list"),
    (dict(work=5), "work", "expected a table"),
    (dict(controllers__pid=[1, 2]), "controllers.pid", "expected a table"),
    (dict(controllers="pid"), "controllers", "expected a table"),
    (dict(robot="paper"), "robot", "expected a table"),
    (dict(controllers__pid__K_D=[60, True, 60, 60]), "controllers.pid.K_D[1]",
     "expected a number"),
    (dict(duration=datetime.date(1979, 5, 27)), "duration", "expected a number"),
    (dict(substeps=1.5), "substeps", "expected an integer"),
    (dict(substeps=True), "substeps", "expected an integer"),
    (dict(sensing__quantize=1), "sensing.quantize", "expected true or false"),
    (dict(work__observer="yes"), "work.observer", "expected true or false"),
    (dict(name=3), "name", "expected a string"),
    (dict(controller=1), "controller", "expected a string"),
    # impossible values
    (dict(Ts=math.nan), "Ts", "finite"),
    (dict(duration=math.inf), "duration", "finite"),
    (dict(Ts=0.0), "Ts", "> 0"),
    (dict(Ts=20.0), "Ts", "<= duration"),
    (dict(duration=-1.0), "duration", "> 0"),
    (dict(record_every=0), "record_every", ">= 1"),
    (dict(work__g_W=0.0), "work.g_W", "> 0"),
    (dict(work__K_P=[-400.0, 400.0]), "work.K_P[0]", "> 0"),
    (dict(work__K_D=[60.0, 0]), "work.K_D[1]", "> 0"),
    (dict(dob__g_dis=-300.0), "dob.g_dis", "> 0"),
    (dict(dob__J_n=[0.1, 0.0, 0.1, 0.1]), "dob.J_n[1]", "> 0"),
    (dict(null__blend_time=-1.0), "null.blend_time", ">= 0"),
    (dict(sensing__velocity="fast"), "sensing.velocity", "'measured', 'pseudo-diff'"),
    (dict(sensing__g_v=0), "sensing.g_v", "> 0"),
    (dict(controllers__pid__K_P=[1000, 0, -1, 1000]), "controllers.pid.K_P[2]", ">= 0"),
    (dict(controllers__nso__g_N=0.0), "controllers.nso.g_N", "> 0"),
    # controller selection
    (dict(controller="lqr"), "controller", "available: pid, nso"),
    # realism that the robot cannot support
    (dict(actuation__torque_limit=True), "actuation.torque_limit", "actuators.i_max"),
    (dict(robot=INLINE, sensing__quantize=True), "sensing.quantize",
     "actuators.ratio and actuators.ppr"),
    # [robot]
    (dict(robot={"preset": "nope"}), "robot.preset", "'paper'"),
    (dict(robot={"preset": 1}), "robot.preset", "expected a string"),
    (dict(robot={"preset": "paper", "file": "a.toml"}), "robot.file", "cannot be combined"),
    (dict(robot={"preset": "paper", "lengths": [1, 1]}), "robot.lengths", "cannot be combined"),
    (dict(robot={"file": "missing.toml"}), "robot.file", "cannot read"),
    (dict(robot={**INLINE, "lengths": [0.3]}), "robot.lengths", "2 to 7 entries"),
    (dict(robot={**INLINE, "lengths": [0.1] * 8}), "robot.lengths", "2 to 7 entries"),
    (dict(robot={**INLINE, "lengths": [0.3, 0.3, 0.0, 0.2]}), "robot.lengths[2]", "> 0"),
    (dict(robot={**INLINE, "masses": [-2.7, 2.0, 1.0, 0.4]}), "robot.masses[0]", "> 0"),
    (dict(robot={**INLINE, "inertias": [0.1, 0.1, 0.1]}), "robot.inertias", "expected 4"),
    (dict(robot={**INLINE, "inertias": [0.1, -0.1, 0.1, 0.1]}), "robot.inertias[1]", ">= 0"),
    (dict(robot={**INLINE, "com": [0.1, 0.1, "-pi", 0.1]}), "robot.com[2]", ">= 0"),
    (dict(robot={**INLINE, "gravity": -9.81}), "robot.gravity", ">= 0"),
    (dict(robot={**INLINE, "actuators": {"ppr": [1024.0, 1000, 1000, 1000]}}),
     "robot.actuators.ppr[0]", "expected an integer"),
    (dict(robot={**INLINE, "actuators": {"ratio": [0.01] * 4, "ppr": [0, 1, 1, 1]}}),
     "robot.actuators.ppr[0]", ">= 1"),
    (dict(robot={**INLINE, "actuators": {"K_t": [1, 1, 1, 0]}}), "robot.actuators.K_t[3]",
     "> 0"),
    (dict(robot={**INLINE, "actuators": {"i_max": [1, 1, 1]}}), "robot.actuators.i_max",
     "expected 4"),
    (dict(robot={**INLINE, "actuators": 3}), "robot.actuators", "expected a table"),
]


@pytest.mark.parametrize("changes, field, problem", BAD, ids=[b[1] for b in BAD])
def test_bad_scenario(tmp_path, changes, field, problem):
    path = write(tmp_path, paper(**changes))
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    message = str(e.value)
    assert e.value.field == field
    assert message.startswith(f"{path}: {field} = ")
    assert problem in message
    assert "\n" not in message
    with pytest.raises(ConfigError) as e2:  # the dict loader says the same
        scenario_from_dict(paper(**changes), str(path))
    assert str(e2.value) == message


def test_bad_length_message_format(tmp_path):
    path = write(tmp_path, paper(controllers__pid__K_D=[60, 60, 60]), "paper.toml")
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    assert str(e.value) == (f"{path}: controllers.pid.K_D = [60, 60, 60]: "
                            "expected 4 entries (one per joint), got 3")
    assert e.value.file == str(path) and e.value.value == [60, 60, 60]
    assert isinstance(e.value, ValueError)


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read: No such file") as e:
        load_scenario(tmp_path / "nope.toml")
    assert e.value.field == "<file>"
    with pytest.raises(ConfigError, match="cannot read"):
        load_scenario(tmp_path)  # a directory
    with pytest.raises(ConfigError, match="cannot read"):
        load_robot(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nTs = = 1\n')
    with pytest.raises(ConfigError, match=r"not TOML: .*line 2") as e:
        load_scenario(bad)
    assert e.value.field == "<file>"
    bad.write_bytes(b'name = "\xff"\n')
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_scenario(bad)
    with pytest.raises(ConfigError, match="available: .*paper"):
        load_scenario("no-such-scenario")


def test_robot_file(tmp_path):
    robot = dict(PAPER_ROBOT, name="mine", com=[0.1, 0.1, 0.1, 0.1])
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "mine.toml").write_text(toml_dumps(robot))
    s = load_scenario(write(tmp_path, paper(robot={"file": "arms/mine.toml"})))
    assert s.robot.name == "mine" and s.robot.com == (0.1,) * 4
    # an error inside the robot file names that file and the robot field
    robot["gravity"] = "-pi"
    (tmp_path / "arms" / "mine.toml").write_text(toml_dumps(robot))
    with pytest.raises(ConfigError) as e:
        load_scenario(write(tmp_path, paper(robot={"file": "arms/mine.toml"})))
    assert e.value.field == "gravity" and e.value.file.endswith("mine.toml")
    with pytest.raises(ConfigError, match="gravity = '-pi': must be >= 0"):
        load_robot(tmp_path / "arms" / "mine.toml")


def test_inline_robot_two_links(tmp_path):
    robot = {"lengths": [0.3, 0.2], "masses": [1, 1], "inertias": [0.01, 0.01],
             "gravity": 0, "actuators": {"K_t": [1, 1], "i_max": ["pi", 2]}}
    d = paper(robot=robot, initial__q=[0.1, 0.2], initial__dq=[0, 0], null__q_cmd=[0, 0],
              controllers={"pid": {"K_P": [0, 10], "K_I": [0, 0], "K_D": [5, 5]}},
              actuation__torque_limit=True)
    s = load_scenario(write(tmp_path, d))
    assert s.n == 2 and s.robot.name == "inline" and s.robot.com == (0.15, 0.1)
    assert s.robot.tau_max() == (PI, 2.0) and s.tracked == (1,)


def test_defaults(tmp_path):
    d = paper(substeps=DELETE, record_every=DELETE, controller=DELETE, null=DELETE,
              sensing=DELETE, actuation=DELETE, initial__dq=DELETE, work__xd_cmd=DELETE,
              work__observer=DELETE, name=DELETE, description=DELETE)
    s = load_scenario(write(tmp_path, d, "mini.toml"))
    assert s.name == "mini" and s.description == ""
    assert s.substeps == 1 and s.record_every == 1 and s.controller == "pid"
    assert s.null.q_cmd == s.q0 and s.null.blend_time == 0.0 and s.dq0 == (0.0,) * 4
    assert s.sensing == config.Sensing(False, "measured", 1000.0)
    assert not s.actuation.torque_limit and s.work.observer and s.work.xd_cmd == (0.0, 0.0)


# --------------------------------------------------------------------------
# Controller selection
# --------------------------------------------------------------------------


def test_controller_selection(tmp_path):
    s = load_scenario("paper", controller="nso")
    assert s.controller == "nso" and isinstance(s.gains, NSOGains) and s.gains.kind == "nso"
    assert s.tracked == (0, 3)
    assert load_scenario("paper").with_controller("nso") == s
    assert s.with_controller("pid") == load_scenario("paper")
    with pytest.raises(ConfigError, match="'lqr'.*available: pid, nso") as e:
        load_scenario("paper", controller="lqr")
    assert e.value.field == "controller"
    with pytest.raises(ValueError, match="'lqr'.*available: pid, nso"):
        s.with_controller("lqr")
    # file default, and the first table when there is none
    assert load_scenario(write(tmp_path, paper(controller="nso"))).controller == "nso"
    d = paper(controller=DELETE)
    d["controllers"] = {"nso": d["controllers"]["nso"], "pid": d["controllers"]["pid"]}
    assert load_scenario(write(tmp_path, d)).controller == "nso"


def test_torque_pid(tmp_path):
    tp = {"K_P": [100, 100, 0, 0], "K_I": [0, 0, 0, 5], "K_D": [10, 10, 10, 10], "alpha": 0.1}
    d = paper(**{"controllers__torque-pid": tp, "controller": "torque-pid"})
    s = load_scenario(write(tmp_path, d))
    assert s.controller_names() == ("pid", "nso", "torque-pid")
    assert s.gains == TorquePIDGains((100.0, 100.0, 0.0, 0.0), (0.0, 0.0, 0.0, 5.0),
                                     (10.0,) * 4, 0.1)
    assert s.gains.kind == "torque-pid" and s.tracked == (0, 1, 3)
    for field, value, problem in (("alpha", 0, "> 0"), ("alpha", DELETE, "missing"),
                                  ("K_I", [1, 1], "expected 4")):
        bad = dict(tp)
        if value is DELETE:
            del bad[field]
        else:
            bad[field] = value
        with pytest.raises(ConfigError, match=problem) as e:
            load_scenario(write(tmp_path, paper(**{"controllers__torque-pid": bad})))
        assert e.value.field == f"controllers.torque-pid.{field}"


# --------------------------------------------------------------------------
# Property-based: any mutation of the paper file loads or gives a ConfigError
# (1,000 mutated scenarios + 500 arbitrary texts = 1,500 files per run, ~5 s)
# --------------------------------------------------------------------------

KEYS = sorted({k for t in (PAPER, PAPER_ROBOT) for k in t}
              | {k for v in PAPER.values() if isinstance(v, dict) for k in v}
              | {"preset", "file", "torque-pid", "alpha", "J_n", "com", "i_max", "actuators"})
EXPRESSIONS = ["pi/3", "-pi/6", "2*pi/3", "pi**1000", "1/0", "(-8)**(1/3)", "nan", "inf",
               "__import__('os')", "pi" * 80, "9" * 400, "1e400", "", "paper", ".", "..",
               "nsctrl", "paper.toml", "/", "\x00", "pseudo-diff", "measured", "pid", "nso"]
text = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=8)
scalars = (st.booleans() | st.integers(-2**70, 2**70) | st.floats() | text
           | st.sampled_from(EXPRESSIONS) | st.dates())
junk = st.recursive(
    scalars,
    lambda kids: st.lists(kids, max_size=8)
    | st.dictionaries(st.sampled_from(KEYS) | text, kids, max_size=3),
    max_leaves=10,
)


@st.composite
def mutated_paper(draw) -> dict:
    d = copy.deepcopy(PAPER)
    for _ in range(draw(st.integers(1, 4))):
        node = d  # random walk down to a (container, key)
        while True:
            keys = list(node) if isinstance(node, dict) else list(range(len(node)))
            if not keys:
                key = None
                break
            key = draw(st.sampled_from(keys))
            if isinstance(node[key], (dict, list)) and draw(st.booleans()):
                node = node[key]
                continue
            break
        op = draw(st.sampled_from(["delete", "replace", "add", "wrap", "resize", "stringify"]))
        if key is None or op == "add":
            value = draw(junk)
            if isinstance(node, dict):
                node[draw(st.sampled_from(KEYS) | text)] = value
            else:
                node.append(value)
        elif op == "delete":
            del node[key]
        elif op == "replace":
            node[key] = draw(junk)
        elif op == "wrap":
            node[key] = [node[key]]
        elif op == "resize" and isinstance(node[key], list):
            node[key] = (node[key] * 3)[: draw(st.integers(0, 9))]
        elif op == "stringify" and not isinstance(node[key], (dict, list)):
            node[key] = str(node[key])
    return d


@settings(max_examples=1000, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(d=mutated_paper())
def test_any_mutation_loads_or_raises_config_error(tmp_path_factory, d):
    path = tmp_path_factory.getbasetemp() / "fuzz.toml"
    path.write_text(toml_dumps(d), encoding="utf-8")
    try:
        s = load_scenario(path)
    except ConfigError as e:
        _assert_clean(e)
        return
    assert isinstance(s, Scenario) and len(s.q0) == s.n
    assert s.controller in s.controller_names()


@settings(max_examples=500, deadline=None, derandomize=True)
@given(body=st.text(max_size=200))
def test_any_text_loads_or_raises_config_error(tmp_path_factory, body):
    path = tmp_path_factory.getbasetemp() / "fuzz-text.toml"
    path.write_bytes(body.encode("utf-8", "surrogatepass"))
    try:
        load_scenario(path)
    except ConfigError as e:
        _assert_clean(e)
        assert e.file == str(path)


def _assert_clean(e: ConfigError) -> None:
    """The one-line message "<file>: <field> = <value>: <problem>" of the issue."""
    message = str(e)
    assert "\n" not in message and e.file and e.field and e.problem
    assert message.startswith(f"{e.file}: {e.field} = ") and message.endswith(f": {e.problem}")
