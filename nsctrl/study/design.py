"""The runs of a study: axis values, the product of the axes, the run index order.

Runs are numbered from 0: the sweeps in file order; within a sweep, the product of
its axes with the first axis varying slowest (as nested loops written in file
order), the Monte-Carlo axes of a sweep drawn together as one factor of ``draws``
samples in the place of the first of them; within a point, the controllers in the
study's order. The values are materialised here, once: grids by ``numpy.linspace``
or ``numpy.geomspace`` (both ends exact), draws (uniform, normal, or integers with both
ends included) by NumPy's PCG64 generator seeded with ``(seed, sweep number, axis number)``, so the same study file gives the same
runs on any machine.

Each swept value becomes one table column per scenario field (a list value one per
entry, ``work.K_P[0]``, ``work.K_P[1]``); rows of a sweep that does not set a
column show the base scenario's value there. A column's type follows its values:
integers, booleans, strings or floats (numbers and expressions in pi such as
``"pi/8"``, which are evaluated as the scenario would, and passed on as floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..spec import ConfigError, eval_pi
from . import fields
from .spec import Axis, Study, Sweep

__all__ = ["Run", "Design", "axis_values"]

#: pandas dtypes of the parameter columns, by kind of value.
DTYPES = {"float": "float64", "int": "Int64", "bool": "boolean", "str": "string"}


@dataclass(frozen=True)
class Run:
    """One run: its index, sweep, controller, the (field, value) pairs it sets and its
    parameter columns (all of the study's, by name)."""

    index: int
    sweep: str
    controller: str
    assignments: tuple[tuple[str, object], ...]
    params: dict


def _rng(seed: int, sweep: int, axis: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, sweep, axis])))


def axis_values(axis: Axis, draws: int | None = None, rng: np.random.Generator | None = None) -> list:
    """The values of an axis (a random axis: ``draws`` of them from ``rng``)."""
    if axis.kind == "values":
        return list(axis.spec)
    if axis.kind == "grid":
        start, stop, num, scale = axis.spec
        space = np.geomspace if scale == "log" else np.linspace
        return [float(v) for v in space(start, stop, num)]
    a, b = axis.spec
    if axis.kind == "integers":  # both ends included
        return [int(v) for v in rng.integers(a, b, size=draws, dtype=np.int64, endpoint=True)]
    draw = rng.uniform if axis.kind == "uniform" else rng.normal
    return [float(v) for v in draw(a, b, draws)]


