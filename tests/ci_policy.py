"""What a green run means: in CI (``CI=true``) nothing is skipped silently.

* :func:`require` gets an optional part of the suite (a Python module or a program):
  outside CI a missing part skips the tests that need it (with the part's name and how
  to install it); in CI it fails them, naming the part, since the CI set-up
  (``.ci/run``, ``.ci/setup.d/``) installs every part.
* :class:`Policy` (registered by ``tests/conftest.py``) fails a CI run in which any test
  was skipped, xfailed or deselected, unless its node id is in ``tests/allowed_skips.toml``
  (the one place that lists allowed skips, each with its reason), and a CI run that
  collected no test (pytest's exit 5) or whose collection failed.
"""

from __future__ import annotations

import importlib
import os
import shutil
import tomllib
from pathlib import Path

import pytest

ALLOWED = Path(__file__).with_name("allowed_skips.toml")


def in_ci() -> bool:
    """True when the environment says CI (``CI`` = true / 1 / yes, as GitHub and GitLab set it)."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def missing(part: str, why: str) -> None:
    """Skip (outside CI) or fail (in CI) the current test or module: ``part`` is missing."""
    msg = f"missing part of the test set-up: {part} ({why})"
    if in_ci():
        pytest.fail(msg + "; CI installs it (.ci/run): the set-up is broken", pytrace=False)
    pytest.skip(msg, allow_module_level=True)


def require(module: str, part: str | None = None, install: str = "pip install -e '.[test]'"):
    """The imported ``module``, or skip/fail (see :func:`missing`) naming ``part``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        missing(part or module, f"import {module}: {exc}; install with {install}")


def require_program(name: str, install: str) -> str:
    """The path of the program ``name`` on PATH, or skip/fail naming it."""
    found = shutil.which(name)
    if found is None:
        missing(name, f"not on PATH; install with {install}")
    return found


def allowed_skips(path: Path = ALLOWED) -> dict[str, str]:
    """{node id (or node-id prefix): reason} from ``tests/allowed_skips.toml``."""
    data = tomllib.loads(path.read_text()) if path.is_file() else {}
    out = {}
    for i, entry in enumerate(data.get("skip", [])):
        if set(entry) != {"test", "reason"} or not str(entry["reason"]).strip():
            raise pytest.UsageError(f"{path}: skip[{i}] needs exactly `test` and a non-empty `reason`")
        out[str(entry["test"])] = str(entry["reason"])
    return out


class Policy:
    """The pytest plugin: collects skips and deselections; in CI turns them into a failure."""

    KEY = "nsctrl_ci_policy_deselected"

    def __init__(self, allowed: dict[str, str], enforce: bool):
        self.allowed, self.enforce = allowed, enforce
        self.bad: list[tuple[str, str]] = []  # (node id, what happened)

    def _is_allowed(self, nodeid: str) -> bool:
        return any(nodeid == a or nodeid.startswith(a + "[") or nodeid.startswith(a + "::")
                   for a in self.allowed)

    def _note(self, nodeid: str, what: str) -> None:
        if not self._is_allowed(nodeid):
            self.bad.append((nodeid, what))

    def pytest_deselected(self, items):
        for item in items:
            self._note(item.nodeid, "deselected")

    # pytest-xdist (``make test`` runs the suite on every core): a worker's deselections are
    # not sent to the controller, which alone decides the exit status; each worker hands
    # its own list over when it finishes (xdist's ``workeroutput``), and the controller
    # adds it to its own. Skips reach the controller as reports and are noted there.
    @pytest.hookimpl(trylast=True)
    def pytest_sessionfinish(self, session, exitstatus):
        worker = getattr(session.config, "workeroutput", None)
        if worker is not None:
            worker[self.KEY] = [list(b) for b in self.bad if b[1] == "deselected"]
            return
        if not self.enforce:
            return
        if exitstatus == pytest.ExitCode.NO_TESTS_COLLECTED or (self.bad and exitstatus == 0):
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    @pytest.hookimpl(optionalhook=True)
    def pytest_testnodedown(self, node, error):
        for nodeid, what in getattr(node, "workeroutput", {}).get(self.KEY, []):
            if (nodeid, what) not in self.bad:  # every worker collects (and deselects) all
                self.bad.append((nodeid, what))

    def pytest_runtest_logreport(self, report):
        if report.skipped:
            kind = "xfailed" if hasattr(report, "wasxfail") else "skipped"
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
            self._note(report.nodeid, f"{kind}: {reason}")

    def pytest_collectreport(self, report):
        if report.skipped:  # a whole module skipped at collection
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
            self._note(report.nodeid, f"skipped at collection: {reason}")

    def pytest_terminal_summary(self, terminalreporter, exitstatus):
        if not self.enforce:
            return
        tr = terminalreporter
        if exitstatus == pytest.ExitCode.NO_TESTS_COLLECTED:
            tr.write_line("CI policy: no test was collected: a failure in CI", red=True)
        if self.bad:
            tr.section("CI policy: skipped or deselected tests fail in CI", red=True)
            for nodeid, what in self.bad:
                tr.write_line(f"{nodeid}: {what}")
            tr.write_line(f"(allowed only when listed with a reason in {ALLOWED.name})")
