"""The docstrings the API reference is built from (``make docs``): every public callable
``import nsctrl`` offers, and every public method of its classes, documents each of its
parameters in a numpydoc ``Parameters`` section (a class documents its constructor's, a
dataclass may document its fields under ``Attributes``), as python-control's docstrings
test does, so the reference cannot fall behind the code.
"""

from __future__ import annotations

import inspect
import logging

import pytest

import nsctrl
from ci_policy import require

griffe = require("griffe", "griffe (mkdocstrings-python, docs extra)")

SECTIONS = ("parameters", "other_parameters", "attributes")


def documented(obj) -> tuple[str, set[str]]:
    """(docstring, the names it documents under Parameters / Other Parameters / Attributes)."""
    doc = inspect.getdoc(obj) or ""
    logging.disable(logging.WARNING)  # griffe warns on each section it cannot read
    try:
        sections = griffe.Docstring(doc, lineno=1).parse("numpy")
    finally:
        logging.disable(logging.NOTSET)
    kinds = {getattr(griffe.DocstringSectionKind, k) for k in SECTIONS}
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
            if obj.__init__ is not object.__init__:
                yield f"nsctrl.{name}", obj.__init__, obj  # the class documents its constructor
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
    params = [p for p in inspect.signature(func).parameters.values()
              if p.name not in ("self", "cls")]
    doc, names = documented(holder)
    assert doc, f"{qualname} has no docstring"
    missing = [p.name for p in params if p.name not in names]
    assert not missing, f"{qualname}: parameters {missing} missing from its docstring"


def test_the_walk_finds_the_api():
    # the names the README's quick start uses are among those checked
    names = {c[0] for c in CALLABLES}
    assert {"nsctrl.Robot.from_urdf", "nsctrl.Robot.R", "nsctrl.simulate",
            "nsctrl.Controller.step", "nsctrl.Controller.period"} <= names
