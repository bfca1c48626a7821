"""The one reader of nsctrl's TOML files: robot, scenario and study files alike.

A file is read into frozen dataclasses by walking its tables with :class:`Table`
(which rejects unknown keys) and reading each value with one function per kind of
value (:func:`number`, :func:`real`, :func:`integer`, :func:`flag`, :func:`text`,
:func:`vector`, :func:`per_joint`, :func:`strings`). Every problem, whether the file
cannot be read, is not TOML, has an unknown key, a wrong type, a wrong length or an
impossible value, raises :class:`ConfigError` with the one-line message
``"<file>: <field> = <value!r>: <what is wrong>"``.

Numbers read by :func:`number` may be TOML integers or floats, or strings holding an
arithmetic expression in ``pi`` such as ``"pi/3"``, ``"-pi/6"`` or ``"2*pi/3"``
(numbers, ``pi``, ``+ - * / **``, unary minus and parentheses only, :func:`eval_pi`).
Booleans are not numbers and non-finite values are rejected.

This module depends on the standard library only, so that any part of nsctrl can use it.
"""

from __future__ import annotations

import ast
import json
import math
import operator
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from typing import Any, Callable

__all__ = ["MISSING", "ConfigError", "Where", "Table", "Check", "POSITIVE", "NONNEGATIVE",
           "AT_LEAST_ONE", "RECORDERS", "eval_pi", "number", "real", "integer", "flag", "text", "vector",
           "per_joint", "strings", "array", "mapping", "flatten", "read_bytes", "read_toml", "parse_toml", "data_dir", "shipped_names",
           "is_name"]

MAX_EXPR = 200  # characters in a pi expression
BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


MISSING: Any = _Missing()
"""The value reported by a :class:`ConfigError` for a required key that is absent."""


class ConfigError(ValueError):
    """A robot, scenario or study file is unreadable or invalid.

    Parameters
    ----------
    file : str
        The file (as given, or the shipped file's name) or ``"<scenario>"`` /
        ``"<robot>"`` for a dictionary.
    field : str
        Dotted name of the offending field, e.g. ``"controllers.pid.K_D"`` or
        ``"work.K_P[1]"``; ``"<file>"`` when the file itself cannot be read or parsed.
    value : object
        The offending value (:data:`MISSING` for an absent required key).
    problem : str
        What is wrong, in a few words.
    """

    def __init__(self, file: str, field: str, value: object, problem: str):
        self.file, self.field, self.value, self.problem = file, field, value, problem
        super().__init__(f"{file}: {field} = {short_repr(value)}: {problem}")


def short_repr(value: object, limit: int = 80) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters."""
    try:
        text = repr(value)
    except Exception:  # e.g. an int too long to print
        text = f"<{type(value).__name__}>"
    text = text.replace("\n", "\\n")
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class Where:
    """Location of a value: file and dotted field name (``work.K_P[1]``)."""

    file: str
    field: str = ""

    def __truediv__(self, key: object) -> Where:
        key = str(key)
        if not BARE_KEY.fullmatch(key):  # quote as TOML does: work."K P"
            key = json.dumps(key, ensure_ascii=False)
        return Where(self.file, f"{self.field}.{key}" if self.field else key)

    def at(self, i: int) -> Where:
        return Where(self.file, f"{self.field}[{i}]")

    def error(self, value: object, problem: str) -> ConfigError:
        return ConfigError(self.file, self.field or "<file>", value, problem)


Check = tuple[Callable[[Any], bool], str]
"""A test on a value and what to say when it fails, e.g. ``(lambda x: x > 0, "must be > 0")``."""
POSITIVE: Check = (lambda x: x > 0, "must be > 0")
NONNEGATIVE: Check = (lambda x: x >= 0, "must be >= 0")
AT_LEAST_ONE: Check = (lambda x: x >= 1, "must be >= 1")

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


def eval_pi(text: str) -> float:
    """Evaluate an arithmetic expression in ``pi``.

    Parameters
    ----------
    text : str
        E.g. ``"pi/3"``, ``"-pi/6"``, ``"2*pi/3"``, ``"0.5*pi"``, ``"1.5"``. Allowed:
        int and float literals, the name ``pi``, ``+ - * / **``, unary ``-``/``+``
        and parentheses. Arithmetic is done in floats.

    Returns
    -------
    float
        The value (not checked for finiteness).

    Raises
    ------
    ValueError
        If the text is not such an expression or cannot be evaluated
        (division by zero, overflow, complex result).
    """
    if len(text) > MAX_EXPR:
        raise ValueError(f"expression longer than {MAX_EXPR} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise ValueError('not a number or an expression in pi such as "pi/3"') from None

    def value(node: ast.AST) -> float:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return _BINARY[type(node.op)](value(node.left), value(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](value(node.operand))
        raise ValueError("only numbers, pi, + - * / ** and parentheses are allowed")

    try:
        result = value(tree.body)
    except (ZeroDivisionError, OverflowError, RecursionError):
        raise ValueError("cannot be evaluated (division by zero or overflow)") from None
    if not isinstance(result, float):  # e.g. (-8)**(1/3) is complex
        raise ValueError("not a real number")
    return result


def _checked(value, x, where: Where, check: Check | None):
    if check is not None and not check[0](x):
        raise where.error(value, check[1])
    return x


def number(value: object, where: Where, check: Check | None = None) -> float:
    """A finite float from a TOML int, float or pi expression."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise where.error(value, 'expected a number or an expression in pi such as "pi/3"')
    if isinstance(value, str):
        try:
            x = eval_pi(value)
        except ValueError as e:
            raise where.error(value, str(e)) from None
    else:
        try:
            x = float(value)
        except OverflowError:
            raise where.error(value, "too large") from None
    if not math.isfinite(x):
        raise where.error(value, "must be finite")
    return _checked(value, x, where, check)


