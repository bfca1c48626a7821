"""The CI policy (tests/ci_policy.py) on small suites run in a child pytest: with CI=true a
skip, an xfail, a deselection, a missing part or an empty collection fails the run; an
allowed skip does not; outside CI skips are reported and the run passes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent

CONFTEST = """
from ci_policy import Policy, allowed_skips, in_ci
from pathlib import Path

def pytest_configure(config):
    config.pluginmanager.register(
        Policy(allowed_skips(Path(__file__).with_name("allowed.toml")), enforce=in_ci()), "policy")
"""

SUITE = """
import pytest
from ci_policy import require

def test_passes():
    assert 1 + 1 == 2

def test_skips():
    pytest.skip("not here")

def test_needs_a_part():
    require("no_such_module_nsctrl", part="the Nosuch simulator")
"""


def run(tmp_path: Path, suite: str, ci: bool, *args: str, allowed: str = "skip = []") -> subprocess.CompletedProcess:
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "allowed.toml").write_text(allowed)
    (tmp_path / "test_suite.py").write_text(suite)
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = str(HERE)
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # the policy needs no plugin; a faster start
    if ci:
        env["CI"] = "true"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs",
                           str(tmp_path), *args], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120)


def test_outside_ci_skips_pass_and_name_the_part(tmp_path):
    r = run(tmp_path, SUITE, ci=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 passed, 2 skipped" in r.stdout and "the Nosuch simulator" in r.stdout


def test_in_ci_a_missing_part_fails_naming_it_and_a_skip_fails_the_run(tmp_path):
    r = run(tmp_path, SUITE, ci=True)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 failed, 1 passed, 1 skipped" in r.stdout
    assert "missing part of the test set-up: the Nosuch simulator" in r.stdout
    assert "CI policy: skipped or deselected tests fail in CI" in r.stdout
    assert "test_suite.py::test_skips: skipped" in r.stdout


def test_in_ci_an_allowed_skip_passes(tmp_path):
    suite = SUITE.split("def test_needs_a_part")[0]
    allowed = '[[skip]]\ntest = "test_suite.py::test_skips"\nreason = "a reason"\n'
    r = run(tmp_path, suite, True, allowed=allowed)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 passed, 1 skipped" in r.stdout and "CI policy" not in r.stdout


def test_in_ci_a_deselection_fails(tmp_path):
    suite = SUITE.split("def test_skips")[0] + "def test_other():\n    pass\n"
    assert run(tmp_path, suite, False, "-k", "passes").returncode == 0
    r = run(tmp_path, suite, True, "-k", "passes")
    assert r.returncode == 1 and "test_suite.py::test_other: deselected" in r.stdout, r.stdout


def test_in_ci_a_module_skipped_at_collection_and_an_xfail_fail(tmp_path):
    suite = ("import pytest\npytest.importorskip('no_such_module_nsctrl')\n"
             "def test_never():\n    pass\n")
    r = run(tmp_path, suite, True)
    assert r.returncode == 1 and "skipped at collection" in r.stdout, r.stdout
    suite = "import pytest\n@pytest.mark.xfail\ndef test_x():\n    assert False\n"
    r = run(tmp_path, suite, True)
    assert r.returncode == 1 and "xfailed" in r.stdout, r.stdout


def test_in_ci_no_tests_fails(tmp_path):
    r = run(tmp_path, "x = 1\n", True)
    assert r.returncode != 0 and "no test was collected" in r.stdout, r.stdout


def test_bad_allow_list_is_a_usage_error(tmp_path):
    r = run(tmp_path, SUITE, True, allowed='[[skip]]\ntest = "x"\n')
    assert r.returncode == 4 and "non-empty `reason`" in r.stderr, r.stdout + r.stderr


def test_the_suites_allow_list_is_valid():
    from ci_policy import allowed_skips

    assert isinstance(allowed_skips(), dict)


XDIST = ("-p", "xdist", "-n", "2")  # as `make test` runs the suite: on two worker processes


def test_on_xdist_workers_a_deselection_a_skip_and_a_missing_part_still_fail(tmp_path):
    suite = SUITE + "def test_other():\n    pass\n"
    r = run(tmp_path, suite, True, *XDIST, "-k", "not other")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "test_suite.py::test_other: deselected" in r.stdout, r.stdout
    assert "test_suite.py::test_skips: skipped" in r.stdout, r.stdout
    assert "missing part of the test set-up: the Nosuch simulator" in r.stdout, r.stdout
    assert r.stdout.count("test_suite.py::test_other: deselected") == 1, r.stdout  # once, not per worker


def test_on_xdist_workers_a_clean_run_passes_and_a_collection_skip_fails(tmp_path):
    r = run(tmp_path, SUITE.split("def test_skips")[0], True, *XDIST)
    assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout + r.stderr
    suite = "import pytest\npytest.importorskip('no_such_module_nsctrl')\ndef test_never():\n    pass\n"
    r = run(tmp_path, suite, True, *XDIST)
    assert r.returncode != 0 and "skipped at collection" in r.stdout, r.stdout + r.stderr


def test_an_xdist_group_runs_on_one_worker(tmp_path):
    """tests/test_franka.py relies on it: its servers all bind 127.0.0.1:1337, so its tests
    must never run at once (pytest-xdist < 3.9 ignored the group under pytest 9.2)."""
    out = tmp_path / "workers"
    out.mkdir()
    suite = ("import os, pathlib, pytest\npytestmark = pytest.mark.xdist_group('one-port')\n"
             "@pytest.mark.parametrize('i', range(6))\ndef test_i(i):\n"
             f"    (pathlib.Path({str(out)!r}) / f'{{i}}.worker').write_text(\n"
             "        os.environ['PYTEST_XDIST_WORKER'])\n")
    r = run(tmp_path, suite, True, *XDIST, "--dist", "loadgroup")
    assert r.returncode == 0 and "6 passed" in r.stdout, r.stdout + r.stderr
    workers = [p.read_text() for p in out.glob("*.worker")]
    assert len(workers) == 6 and len(set(workers)) == 1, workers


MACHINE_CONFTEST = """
import xdist_machine