def _kind(value) -> str:
    """The column kind of a scalar value."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        try:
            eval_pi(value)
            return "float"
        except ValueError:
            return "str"
    return "other"


def _common_kind(kinds: set) -> str | None:
    """The kind of a column holding values of these kinds (None: they do not mix)."""
    if kinds <= {"int"}:
        return "int"
    if kinds <= {"int", "float"}:
        return "float"
    return next(iter(kinds)) if len(kinds) == 1 and kinds != {"other"} else None


def _convert(value, kinds: dict, path: str):
    """``value`` as passed to the scenario at ``path``: expressions in pi of a float
    column evaluated, list entries by their own columns."""
    if isinstance(value, list):
        return [_convert(v, kinds, f"{path}[{i}]") for i, v in enumerate(value)]
    return eval_pi(value) if kinds.get(path) == "float" and isinstance(value, str) else value


class Design:
    """The runs of a study, each computed from its index alone.

    Parameters
    ----------
    study : Study
    controllers : tuple of str
        The controllers every point runs with (the study's, or the scenario's one).
    base : dict
        The base scenario document (``[set]`` applied): it gives the columns of the
        fields a sweep does not set.

    Attributes
    ----------
    total : int
        Number of runs.
    columns : list of str
        The parameter columns, in order of first appearance in the file.
    kinds : dict
        Column -> ``"float"``, ``"int"``, ``"bool"`` or ``"str"`` (see :data:`DTYPES`).
    """

    def __init__(self, study: Study, controllers: tuple[str, ...], base: dict):
        self.study, self.controllers = study, controllers
        raw = [self._raw_factors(i, s) for i, s in enumerate(study.sweeps)]
        self.kinds = self._column_kinds(raw, base)
        self.columns = list(self.kinds)
        #: per sweep, its factors: (fields, rows of one converted value per field)
        self.factors = [[self._final(axes, rows) for axes, rows in fs] for fs in raw]
        self.sizes = [math.prod(len(rows) for _, rows in fs) * len(controllers) for fs in self.factors]
        self.offsets = [0, *np.cumsum(self.sizes).tolist()]
        self.total = self.offsets[-1]
        self.base_params = {c: self._base_value(base, c) for c in self.columns}

    def _raw_factors(self, number: int, sweep: Sweep) -> list[tuple[list[Axis], list[tuple]]]:
        """The sweep's factors as (axes, rows of one raw value per axis)."""
        factors: list[tuple[list[Axis], list[list]]] = []
        random_at = None
        for k, axis in enumerate(sweep.axes):
            if not axis.random:
                factors.append(([axis], [[v] for v in axis_values(axis)]))
                continue
            values = axis_values(axis, sweep.draws, _rng(self.study.seed, number, k))
            if random_at is None:
                random_at = len(factors)
                factors.append(([], [[] for _ in values]))
            axes, rows = factors[random_at]
            axes.append(axis)
            for row, v in zip(rows, values):
                row.append(v)
        return [(axes, [tuple(r) for r in rows]) for axes, rows in factors]

    def _column_kinds(self, raw, base: dict) -> dict:
        kinds: dict[str, set] = {}
        where: dict[str, str] = {}
        for axes, rows in (f for fs in raw for f in fs):
            for k, axis in enumerate(axes):
                for path in axis.fields:
                    for row in rows:
                        for column, v in fields.column_names(path, row[k]):
                            kinds.setdefault(column, set()).add(_kind(v))
                            where.setdefault(column, axis.where)
        out = {}
        for column, found in kinds.items():
            base_value = fields.get(base, column)
            if base_value is not None and not isinstance(base_value, (list, dict)):
                found = found | {_kind(base_value)}
            kind = _common_kind(found)
            if kind is None:
                raise ConfigError(self.study.path, where[column], column,
                                  f"values of kinds that do not mix in one column "
                                  f"({', '.join(sorted(found))}; base scenario included): "
                                  "use numbers, strings, true/false or lists of them")
            out[column] = kind
        return out

    def _base_value(self, base: dict, column: str):
        value = fields.get(base, column)
        return None if isinstance(value, (list, dict)) else _convert(value, self.kinds, column)

    def _final(self, axes: list[Axis], rows: list[tuple]) -> tuple[tuple[str, ...], list[tuple]]:
        paths = tuple(p for a in axes for p in a.fields)
        return paths, [tuple(_convert(v, self.kinds, p) for a, v in zip(axes, row) for p in a.fields)
                       for row in rows]

    def run(self, index: int) -> Run:
        """Run ``index`` (0 <= index < total)."""
        if not 0 <= index < self.total:
            raise IndexError(f"run {index} of a study of {self.total} runs")
        s = int(np.searchsorted(self.offsets, index, side="right")) - 1
        j, c = divmod(index - self.offsets[s], len(self.controllers))
        assignments = []
        for paths, rows in reversed(self.factors[s]):
            j, r = divmod(j, len(rows))
            assignments[:0] = zip(paths, rows[r])
        params = dict(self.base_params)
        for path, value in assignments:
            params.update(fields.column_names(path, value))
        return Run(index, self.study.sweeps[s].name, self.controllers[c], tuple(assignments), params)

    def sweep_runs(self, name: str) -> range:
        """The run indices of a sweep."""
        s = [sw.name for sw in self.study.sweeps].index(name)
        return range(self.offsets[s], self.offsets[s + 1])