def real(value: object, where: Where, check: Check | None = None) -> float:
    """A finite float from a TOML int or float (no expressions: study grids and draws)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise where.error(value, "expected a number")
    try:
        x = float(value)
    except OverflowError:
        raise where.error(value, "too large") from None
    if not math.isfinite(x):
        raise where.error(x, "must be finite")
    return _checked(x, x, where, check)


def integer(value: object, where: Where, check: Check | None = None) -> int:
    """A TOML integer (not a bool, not a float)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise where.error(value, "expected an integer")
    return _checked(value, value, where, check)


def flag(value: object, where: Where) -> bool:
    """A TOML boolean."""
    if not isinstance(value, bool):
        raise where.error(value, "expected true or false")
    return value


def text(value: object, where: Where, choices: tuple[str, ...] | None = None,
         check: Check | None = None) -> str:
    """A string, optionally one of ``choices`` or passing ``check``."""
    if not isinstance(value, str):
        raise where.error(value, "expected a string")
    if choices is not None and value not in choices:
        raise where.error(value, f"expected one of {', '.join(map(repr, choices))}")
    return _checked(value, value, where, check)


def vector(value: object, where: Where, n: int | None = None, what: str = "one per joint",
           check: Check | None = None, item: Callable[..., Any] = number) -> tuple:
    """A list of ``n`` entries (any length if ``n`` is None), each read by ``item``."""
    if not isinstance(value, (list, tuple)):
        count = "a list" if n is None else f"a list of {n} entries ({what})"
        raise where.error(value, f"expected {count}")
    if n is not None and len(value) != n:
        raise where.error(value, f"expected {n} entries ({what}), got {len(value)}")
    return tuple(item(v, where.at(i), check=check) for i, v in enumerate(value))


def per_joint(value: object, where: Where, n: int, check: Check | None = None) -> tuple:
    """n numbers: a list of n, or one number for every joint."""
    if isinstance(value, (int, float, str)) and not isinstance(value, bool):
        return (number(value, where, check=check),) * n
    return vector(value, where, n=n, check=check)


def strings(value: object, where: Where, what: str = "name at least one",
            distinct: str = "expected distinct strings", check: Check | None = None) -> tuple:
    """A non-empty list of distinct strings, each passing ``check``."""
    if not isinstance(value, list):
        raise where.error(value, "expected a list")
    if not value:
        raise where.error(value, f"empty: {what}")
    for i, v in enumerate(value):
        if not isinstance(v, str) or value.index(v) != i:
            raise where.at(i).error(v, distinct)
        _checked(v, v, where.at(i), check)
    return tuple(value)


RECORDERS: list = []
"""Observers of the reading (:mod:`nsctrl.schema` derives the JSON Schema of the files from
what the readers ask of each table): objects with ``table(t)`` and
``read(t, key, read, required, kw)``, called for every :class:`Table` and every
:meth:`Table.get`. Empty but while a schema is generated."""


