"""What the readers ask of each table, as a JSON Schema (:mod:`nsctrl.schema`).

A :class:`Recorder` sits in :data:`nsctrl.spec.reader.RECORDERS` while example files
are read. Places in a file are patterns of their dotted field names: list entries
``[]``, the entries of a table of free keys (a study's ``[sweeps]``) ``*``.
"""

from __future__ import annotations

import re

from ..spec import reader

__all__ = ["Recorder", "pattern", "DEFINITIONS"]

_TOKEN = re.compile(r'\.?("(?:[^"\\]|\\.)*"|[A-Za-z0-9_-]+)|\[\d+\]')
_BOUNDS = {id(reader.POSITIVE): {"exclusiveMinimum": 0}, id(reader.NONNEGATIVE): {"minimum": 0},
           id(reader.AT_LEAST_ONE): {"minimum": 1}}
DEFINITIONS = {"expression": {"type": "string", "pattern": r"^[-+*/() .0-9eEpi]+$",
                              "description": 'an arithmetic expression in pi, e.g. "pi/3"'}}
EXPRESSION = {"$ref": "#/definitions/expression"}


def pattern(field: str, maps: set[str]) -> str:
    """The pattern of a field name: ``sweeps.a.axes[2]`` -> ``sweeps.*.axes[]`` (``sweeps`` in
    ``maps``)."""
    out = ""
    for match in _TOKEN.finditer(field):
        if match.group(1) is None:
            out += "[]"
        else:
            key = "*" if out in maps else match.group(1)
            out = f"{out}.{key}" if out else key
    return out


def _bounded(schema: dict, check) -> dict:
    return {**schema, **_BOUNDS.get(id(check), {})}


def _number(kw: dict) -> dict:
    return {"anyOf": [_bounded({"type": "number"}, kw.get("check")), EXPRESSION]}


def _vector(kw: dict) -> dict:
    item = kw.get("item", reader.number)
    items = _bounded({"type": "integer"}, kw.get("check")) if item is reader.integer else _number(kw)
    out = {"type": "array", "items": items}
    if kw.get("n") is not None:
        out.update(minItems=kw["n"], maxItems=kw["n"])
    return out


def _text(kw: dict) -> dict:
    return {"type": "string", **({"enum": list(kw["choices"])} if kw.get("choices") else {})}


#: The JSON Schema of each reading function, from its keyword arguments.
VALUES = {
    reader.number: _number,
    reader.real: lambda kw: _bounded({"type": "number"}, kw.get("check")),
    reader.integer: lambda kw: _bounded({"type": "integer"}, kw.get("check")),
    reader.flag: lambda kw: {"type": "boolean"},
    reader.text: _text,
    reader.vector: _vector,
    reader.per_joint: lambda kw: {"anyOf": [_number(kw), _vector({**kw, "n": None})]},
    reader.strings: lambda kw: {"type": "array", "items": {"type": "string"}, "minItems": 1,
                                "uniqueItems": True},
    reader.mapping: lambda kw: {"type": "object"},
    reader.array: lambda kw: {"type": "array"},
}


class Recorder:
    """Collects the tables and reads of the files read while it is in ``RECORDERS``.

    Attributes
    ----------
    file : str
        The label of the example being read; tables of other files (the robot file a
        scenario names) are not recorded.
    """

    def __init__(self):
        self.file = ""
        self.maps: set[str] = set()
        self.variants: dict[str, dict[tuple, dict]] = {}  # pattern -> allowed keys -> variant
        self.open: dict[int, tuple[dict, set]] = {}  # id(Table) -> (its variant, its required keys)

    # -- the reader's calls ------------------------------------------------------------
    def table(self, t) -> None:
        if t.where.file != self.file:
            self.open.pop(id(t), None)  # an id of a table gone may come back
            return
        place = pattern(t.where.field, self.maps)
        variant = self.variants.setdefault(place, {}).setdefault(t.allowed, {"reads": {}, "instances": []})
        required: set = set()
        variant["instances"].append(required)
        self.open[id(t)] = (variant, required)

    def read(self, t, key, read, required, kw) -> None:
        if id(t) not in self.open:
            return
        variant, needed = self.open[id(t)]
        if read is reader.mapping:
            self.maps.add(pattern(f"{t.where.field}.{key}" if t.where.field else key, self.maps))
        variant["reads"].setdefault(key, []).append((read, kw))
        if required:
            needed.add(key)

    # -- the schema ------------------------------------------------------------------
    def schema(self, place: str = "") -> dict:
        """The schema of the tables recorded at ``place`` (the file: ``""``)."""
        variants = [self._object(place, allowed, v) for allowed, v in self.variants[place].items()]
        variants = [v for i, v in enumerate(variants) if v not in variants[:i]]
        return variants[0] if len(variants) == 1 else {"anyOf": variants}

    def _object(self, place: str, allowed: tuple, variant: dict) -> dict:
        required = set.intersection(*variant["instances"])
        props = {key: self._value(f"{place}.{key}" if place else key, variant["reads"].get(key, []))
                 for key in allowed}
        out = {"type": "object", "properties": props, "additionalProperties": False}
        if required:
            out["required"] = sorted(required)
        return out

    def _value(self, place: str, reads: list) -> dict:
        if place in self.variants:
            return self.schema(place)
        if f"{place}[]" in self.variants:
            return {"type": "array", "items": self.schema(f"{place}[]")}
        if f"{place}.*" in self.variants:
            return {"type": "object", "additionalProperties": self.schema(f"{place}.*")}
        schemas = []
        for read, kw in reads:
            s = VALUES[read](kw) if read in VALUES else {}
            if s not in schemas:
                schemas.append(s)
        return _merge(schemas)


def _merge(schemas: list[dict]) -> dict:
    """One schema for the ways one key was read (lists of several lengths: any length)."""
    if not schemas:
        return {}
    if all(s.get("type") == "array" for s in schemas):
        loose = [{k: v for k, v in s.items() if k not in ("minItems", "maxItems")} for s in schemas]
        if all(s == loose[0] for s in loose):
            return schemas[0] if len(schemas) == 1 else loose[0]
    return schemas[0] if len(schemas) == 1 else {"anyOf": schemas}
