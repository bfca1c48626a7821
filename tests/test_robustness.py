"""Robustness: bad input, singular configurations, interrupted runs, build faults,
packaging and determinism, through the real CLI (``python -m nsctrl.sim`` in a
subprocess, cwd = a temporary directory) wherever the issue speaks of exit codes
and output files. docs/troubleshooting.md quotes the messages checked here.

Every subprocess is given its NSCTRL_CACHE_DIR: the session's cache for the tests
that do not test the cache, and an empty one for each test that does.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from importlib import resources
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

import nsctrl
from nsctrl import build
from nsctrl.build import BuildError
from conftest import random_arm_data, unoptimised_env
from nsctrl.derive import cparts
from nsctrl.spec import ident, load_scenario
from nsctrl.spec.reader import short_repr

P4 = build.planar_id(4)  # the model id of the 4-link planar arm
from nsctrl.simulation import SimulationError, simulate

REPO = Path(__file__).resolve().parents[1]
PROG = "python -m nsctrl.sim"
PAPER = (resources.files("nsctrl") / "scenarios" / "paper.toml").read_text(encoding="utf-8")
ROBOT = (resources.files("nsctrl") / "robots" / "paper.toml").read_text(encoding="utf-8")
PNG_START, PNG_END = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"
API_LOAD = """
import sys, nsctrl
from nsctrl.build import BuildError
try:
    nsctrl.Robot.paper()
except BuildError as exc:
    print(exc)
    sys.exit(3)