class Table:
    """A TOML table being read: rejects unknown keys, hands out checked values.

    Parameters
    ----------
    value : object
        The table (a dict; anything else is an error at ``where``).
    where : Where
        Its place in the file.
    allowed : tuple of str
        Its keys, in the order messages list them.
    """

    def __init__(self, value: object, where: Where, allowed: tuple[str, ...]):
        if not isinstance(value, dict):
            raise where.error(value, f"expected a table with keys {', '.join(allowed)}")
        for key in value:
            if key not in allowed:
                raise (where / key).error(value[key], f"unknown key (allowed: {', '.join(allowed)})")
        self.d, self.where, self.allowed = value, where, tuple(allowed)
        for recorder in RECORDERS:
            recorder.table(self)

    def __contains__(self, key: str) -> bool:
        return key in self.d

    def get(self, key: str, read: Callable[..., Any], default: Any = MISSING, **kw: Any) -> Any:
        """Read ``key`` with ``read(value, where, **kw)``; ``default`` if absent."""
        for recorder in RECORDERS:
            recorder.read(self, key, read, default is MISSING, kw)
        if key not in self.d:
            if default is MISSING:
                raise (self.where / key).error(MISSING, "required key is missing")
            return default
        return read(self.d[key], self.where / key, **kw)

    def table(self, key: str, allowed: tuple[str, ...], required: bool = False) -> Table:
        """A sub-table (an empty one if absent and not required)."""
        if key not in self.d and not required:
            return Table({}, self.where / key, allowed)
        return self.get(key, Table, default=MISSING if required else None, allowed=allowed)

    def list(self, key: str, default: Any = MISSING, empty: str | None = None) -> list:
        """A TOML array (``empty``: the problem of an empty one, if that is one)."""
        value = self.get(key, array, default=default)
        if empty is not None and value is not default and not value:
            raise (self.where / key).error(value, empty)
        return value


def mapping(value: object, where: Where) -> dict:
    """A TOML table of any keys (a study's ``[set]``, ``[sweeps]``)."""
    if not isinstance(value, dict):
        raise where.error(value, "expected a table")
    return value


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables as ``{"key.subkey": value}`` in insertion order: tables are walked,
    anything else is a value (a key may itself be a dotted path)."""
    flat = {}
    for key, value in d.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict):
            flat.update(flatten(value, name))
        else:
            flat[name] = value
    return flat


def array(value: object, where: Where) -> list:
    """A TOML array of anything."""
    if not isinstance(value, list):
        raise where.error(value, "expected a list")
    return value


def parse_toml(data: bytes, source: str, where: Where) -> dict:
    """Parse TOML bytes; a decoding or syntax failure becomes a :class:`ConfigError` at ``where``."""
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as e:
        raise where.error(source, f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    except (ValueError, RecursionError) as e:  # tomllib.TOMLDecodeError is a ValueError
        raise where.error(source, f"not TOML: {e}") from None


def read_bytes(source, where: Where) -> bytes:
    """The bytes of a Path or Traversable; failure is a :class:`ConfigError` at ``where``."""
    try:
        return source.read_bytes()
    except (OSError, ValueError) as e:  # ValueError: a NUL byte in the path
        raise where.error(str(source), f"cannot read: {getattr(e, 'strerror', None) or e}") from None


def read_toml(source, label: str, where: Where | None = None) -> dict:
    """Parse a TOML file; every failure becomes a :class:`ConfigError`.

    ``source`` is a Path or Traversable; ``label`` names it in messages; ``where``
    is the field that referred to the file (default ``<file>`` of ``label``).
    """
    where = where or Where(label, "<file>")
    return parse_toml(read_bytes(source, where), str(source), where)


def data_dir(kind: str):
    """The shipped ``nsctrl/<kind>`` directory as an importlib.resources Traversable."""
    return resources.files("nsctrl") / kind


def shipped_names(kind: str) -> list[str]:
    """Names of the ``.toml`` files shipped in ``nsctrl/<kind>/`` (without the suffix)."""
    return sorted(p.name[: -len(".toml")] for p in data_dir(kind).iterdir()
                  if p.name.endswith(".toml"))


def is_name(name_or_path) -> bool:
    """Whether a file argument is the name of a shipped file: a string without a path
    separator and without ``.toml``."""
    import os

    return isinstance(name_or_path, str) and not name_or_path.endswith(".toml") \
        and "/" not in name_or_path and os.sep not in name_or_path