def pytest_configure(config):
    xdist_machine.register(config)
"""


def test_exclusive_tests_run_first_alone_as_one_block_and_the_others_in_parallel(tmp_path):
    """tests/xdist_machine.py: under -n 2, no other test overlaps an ``exclusive`` one (the
    Franka runs); two exclusive tests of one group run as one block, with no test between
    them; they run first although they are collected last; the other tests do overlap each
    other; the workers get one BLAS thread; the run's lock files are gone afterwards."""
    out, tmp = tmp_path / "spans", tmp_path / "tmp"
    out.mkdir()
    tmp.mkdir()
    record = (f"import json, os, pathlib, time, pytest\nOUT = pathlib.Path({str(out)!r})\n"
              "def span(name, seconds):\n    t0 = time.monotonic(); time.sleep(seconds)\n"
              "    (OUT / name).write_text(json.dumps([t0, time.monotonic(),"
              " os.environ.get('OPENBLAS_NUM_THREADS')]))\n")
    suite = record + "".join(f"def test_n{i}():\n    span('n{i}', 0.3)\n" for i in range(10))
    suite += "".join(f"@pytest.mark.exclusive\n@pytest.mark.xdist_group('rt')\ndef test_x{i}():\n"
                     f"    span('x{i}', {t})\n" for i, t in ((1, 2.0), (2, 0.3)))  # collected last;
    # x1 long enough for the other worker to be up and waiting when it ends
    (tmp_path / "conftest.py").write_text(MACHINE_CONFTEST)
    (tmp_path / "test_suite.py").write_text(suite)
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "OPENBLAS_NUM_THREADS")}
    env.update(PYTHONPATH=str(HERE), PYTEST_DISABLE_PLUGIN_AUTOLOAD="1", TMPDIR=str(tmp))
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p",
                        "xdist", "-n", "2", "--dist", "loadgroup", str(tmp_path)], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "12 passed" in r.stdout, r.stdout + r.stderr
    spans = {p.name: json.loads(p.read_text()) for p in out.iterdir()}
    (x0, _, _), (_, x1, _) = spans.pop("x1"), spans.pop("x2")
    assert all(b <= x0 or a >= x1 for a, b, _ in spans.values()), spans  # none within the block
    assert sum(a < x0 for a, _, _ in spans.values()) <= 1, spans  # the block first (one test
    # may start on the other worker before it takes the lock)
    normal = sorted(spans.values())
    assert any(normal[i + 1][0] < normal[i][1] for i in range(len(normal) - 1))  # parallel
    assert {threads for *_, threads in spans.values()} == {"1"}
    assert not list(tmp.glob("nsctrl-xdist-*")), list(tmp.iterdir())


class _Item:
    def __init__(self, exclusive: bool):
        self.exclusive = exclusive

    def get_closest_marker(self, name):
        return object() if name == "exclusive" and self.exclusive else None


def _machine_is_free(path) -> bool:
    """Whether another test could take its shared lock now (a non-blocking try)."""
    import fcntl

    with open(path, "a+") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        fcntl.flock(f, fcntl.LOCK_UN)
        return True


def test_consecutive_exclusive_tests_hold_the_machine_between_them(tmp_path, monkeypatch):
    """The block, deterministically (the timing test above catches its absence only when the
    other worker wins the race for the lock): between two exclusive tests the machine stays
    locked, after the last one it is free."""
    import tempfile

    import xdist_machine

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plugin = xdist_machine.Exclusive("t")
    machine = xdist_machine.lock_files("t")[1]
    x1, x2, n = _Item(True), _Item(True), _Item(False)

    def protocol(item, nextitem, during):
        gen = plugin.pytest_runtest_protocol(item, nextitem)
        next(gen)
        assert _machine_is_free(machine) is during
        with pytest.raises(StopIteration):
            gen.send(None)

    protocol(x1, x2, during=False)
    assert not _machine_is_free(machine)  # between x1 and x2
    protocol(x2, n, during=False)
    assert _machine_is_free(machine)
    protocol(n, None, during=True)  # a shared lock leaves the machine to other shared ones
    protocol(x1, None, during=False)
    assert _machine_is_free(machine)


class _Marked:
    def __init__(self, name, *marks):
        self.name, self.marks = name, marks

    def get_closest_marker(self, name):
        return object() if name in self.marks else None


def test_the_order_under_xdist():
    """Exclusive tests first, then SHORT_FIRST short tests of no group (the other worker's
    first units), then the slow ones, then the rest, each in collection order."""
    import xdist_machine

    items = [_Marked("a"), _Marked("s1", "slow"), _Marked("g", "xdist_group"), _Marked("b"),
             _Marked("x1", "exclusive"), _Marked("c"), _Marked("s2", "slow"), _Marked("d"),
             _Marked("e"), _Marked("f"), _Marked("x2", "exclusive")]
    assert xdist_machine.SHORT_FIRST == 4
    xdist_machine.order(items)
    assert [i.name for i in items] == ["x1", "x2", "a", "b", "c", "d", "s1", "s2", "g", "e", "f"]