"""


def edit(text: str, old: str, new: str, after: str | None = None) -> str:
    """``text`` with the first ``old`` (after the marker ``after``) replaced by ``new``."""
    start = text.index(after) if after else 0
    i = text.find(old, start)
    assert i >= 0, f"{old!r} not found in paper.toml: update the test"
    return text[:i] + new + text[i + len(old):]


def env_with(cache, **extra) -> dict:
    return {**os.environ, "NSCTRL_CACHE_DIR": str(cache), **{k: str(v) for k, v in extra.items()}}


def cli(*args, cwd, cache, timeout=180, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nsctrl.sim", *map(str, args)], cwd=cwd,
                          env=env_with(cache, **env), capture_output=True, text=True,
                          timeout=timeout)


def python(code: str, *args, cwd, cache, timeout=180, **env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], cwd=cwd,
                          env=env_with(cache, **env), capture_output=True, text=True,
                          timeout=timeout)


def one_line(stderr: str) -> str:
    """The single line of stderr (and no traceback)."""
    assert "Traceback" not in stderr, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def compilations(cache: Path) -> list[str]:
    return [ln for log in cache.glob("*/build.log") for ln in log.read_text().splitlines()
            if "compiled" in ln]


@pytest.fixture(scope="session")
def cache() -> Path:
    """The session's own cache (:func:`nsctrl.build.cache_dir`: ``NSCTRL_CACHE_DIR``, as in CI,
    else the user's) with the n=2 and n=4 libraries, shared by the tests that do not test the
    cache: the libraries the other tests compiled there are not compiled again."""
    build.load(build.planar_id(2))
    build.load(build.planar_id(4))
    return build.cache_dir()


# --------------------------------------------------------------------------
# 1. Bad scenario and robot files: exit 2, one line naming file, field, value
# --------------------------------------------------------------------------

ROBOT_FILE = edit(PAPER, 'preset = "paper"', 'file = "arm.toml"')
INLINE = ("lengths = [0.2650, 0.2450, 0.1950, 0.1785]\nmasses = [2.7, 2.0, 1.0, 0.4]\n"
          "inertias = [0.019, 0.0038, 0.081, 0.043]\ngravity = 9.81")


def inline(old: str, new: str) -> str:
    return edit(PAPER, 'preset = "paper"', edit(INLINE, old, new))


def two_link(x_cmd: str) -> str:
    """A 2-link arm (reach 0.2 m to 0.4 m) in paper.toml."""
    text = edit(PAPER, 'preset = "paper"', "lengths = [0.3, 0.1]\nmasses = [1.0, 1.0]\n"
                                           "inertias = [0.01, 0.01]\ngravity = 0.0")
    text = edit(text, 'q = ["pi/3", "-pi/6", "pi/6", "pi/6"]', 'q = ["pi/3", "pi/2"]')
    text = edit(text, "dq = [0.0, 0.0, 0.0, 0.0]", "dq = [0.0, 0.0]")
    text = edit(text, 'q_cmd = ["pi/8", 0.0, 0.0, "pi/12"]', "q_cmd = [0.0, 0.0]")
    for old, new in (("K_P = [1000.0, 0.0, 0.0, 1000.0]", "K_P = [0.0, 0.0]"),
                     ("K_I = [2500.0, 0.0, 0.0, 2500.0]", "K_I = [0.0, 0.0]"),
                     ("K_D = [60.0, 60.0, 60.0, 60.0]", "K_D = [60.0, 60.0]"),  # pid
                     ("K_P = [400.0, 0.0, 0.0, 400.0]", "K_P = [0.0, 0.0]"),
                     ("K_D = [60.0, 60.0, 60.0, 60.0]", "K_D = [60.0, 60.0]")):  # nso
        text = edit(text, old, new, "[controllers.pid]")
    return edit(text, "x_cmd = [0.5, 0.5]", f"x_cmd = {x_cmd}")


# (id, files written into tmp_path, the scenario argument, the file the message names,
#  field, value as printed, extra CLI arguments); "{dir}" stands for tmp_path.
BAD_FILES = [
    ("unknown-key", {"s.toml": 'colour = "red"\n' + PAPER}, "s.toml", "s.toml", "colour",
     "'red'", ()),
    ("unknown-key-in-table", {"s.toml": edit(PAPER, "g_W = 50.0", "g_W = 50.0\ngain = 5.0")},
     "s.toml", "s.toml", "work.gain", "5.0", ()),
    ("unknown-key-robot-file", {"s.toml": ROBOT_FILE, "arm.toml": 'colour = "red"\n' + ROBOT},
     "s.toml", "arm.toml", "colour", "'red'", ()),
    ("wrong-type-number", {"s.toml": edit(PAPER, "duration = 10.0", 'duration = "ten"')},
     "s.toml", "s.toml", "duration", "'ten'", ()),
    ("wrong-type-bool", {"s.toml": edit(PAPER, "observer = true", 'observer = "yes"')},
     "s.toml", "s.toml", "work.observer", "'yes'", ()),
    ("wrong-type-list", {"s.toml": edit(PAPER, 'q = ["pi/3", "-pi/6", "pi/6", "pi/6"]',
                                        'q = "pi/3"')},
     "s.toml", "s.toml", "initial.q", "'pi/3'", ()),
    ("gains-length-3", {"s.toml": edit(PAPER, "K_D = [60.0, 60.0, 60.0, 60.0]",
                                       "K_D = [60.0, 60.0, 60.0]", "[controllers.pid]")},
     "s.toml", "s.toml", "controllers.pid.K_D", "[60.0, 60.0, 60.0]", ()),
    ("q0-length-5", {"s.toml": edit(PAPER, 'q = ["pi/3", "-pi/6", "pi/6", "pi/6"]',
                                    "q = [0.1, 0.2, 0.3, 0.4, 0.5]")},
     "s.toml", "s.toml", "initial.q", "[0.1, 0.2, 0.3, 0.4, 0.5]", ()),
    ("negative-mass", {"s.toml": inline("[2.7,", "[-2.7,")}, "s.toml", "s.toml",
     "robot.masses[0]", "-2.7", ()),
    ("zero-mass-robot-file", {"s.toml": ROBOT_FILE,
                              "arm.toml": edit(ROBOT, "[2.7, 2.0, 1.0, 0.4]", "[2.7, 0, 1.0, 0.4]")},
     "s.toml", "arm.toml", "masses[1]", "0", ()),
    ("zero-length", {"s.toml": inline("0.1950,", "0.0,")}, "s.toml", "s.toml",
     "robot.lengths[2]", "0.0", ()),
    ("negative-length-robot-file", {"s.toml": ROBOT_FILE,
                                    "arm.toml": edit(ROBOT, "0.2650,", "-0.2650,")},
     "s.toml", "arm.toml", "lengths[0]", "-0.265", ()),
    ("negative-inertia", {"s.toml": inline("0.0038", "-0.0038")}, "s.toml", "s.toml",
     "robot.inertias[1]", "-0.0038", ()),
    ("nan-Ts", {"s.toml": edit(PAPER, "Ts = 1.0e-4", "Ts = nan")}, "s.toml", "s.toml", "Ts",
     "nan", ()),
    ("inf-g_dis", {"s.toml": edit(PAPER, "g_dis = 300.0", "g_dis = inf")}, "s.toml", "s.toml",
     "dob.g_dis", "inf", ()),
    ("overflowing-expression", {"s.toml": edit(PAPER, "g_W = 50.0", 'g_W = "1e999*pi"')},
     "s.toml", "s.toml", "work.g_W", "'1e999*pi'", ()),
    ("negative-K_D", {"s.toml": edit(PAPER, "K_D = [60.0, 60.0, 60.0, 60.0]",
                                     "K_D = [60.0, -60.0, 60.0, 60.0]", "[controllers.nso]")},
     "s.toml", "s.toml", "controllers.nso.K_D[1]", "-60.0", ()),
    ("zero-work-K_D", {"s.toml": edit(PAPER, "K_D = [60.0, 60.0]", "K_D = [60.0, 0.0]")},
     "s.toml", "s.toml", "work.K_D[1]", "0.0", ()),
    ("Ts-zero", {"s.toml": edit(PAPER, "Ts = 1.0e-4", "Ts = 0.0")}, "s.toml", "s.toml", "Ts",
     "0.0", ()),
    ("Ts-negative", {"s.toml": edit(PAPER, "Ts = 1.0e-4", "Ts = -1.0e-4")}, "s.toml", "s.toml",
     "Ts", "-0.0001", ()),
    ("Ts-longer-than-run", {"s.toml": edit(PAPER, "Ts = 1.0e-4", "Ts = 20.0")}, "s.toml",
     "s.toml", "Ts", "20.0", ()),
    ("x_cmd-beyond-reach", {"s.toml": edit(PAPER, "x_cmd = [0.5, 0.5]", "x_cmd = [2.0, 0.0]")},
     "s.toml", "s.toml", "work.x_cmd", "(2.0, 0.0)", ()),
    ("x_cmd-inside-inner-radius", {"s.toml": two_link("[0.05, 0.0]")}, "s.toml", "s.toml",
     "work.x_cmd", "(0.05, 0.0)", ()),
    ("q0-singular", {"s.toml": edit(PAPER, 'q = ["pi/3", "-pi/6", "pi/6", "pi/6"]',
                                    "q = [0.0, 0.0, 0.0, 0.0]")},
     "s.toml", "s.toml", "initial.q", "(0.0, 0.0, 0.0, 0.0)", ()),
    ("unknown-controller-option", {"s.toml": PAPER}, "s.toml", "s.toml", "controller", "'lqr'",
     ("--controller", "lqr")),
    ("missing-file", {}, "missing.toml", "missing.toml", "<file>", "'{dir}/missing.toml'", ()),
    ("missing-robot-file", {"s.toml": ROBOT_FILE}, "s.toml", "s.toml", "robot.file",
     "'{dir}/arm.toml'", ()),
    ("not-toml", {"s.toml": "this is not = = toml\n"}, "s.toml", "s.toml", "<file>",
     "'{dir}/s.toml'", ()),
    ("not-utf8", {"s.toml": b'name = "\xff\xfe"\n'}, "s.toml", "s.toml", "<file>",
     "'{dir}/s.toml'", ()),
    ("a-directory", {"d.toml/x": ""}, "d.toml", "d.toml", "<file>", "'{dir}/d.toml'", ()),
]


@pytest.mark.parametrize("files, arg, named, field, value, extra", [c[1:] for c in BAD_FILES],
                         ids=[c[0] for c in BAD_FILES])
def test_bad_file_is_rejected_before_anything_runs(tmp_path, cache, files, arg, named, field,
                                                   value, extra):
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    before = tree(tmp_path)
    r = cli(tmp_path / arg, "--out", "out", *extra, cwd=tmp_path, cache=cache)
    assert r.returncode == 2, r.stderr
    line = one_line(r.stderr)
    if "{dir}" in value:  # a path, shown as the reader shows every value (cut to 80 characters)
        value = short_repr(value.format(dir=tmp_path)[1:-1])
    assert line.startswith(f"{PROG}: error: {tmp_path / named}: {field} = {value}: "), line
    assert r.stdout == ""
    assert not (tmp_path / "out").exists() and tree(tmp_path) == before


def test_unknown_shipped_scenario(tmp_path, cache):
    r = cli("no-such-scenario", "--out", "out", cwd=tmp_path, cache=cache)
    assert r.returncode == 2
    assert one_line(r.stderr).startswith(
        f"{PROG}: error: <scenario>: name = 'no-such-scenario': no such shipped scenario "
        "(available: ")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------
# 2. A singular configuration during the run: stop or damp, as the scenario says
# --------------------------------------------------------------------------

COND_MAX = 1.0e4


def singular_scenario(tmp_path: Path, action: str) -> Path:
    """x_cmd at 0.99995 of the reach (0.8835 m): the arm stretches out into a singularity."""
    text = edit(PAPER, "duration = 10.0", "duration = 2.0")
    text = edit(text, "x_cmd = [0.5, 0.5]", "x_cmd = [0.6247, 0.6247]")
    text += f'\n[singularity]\ncond_max = {COND_MAX!r}\naction = "{action}"\ndamping = 0.01\n'
    path = tmp_path / f"stretch-{action}.toml"
    path.write_text(text)
    return path


STOP = re.compile(r"paper/pid: stopped at t = (\d+\.\d+) s: near-singular configuration, "
                  r"cond\(J J\^T\) = (\S+) > singularity\.cond_max = 10000 ")


def test_singularity_stop_cli(tmp_path, cache):
    r = cli(singular_scenario(tmp_path, "stop"), "--controller", "pid", "--no-plots", "--out",
            "out", cwd=tmp_path, cache=cache)
    assert r.returncode == 1, r.stderr
    line = one_line(r.stderr)
    m = STOP.search(line)
    assert line.startswith(f"{PROG}: ") and m, line
    assert 0 < float(m[1]) < 2.0
    # printed with 3 significant digits: 1.0002e4 reads "1e+04"
    assert float(m[2]) >= COND_MAX * (1 - 5e-3)
    assert 'singularity.action = "damp"' in line  # says how to go on instead
    assert not list(tmp_path.rglob(".*.tmp"))


def test_singularity_stop_api(tmp_path):
    sc = load_scenario(singular_scenario(tmp_path, "stop"), controller="pid")
    assert sc.singularity.action == "stop" and sc.singularity.cond_max == COND_MAX
    with pytest.raises(SimulationError) as e:
        simulate(sc)
    m = STOP.search(str(e.value))
    assert m and "\n" not in str(e.value)
    res = e.value.result
    assert res is not None and not res.completed
    t_stop = float(m[1])
    assert res.t[-1] <= t_stop <= res.t[-1] + sc.record_every * sc.Ts + 1e-9
    assert np.all(np.isfinite(res.cond_JJT)) and res.cond_JJT[0] < COND_MAX


def test_singularity_damp_cli(tmp_path, cache):
    r = cli(singular_scenario(tmp_path, "damp"), "--controller", "pid", "--no-plots", "--out",
            "out", cwd=tmp_path, cache=cache)
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "out" / "pid.npz") as d:
        cond, arrays = d["cond_JJT"], {k: d[k] for k in ("t", "q", "dq", "tau", "x")}
    assert np.all(np.isfinite(cond)) and np.any(cond > COND_MAX)
    assert all(np.all(np.isfinite(a)) for a in arrays.values())
    assert arrays["t"][-1] == pytest.approx(2.0)
    header = (tmp_path / "out" / "pid.csv").read_text().split("\n", 1)[0].split(",")
    assert "cond_JJT" in header


def test_singularity_damp_api(tmp_path):
    sc = load_scenario(singular_scenario(tmp_path, "damp"), controller="pid")
    res = simulate(sc)
    assert res.completed and res.t[-1] == pytest.approx(2.0)
    above = res.cond_JJT > COND_MAX
    assert above.sum() > 10, res.cond_JJT.max()
    for name in ("q", "dq", "tau", "x", "xd", "qdd_ref_work", "qdd_ref_null", "cond_JJT"):
        assert np.all(np.isfinite(getattr(res, name))), name
    # the damped pseudo-inverse keeps the tip near the (barely reachable) command
    assert np.linalg.norm(res.x[-1] - res.x_cmd[-1]) < 0.02
    # the default is to damp
    assert load_scenario("paper").singularity.action == "damp"



# --------------------------------------------------------------------------
# 3. Interrupted runs: one line, exit 130 / 143, no temporary or truncated file
# --------------------------------------------------------------------------


def _default_sigint():
    # A non-interactive shell starts background jobs with SIGINT ignored, and Python then
    # keeps ignoring it: give the CLI the SIGINT a terminal's Ctrl-C would deliver.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def assert_outputs_complete(out: Path) -> list[str]:
    """No temporary file, and every .npz, .csv, .png and .json is whole; returns the names."""
    names = sorted(p.name for p in out.iterdir()) if out.exists() else []
    assert not [n for n in names if n.startswith(".") or n.endswith(".tmp")], names
    lengths = {}
    for name in names:
        path = out / name
        if name.endswith(".npz"):
            with np.load(path) as d:
                lengths[path.stem] = len(d["t"])
                assert all(d[k].size >= 0 for k in d.files)
    for name in names:
        path = out / name
        if name.endswith(".csv"):
            rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
            assert np.all(np.isfinite(rows))
            if path.stem in lengths:
                assert rows.shape[0] == lengths[path.stem]
        elif name.endswith(".png"):
            data = path.read_bytes()
            assert data.startswith(PNG_START) and data.endswith(PNG_END), name
        elif name.endswith(".json"):
            json.loads(path.read_text())
    return names


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["simulating", "writing"])
@pytest.mark.parametrize("signame, code, word", [("SIGINT", 130, "interrupted"),
                                                 ("SIGTERM", 143, "terminated")])
def test_interrupted_run(tmp_path, cache, moment, signame, code, word):
    # simulating: long enough (10^7 periods, a few seconds) that progress is shown (after 1 s)
    # and the signal arrives while the run is under way; writing: the shipped run (10^5
    # periods), whose 10^4 samples per controller take as long to write and draw as the
    # long run's 2 10^4, so the signal still arrives with a file half written
    text = PAPER if moment == "writing" else \
        edit(edit(PAPER, "duration = 10.0", "duration = 1000.0"), "record_every = 10 ", "record_every = 500")
    (tmp_path / "long.toml").write_text(text)
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "nsctrl.sim", "long.toml", "--out", "out"],
                         cwd=tmp_path, env=env_with(cache), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, preexec_fn=_default_sigint)
    err = bytearray()

    def read_stderr():  # as it comes: the progress line has no newline
        while chunk := os.read(p.stderr.fileno(), 4096):
            err.extend(chunk)

    reader = threading.Thread(target=read_stderr)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while True:
            assert p.poll() is None, f"the run ended before the signal: {bytes(err)!r}"
            assert time.monotonic() < deadline, "no progress within 120 s"
            if moment == "simulating" and b"%" in err:  # the first progress line
                break
            if moment == "writing" and (out / "pid_responses.png").exists() \
                    and any(out.glob(".*.tmp")):  # a figure or result file half written
                break
            time.sleep(0.002)
        p.send_signal(getattr(signal, signame))
        rc = p.wait(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
        reader.join(timeout=60)
    stderr = err.decode()
    assert rc == code, stderr
    assert "Traceback" not in stderr
    # progress lines start with "\r"; the message is the one other line, a line of its own
    messages = [ln for ln in stderr.split("\n") if ln and not ln.startswith("\r")]
    assert messages == [f"{PROG}: {word}"], stderr
    assert stderr.endswith(f"\n{PROG}: {word}\n") or stderr == f"{PROG}: {word}\n"
    names = assert_outputs_complete(out)
    assert not list(tmp_path.rglob("*.tmp"))
    if moment == "simulating":
        assert names == []  # results are written only after every run is done
    else:
        assert {"pid.npz", "pid.csv", "nso.npz", "nso.csv", "pid_responses.png"} <= set(names)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    from nsctrl.io import atomic_path, write_csv, write_json, write_npz

    target = tmp_path / "r.csv"
    write_csv(target, {"t": np.arange(3.0), "q": np.ones((3, 2))})
    before = target.read_bytes()
    assert before.splitlines()[0] == b"t,q1,q2"
    for exc in (RuntimeError("crash"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), atomic_path(target) as tmp:
            tmp.write_bytes(b"half a fi")
            raise exc
        assert target.read_bytes() == before
        assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]
    # results get the permissions of an ordinary new file, not mkstemp's 0600
    old = os.umask(0o022)
    try:
        write_npz(tmp_path / "a.npz", {"t": np.arange(3.0)})
        write_json(tmp_path / "a.json", {"a": 1})
        write_csv(tmp_path / "b.csv", {"t": np.arange(3.0)})
    finally:
        os.umask(old)
    for name in ("a.npz", "a.json", "b.csv"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644, name


# --------------------------------------------------------------------------
# 4. Build faults
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_no_c_compiler(tmp_path):
    cache = tmp_path / "cache"
    r = cli("paper", "--no-plots", "--out", "out", cwd=tmp_path, cache=cache, CC="/nonexistent/cc")
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert line == (f"{PROG}: build error: C compiler '/nonexistent/cc' not found: install one "
                    "(e.g. `apt-get install gcc`) or set CC to its path")
    assert not (tmp_path / "out").exists()
    r = python(API_LOAD, cwd=tmp_path, cache=cache, CC="/nonexistent/cc")
    assert r.returncode == 3, r.stderr
    assert "set CC to its path" in r.stdout and r.stderr == ""
    assert not list(cache.rglob("*.so"))


@pytest.mark.slow
def test_compiler_error(tmp_path):
    cc = tmp_path / "broken-cc"
    cc.write_text('#!/bin/sh\necho "error: simulated failure" >&2\nexit 1\n')
    cc.chmod(0o755)
    cache = tmp_path / "cache"
    r = cli("paper", "--no-plots", "--out", "out", cwd=tmp_path, cache=cache, CC=cc)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert line.startswith(f"{PROG}: build error: compiling the {P4} library failed: "
                           f"error: simulated failure; fix: set CC to a working C compiler "
                           f"(now '{cc}') and check NSCTRL_CFLAGS"), line
    assert "(command: " in line
    assert not (tmp_path / "out").exists()
    r = python(API_LOAD, cwd=tmp_path, cache=cache, CC=cc)
    assert r.returncode == 3 and "error: simulated failure" in r.stdout
    # nothing half-built left in the cache
    assert [p.name for p in cache.rglob("*") if p.is_file()] == [".lock"]


@pytest.mark.slow
def test_unwritable_cache_directory(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    cache = blocker / "cache"
    r = cli("paper", "--no-plots", "--out", "out", cwd=tmp_path, cache=cache)
    assert r.returncode == 2
    line = one_line(r.stderr)
    assert re.fullmatch(rf"{re.escape(PROG)}: build error: cache directory "
                        rf"{re.escape(str(cache))}/{P4}-[0-9a-f]+ is not writable \(Not a directory\); "
                        r"set NSCTRL_CACHE_DIR to a writable directory", line), line
    r = python(API_LOAD, cwd=tmp_path, cache=cache)
    assert r.returncode == 3 and "NSCTRL_CACHE_DIR" in r.stdout and str(cache) in r.stdout


def test_cache_directory_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("NSCTRL_CACHE_DIR", str(tmp_path / "c"))
    assert build.cache_dir() == tmp_path / "c"
    assert build.library_path(P4).parent.parent == tmp_path / "c"


@pytest.fixture
def stale_generated(tmp_path, monkeypatch):
    """A copy of generated/ with one byte of the 4-link arm's C changed, as nsctrl.build's generated_dir."""
    gen = tmp_path / "generated"
    shutil.copytree(build.generated_dir(), gen, ignore=shutil.ignore_patterns("__pycache__"))
    c = gen / f"nsctrl_{P4}.c"
    data = bytearray(c.read_bytes())
    data[len(data) // 2] ^= 0x01
    c.write_bytes(bytes(data))
    build.load.cache_clear()
    monkeypatch.setattr(build, "generated_dir", lambda: gen)
    yield gen
    monkeypatch.undo()
    build.load.cache_clear()


def test_stale_generated(stale_generated):
    c = stale_generated / f"nsctrl_{P4}.c"
    with pytest.raises(BuildError) as e:
        nsctrl.Robot.paper()
    assert str(e.value) == (f"{c} does not match its manifest (edited by hand or stale); "
                            f"{build.SHIPPED_HINT}")
    c.unlink()
    with pytest.raises(BuildError, match=rf"^{re.escape(str(c))} is missing; {re.escape(build.SHIPPED_HINT)}$"):
        build.load(P4)


def test_stale_generated_cli(tmp_path, cache):
    gen = tmp_path / "generated"
    shutil.copytree(build.generated_dir(), gen, ignore=shutil.ignore_patterns("__pycache__"))
    with open(gen / f"nsctrl_{P4}.c", "ab") as f:
        f.write(b" ")
    code = ("import sys; from pathlib import Path; import nsctrl.build as b\n"
            "b.generated_dir = lambda: Path(sys.argv[1])\n"
            "from nsctrl.sim import main; sys.exit(main(sys.argv[2:]))")
    r = python(code, gen, "paper", "--no-plots", "--out", "out", cwd=tmp_path, cache=cache)
    assert r.returncode == 2
    assert one_line(r.stderr) == (f"{PROG}: build error: {gen}/nsctrl_{P4}.c does not match its "
                                  f"manifest (edited by hand or stale); {build.SHIPPED_HINT}")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_corrupted_cached_library_is_rebuilt(tmp_path):
    cache = tmp_path / "cache"
    load = "import nsctrl; print(nsctrl.Robot.paper().fk([0, 0, 0, 0]))"
    flags = unoptimised_env()  # a throw-away cache: its builds at -O0 (tests/conftest.py)
    r = python(load, cwd=tmp_path, cache=cache, **flags)
    assert r.returncode == 0, r.stderr
    (lib,) = cache.glob(f"{P4}-*/_nsctrl_{P4}*")
    lib.write_bytes(b"\x7fELF garbage " * 100)
    r = python(load, cwd=tmp_path, cache=cache, **flags)
    assert r.returncode == 0, r.stderr
    assert "0.8835" in r.stdout  # fk of the stretched arm: the rebuilt library works
    lines = compilations(cache)
    assert len(lines) == 2, lines
    assert "rebuilt: the cached library could not be loaded" in lines[1]
    r = python(load, cwd=tmp_path, cache=cache, **flags)  # and now it is good again
    assert r.returncode == 0 and len(compilations(cache)) == 2


@pytest.mark.slow
def test_eight_processes_on_an_empty_cache(tmp_path):
    cache = tmp_path / "cache"
    procs = [subprocess.Popen([sys.executable, "-c", "import nsctrl; nsctrl.Robot.paper()"],
                              cwd=tmp_path, env=env_with(cache), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(8)]
    results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    assert [rc for rc, _, _ in results] == [0] * 8, [err for _, _, err in results]
    assert all(err == "" for _, _, err in results)
    assert len(compilations(cache)) == 1, compilations(cache)
    assert len(list(cache.glob(f"{P4}-*/_nsctrl_{P4}*"))) == 1
    assert not list(cache.rglob("*.tmp"))


# --------------------------------------------------------------------------
# 4b. The build in parts (derive/cparts.py, nsctrl/build.py)
# --------------------------------------------------------------------------

def shipped_robot(model_id: str) -> nsctrl.Robot:
    """The shipped robot of a model id: a planar arm of random_arm_data, the Panda or the FR3."""
    for n in range(2, 8):
        if model_id == build.planar_id(n):
            return nsctrl.Robot.planar(**random_arm_data(n, seed=2000 + n))
    for make in (nsctrl.Robot.panda, nsctrl.Robot.fr3):
        robot = make()
        if robot.model_id == model_id:
            return robot
    raise AssertionError(f"{model_id}: a shipped model this test does not know; add it")


def whole_library(model_id: str, objdir: Path):
    """The model's generated C compiled as ONE translation unit (no -DNSCTRL_PART: every
    block), with the same module.c, loop.c and registry, all at -O0 (quick to compile),
    loaded beside the build in parts: the oracle that the parts hold the same functions."""
    jobs = [([a for a in cmd if a not in ("-O1", "-O2", "-O3")] + ["-O0"], obj)
            for cmd, obj in build.compile_jobs(model_id, objdir)
            if not any(a.startswith("-DNSCTRL_PART=") for a in cmd)]
    include = [f"-I{d}" for d in build.include_dirs(model_id)]
    jobs.append(([*build.compiler(), *build.BASE_CFLAGS, *include, "-O0", "-c",
                  str(build.sources(model_id)[0])], objdir / "whole.o"))
    so = objdir / f"_nsctrl_{model_id}.so"
    for cmd in [[*cmd, "-o", str(obj)] for cmd, obj in jobs] + [
            [*build.compiler(), "-shared", *(str(obj) for _, obj in jobs), "-lm", "-o", str(so)]]:
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
    spec = importlib.util.spec_from_file_location(f"_nsctrl_{model_id}", so)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def function_inputs(man: dict, name: str, p: np.ndarray, rng) -> list[np.ndarray]:
    """Seeded inputs of a generated function: the robot's p, dt = 1 ms, everything else
    uniform in [0.1, 0.6] (angles in rad, rates in rad/s, gains and states in their units)."""
    out = []
    for arg, shape in man["functions"][name]["inputs"]:
        size = int(np.prod(shape))
        out.append(p if arg == "p" else np.array([1e-3]) if arg == "dt"
                   else rng.uniform(0.1, 0.6, size))
    return out


def calls_of_every_part(robot: nsctrl.Robot, library, seed: int = 7):
    """(part, function, outputs) of every function of every part of the model's manifest,
    called in ``library`` (``robot.lib`` or an extension module) at seeded inputs."""
    man, rng = robot.manifest, np.random.default_rng(seed)
    for k, part in enumerate(man["parts"]):
        for name in part["functions"]:
            out = library.function(name)(*function_inputs(man, name, robot.p, rng))
            yield k, name, out if isinstance(out, tuple) else (out,)


@pytest.mark.parametrize("model_id", build.shipped_models())
def test_every_part_of_every_shipped_library_loads_and_runs(model_id):
    robot = shipped_robot(model_id)  # loads the build in parts (the dynamic loader resolves
    man = robot.manifest             # every symbol at import: a part calling into another fails)
    assert 2 < len(man["parts"]) <= cparts.HOT_PARTS + cparts.COLD_PARTS + cparts.ONCE_PARTS and sorted(f for p in man["parts"] for f in p["functions"]) == sorted(man["functions"])
    for k, name, out in calls_of_every_part(robot, robot.lib):
        sizes = [int(np.prod(shape)) for _, shape in man["functions"][name]["outputs"]]
        assert [np.size(o) for o in out] == sizes, (k, name)
        assert all(np.all(np.isfinite(o)) for o in out), (k, name, out)


@pytest.mark.slow
@pytest.mark.parametrize("model_id", [build.planar_id(2), build.planar_id(6), "urdf7_5abff9f28e5e"],
                         ids=["planar2", "planar6", "panda"])  # inlined and called tpid_rk4
def test_the_parts_match_the_whole_file(model_id, tmp_path):
    robot = shipped_robot(model_id)
    whole = whole_library(model_id, tmp_path)
    got, want = calls_of_every_part(robot, robot.lib), calls_of_every_part(robot, whole)
    for (k, name, g), (_, _, w) in zip(got, want, strict=True):
        for a, b in zip(g, w, strict=True):
            # the same C at other -O levels: no -ffast-math, so no reassociation; a few ulps
            # allowed for the compiler's choice of instructions
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * (1 + np.abs(b).max()),
                                       err_msg=f"part {k}: {name}")


@pytest.mark.parametrize("model_id", build.shipped_models())
def test_shipped_parts_keep_each_caller_with_what_it_calls(model_id):
    """generated/: every function in one part with the functions it calls (the 7-joint arms'
    tpid_rk4 calls tpid_f, the RK4 step its forward dynamics)."""
    man = build.manifest(model_id)
    code = (build.generated_dir() / f"nsctrl_{model_id}.c").read_text()
    blocks = cparts.split_blocks(code, man["prefix"], list(man["functions"]))[3]
    cparts.check_parts(blocks, man["parts"])
    if "tpid_f" in cparts.calls(blocks)["tpid_rk4"]:
        (part,) = [p for p in man["parts"] if "tpid_rk4" in p["functions"]]
        assert "tpid_f" in part["functions"]


BLOCKS = [  # CasADi's block shape: a static function, then the exported one calling it
    ("a", "static int casadi_f0(void) {\n}\nint a(void) { return casadi_f0(); }\n"),
    ("b_step", "static int casadi_f1(void) {\n}\nint b(void) { return casadi_f1(); }\n"),
    ("c", "static int casadi_f2(void) {\n  if (casadi_f0()) return 1;\n}\n"),
    ("d", "static int casadi_f3(void) {\n}\n\n\n\n\n"),
]


def test_plan_puts_a_caller_in_its_callees_part():
    assert cparts.calls(BLOCKS) == {"a": set(), "b_step": set(), "c": {"a"}, "d": set()}
    parts = cparts.plan(BLOCKS)
    cold = [p["functions"] for p in parts if p["opt"] == cparts.COLD_OPT]
    assert [p["functions"] for p in parts if p["opt"] == cparts.HOT_OPT] == [["b_step"]]
    assert sorted(cold) == [["a", "c"], ["d"]]
    cparts.check_parts(BLOCKS, parts)
    split = [{"opt": "-O1", "functions": ["a", "b_step", "d"]}, {"opt": "-O1", "functions": ["c"]}]
    with pytest.raises(ValueError, match=r"^c \(part 1\) calls a \(part 0\): they must be in one part$"):
        cparts.check_parts(BLOCKS, split)
    with pytest.raises(ValueError, match=r"calls \['casadi_f9'\], which no block defines"):
        cparts.calls([*BLOCKS, ("e", "int e(void) { return casadi_f9(); }\n")])


def test_derive_sources_are_every_module_of_the_generator():
    """What the cached models are keyed by (ident.source_hash) covers all of derive/."""
    modules = {p.name for p in ident.derive_dir().glob("*.py")} - {"__init__.py", "__main__.py"}
    assert sorted(ident.DERIVE_SOURCES) == sorted(modules)


# --------------------------------------------------------------------------
# 5. Packaging: a non-editable install runs from any directory
# --------------------------------------------------------------------------

@pytest.mark.slow
def test_non_editable_install_runs_from_anywhere(tmp_path, request):
    """pip install (not editable) of the checkout into a folder of its own, then the package
    from a directory outside the checkout: everything it uses comes from the installed copy.
    The install is of the session's wheel of the checkout (tests/conftest.py), which is what
    ``pip install <checkout>`` builds and installs; building it needs setuptools and wheel."""
    for module in ("setuptools", "wheel"):
        if importlib.util.find_spec(module) is None:
            pytest.fail(f"{module} is not installed in {sys.prefix}: the Makefile's set-up must "
                        "install the build requirements (pip install 'setuptools>=68' wheel)")
    assert tuple(map(int, version("setuptools").split(".")[:2])) >= (68, 0)
    wheel = request.getfixturevalue("wheel")
    site, elsewhere = tmp_path / "site", tmp_path / "elsewhere"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--no-index", "--disable-pip-version-check", "--target", str(site),
                        str(wheel)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    elsewhere.mkdir()
    cache = tmp_path / "cache"  # empty: the shipped C is compiled from the installed copy
    where = ("import sys, nsctrl, nsctrl.build as b, nsctrl.plots\n"
             "print(nsctrl.__file__); print(b.generated_dir()); print(b.csrc_dir())\n"
             "print(*[p for p in sys.path if p], sep='\\n')")
    r = python(where, cwd=elsewhere, cache=cache, PYTHONPATH=site)
    assert r.returncode == 0, r.stderr
    package, generated, csrc, *path = map(lambda p: Path(p).resolve(), r.stdout.splitlines())
    for p in (package, generated, csrc):
        assert p.is_relative_to(site.resolve()), p
    venv = Path(sys.prefix).resolve()  # may lie inside the checkout (.venv)
    assert not [p for p in path if p.is_relative_to(REPO) and not p.is_relative_to(venv)], path
    r = cli("paper", "--controller", "pid", "--no-plots", "--out", "out", cwd=elsewhere,
            cache=cache, PYTHONPATH=site)
    assert r.returncode == 0, r.stderr
    with np.load(elsewhere / "out" / "pid.npz") as d:
        assert d["t"][-1] == pytest.approx(10.0)
    assert len(compilations(cache)) == 1


# --------------------------------------------------------------------------
# 6. Determinism: the same scenario twice gives the same bytes
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_two_runs_give_identical_files(tmp_path, cache):
    for out, seed in (("a", "1"), ("b", "2")):
        r = cli("paper", "--controller", "both", "--no-plots", "--out", out, cwd=tmp_path,
                cache=cache, PYTHONHASHSEED=seed)
        assert r.returncode == 0, r.stderr
    for name in ("pid.npz", "nso.npz", "pid.csv", "nso.csv"):
        a, b = (tmp_path / "a" / name).read_bytes(), (tmp_path / "b" / name).read_bytes()
        assert len(a) > 1000 and a == b, name
