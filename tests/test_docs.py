"""The documentation site and the docstrings it is built from.

* ``make docs`` (mkdocs build --strict: every warning is an error) builds the site; a
  headless Chromium opens it and finds the ``nsctrl.Robot`` page with its methods, and
  the front page with the README's two commands.
* Every public callable of the API ``import nsctrl`` offers (and every public method of
  its classes) documents each of its parameters in a numpydoc ``Parameters`` section
  (dataclasses may document fields under ``Attributes``), as python-control's
  docstrings test does, so the reference cannot fall behind the code.
"""

from __future__ import annotations

import inspect
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

import nsctrl

ROOT = Path(__file__).resolve().parent.parent

griffe = pytest.importorskip("griffe") if not os.environ.get("CI") else __import__("griffe")


# -- docstrings ------------------------------------------------------------------------
def documented(obj) -> tuple[str, set[str]]:
    """(docstring, names it documents under Parameters / Other Parameters / Attributes)."""
    doc = inspect.getdoc(obj) or ""
    logging.disable(logging.WARNING)  # griffe warns on every section it cannot read
    try:
        sections = griffe.Docstring(doc, lineno=1).parse("numpy")
    finally:
        logging.disable(logging.NOTSET)
    kinds = {griffe.DocstringSectionKind.parameters, griffe.DocstringSectionKind.other_parameters,
             griffe.DocstringSectionKind.attributes}
    names = set()
    for section in sections:
        if section.kind in kinds:
            for item in section.value:
                names.update(n.strip().lstrip("*") for n in item.name.split(","))
    return doc, names


def public_callables():
    """(qualified name, callable, the object whose docstring documents its parameters)."""
    for name in nsctrl.__all__:
        obj = getattr(nsctrl, name)
        if inspect.isclass(obj):
            if issubclass(obj, BaseException):
                continue
            yield f"nsctrl.{name}", obj.__init__, obj  # the class docstring documents __init__
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                func = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
                if inspect.isfunction(func):
                    yield f"nsctrl.{name}.{attr}", func, func
        elif callable(obj):
            yield f"nsctrl.{name}", obj, obj


CALLABLES = sorted(public_callables(), key=lambda c: c[0])


@pytest.mark.parametrize("qualname, func, holder", CALLABLES, ids=[c[0] for c in CALLABLES])
def test_every_parameter_of_the_public_api_is_documented(qualname, func, holder):
    if func is object.__init__:
        return
    params = [p for p in inspect.signature(func).parameters.values()
              if p.name not in ("self", "cls")]
    doc, names = documented(holder)
    assert doc, f"{qualname} has no docstring"
    missing = [p.name for p in params if p.name not in names]
    assert not missing, f"{qualname}: parameters {missing} missing from its docstring"


def test_the_api_is_not_empty():
    # the walk above found the classes and functions the README's quick start uses
    names = {c[0] for c in CALLABLES}
    assert {"nsctrl.Robot.from_urdf", "nsctrl.Robot.R", "nsctrl.simulate",
            "nsctrl.Controller.step"} <= names


# -- the site --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(out)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.mark.slow
def test_the_site_builds_with_every_module_and_exported_name(site):
    api = {p.stem for p in (site / "api").glob("*.html")}
    assert {"nsctrl.Robot", "nsctrl.simulate", "nsctrl.Controller"} <= api
    assert any(a.startswith("nsctrl.study") for a in api)
    text = (site / "index.html").read_text()
    assert "make sim" in text and "make test" in text


@pytest.mark.slow
def test_the_robot_page_shows_its_methods_in_a_browser(site):
    sys.path.insert(0, str(Path(__file__).parent))
    from browser import Browser, chromium
    exe, reason = chromium()
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail(f"chromium is needed for the site test: {reason}")
        pytest.skip(reason)
    with Browser(exe, width=1200, height=900) as b:
        b.open((site / "api" / "nsctrl.Robot.html").as_uri(), wait=1.0)
        title = b.evaluate("document.querySelector('h1').textContent")
        methods = b.evaluate(
            "Array.from(document.querySelectorAll('h2[id], h3[id]')).map(e => e.id)")
        assert "nsctrl.Robot" in title
        short = {m.rsplit(".", 1)[-1] for m in methods if ".Robot." in m}
        assert {"from_urdf", "panda", "R", "S", "g", "J", "forward_dynamics"} <= short, methods
        assert not b.errors(), b.errors()
        offsite = [u for u in b.requested_urls() if not u.startswith(("file:", "data:"))]
        assert not offsite, offsite  # the site works offline
        b.open((site / "index.html").as_uri(), wait=1.0)
        links = b.evaluate("Array.from(document.querySelectorAll('nav a')).map(a => a.textContent.trim())")
        assert any("nsctrl.Robot" in a for a in links), links
