"""Dotted paths into a scenario's TOML: ``dob.g_dis``, ``controllers.pid.K_P[0]``.

A study names the scenario fields it changes by these paths: table keys joined by
dots, list entries by ``[i]``. They address the *document* (the parsed TOML), not
the validated :class:`~nsctrl.spec.Scenario`, so that any field the scenario
files have, or will have, can be set; the scenario's own validator then judges the
result. Setting a key creates the tables on the way (``sensing.quantize`` in a
scenario without ``[sensing]``); setting a list entry needs the list to be in the
document (a default such as ``null.q_cmd`` is not: set the whole list first).
"""

from __future__ import annotations

import re

__all__ = ["is_path", "parse", "get", "assign", "assigned", "overlaps", "column_names"]

_KEY = r"[A-Za-z0-9_-]+"
_PATH = re.compile(rf"{_KEY}(?:\.{_KEY}|\[\d+\])*")
_PART = re.compile(rf"\.?({_KEY})|\[(\d+)\]")


def is_path(text: object) -> bool:
    """Whether ``text`` is a dotted path (keys of letters, digits, ``_``, ``-``; ``[index]``)."""
    return isinstance(text, str) and _PATH.fullmatch(text) is not None


def parse(path: str) -> tuple[str | int, ...]:
    """The parts of a path: keys (str) and list indices (int).

    Raises
    ------
    ValueError
        If ``path`` is not keys (letters, digits, ``_``, ``-``) joined by ``.``,
        each optionally followed by ``[index]``.
    """
    if not is_path(path):
        raise ValueError('not a field path such as "dob.g_dis" or "controllers.pid.K_P[0]"')
    return tuple(key if key else int(index) for key, index in _PART.findall(path))


def _describe(parts) -> str:
    text = ""
    for p in parts:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


def get(doc: dict, path: str, default=None):
    """The value at ``path`` in ``doc``, or ``default`` where the document has none."""
    node = doc
    for part in parse(path):
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                return default
        elif not isinstance(node, dict) or part not in node:
            return default
        node = node[part]
    return node


def assign(doc: dict, path: str, value, fresh: set | None = None) -> None:
    """Set ``path`` in ``doc`` (in place) to ``value``.

    With ``fresh`` (the ids of the containers that are copies of their own), every
    table or list on the way that is not in it is copied first and the copy put in
    its place: the original document is left as it was (see :func:`assigned`).

    Raises
    ------
    ValueError
        Where the document has no list to index, an index is out of range, or a
        key would go into something that is not a table.
    """
    parts = parse(path)
    node = doc
    for depth, (part, following) in enumerate(zip(parts, parts[1:] + (None,))):
        here = _describe(parts[:depth]) or "the scenario"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"{here} is not a list in the base scenario")
            if part >= len(node):
                raise ValueError(f"index {part} out of range: {here} has {len(node)} entries")
        elif not isinstance(node, dict):
            raise ValueError(f"{here} is not a table in the base scenario")
        if following is None:
            node[part] = value
            return
        if isinstance(part, str) and part not in node:
            if isinstance(following, int):
                raise ValueError(f"the base scenario has no list {_describe(parts[:depth + 1])} "
                                 "(set the whole list in [set] first)")
            node[part] = {}
        elif fresh is not None and isinstance(node[part], (dict, list)) and id(node[part]) not in fresh:
            node[part] = type(node[part])(node[part])
        if fresh is not None:
            fresh.add(id(node[part]))
        node = node[part]


def assigned(doc: dict, pairs) -> dict:
    """A copy of ``doc`` with the (path, value) ``pairs`` assigned in order; only the
    tables and lists on their paths are copied, the rest is shared with ``doc``."""
    out = dict(doc)
    fresh = {id(out)}
    for path, value in pairs:
        assign(out, path, value, fresh)
    return out


def overlaps(a: str, b: str) -> bool:
    """Whether two paths address the same value or one contains the other."""
    pa, pb = parse(a), parse(b)
    k = min(len(pa), len(pb))
    return pa[:k] == pb[:k]


def column_names(path: str, value) -> list[tuple[str, object]]:
    """The table columns of a value set at ``path``: one for a scalar, ``path[i]`` for
    each entry of a list (recursively)."""
    if isinstance(value, list):
        return [c for i, v in enumerate(value) for c in column_names(f"{path}[{i}]", v)]
    return [(path, value)]
