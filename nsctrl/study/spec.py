"""Study files: TOML in, frozen dataclasses out (``nsctrl/studies/stability-map.toml``
is the commented example).

A study names a base scenario, the controllers to run, changes to the scenario for
every run (``[set]``) and one or more *sweeps*, each the product of its *axes*; an
axis sets one or more scenario fields (dotted paths, :mod:`nsctrl.study.fields`) to
each of its values: a list, a grid, or seeded Monte-Carlo draws. Figures name the
sweep and the two fields of a map.

Only the structure is checked here (unknown keys, types, empty axes, impossible
grids or distributions, fields a sweep sets twice, figures naming what the study
does not sweep or of no such kind); the values themselves are judged by the scenario's validator when
the runs are built (:mod:`nsctrl.study.design`). Every problem raises
:class:`~nsctrl.config.ConfigError` with one line ``"<file>: <field> = <value>:
<problem>"``.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..config import MISSING, ConfigError
from . import fields
from .outcome import SETTINGS as OUTCOME_SETTINGS
from .outcome import OutcomeRules

__all__ = ["Axis", "Sweep", "Check", "FigureSpec", "Study", "load_study", "study_from_text",
           "study_names"]

DISTRIBUTIONS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "integers": ("low", "high")}
KINDS = ("values", "grid", *DISTRIBUTIONS)


@dataclass(frozen=True)
class Axis:
    """One axis of a sweep.

    Attributes
    ----------
    fields : tuple of str
        The scenario fields set to the axis value (all to the same value).
    kind : str
        ``"values"`` (a list), ``"grid"`` (``start``, ``stop``, ``num``, ``scale``
        linear or log, both ends included), ``"uniform"`` (``low``, ``high``),
        ``"normal"`` (``mean``, ``std``) or ``"integers"`` (``low``, ``high``, integers,
        both ends included: a seed per run): the last three are drawn, ``draws`` times,
        from the study's seed.
    spec : tuple
        The values (``"values"``) or the parameters, in the order above.
    where : str
        Its place in the study file, e.g. ``sweeps.gains.axes[1]``.
    """

    fields: tuple[str, ...]
    kind: str
    spec: tuple
    where: str

    @property
    def random(self) -> bool:
        return self.kind in DISTRIBUTIONS


@dataclass(frozen=True)
class Sweep:
    """The product of its axes, the first varying slowest; the random axes are drawn
    together (``draws`` samples of all of them) and take the place of the first."""

    name: str
    axes: tuple[Axis, ...]
    draws: int | None


@dataclass(frozen=True)
class Check:
    """Per run: Assumptions 1-4 and the DOB limits (nsctrl.analysis), as nsctrl.check.

    ``region``: ``"base"`` evaluates them over the configurations visited by the base
    scenario's run (the same for every run, so that a map's cells compare), ``"run"``
    over each run's own (nsctrl.check's ``--region run``); at most ``configurations``
    of them, equally spaced along the run.
    """

    region: str
    configurations: int


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the study (:mod:`nsctrl.study.figures`), by ``kind``:

    - ``"map"``: the outcome of each run of ``sweep`` over fields ``x`` and ``y``, and
      ``metric`` (a metric of metrics.json; for a group such as ``final_joint_error_rad``,
      the largest of its entries) in a second panel;
    - ``"outcomes"``: per sweep of ``sweeps`` (default: all) and controller, the share of
      each outcome (the success rate: settled);
    - ``"distributions"``: per sweep and controller, side by side, the distribution over
      the runs of each of ``metrics`` (a group: its largest entry), one panel each.
    """

    name: str
    kind: str
    sweep: str | None = None
    x: str | None = None
    y: str | None = None
    metric: str | None = None
    sweeps: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()


@dataclass(frozen=True)
class Study:
    """A study file, checked for structure.

    ``path`` is the file (the shipped file's name for a shipped study), ``text`` its
    contents; ``scenario`` the base scenario as written, ``scenario_dir`` the
    directory a relative scenario path is taken from; ``controllers`` None means the
    scenario's selected one; ``set`` the changes for every run as (path, value) pairs;
    ``task_periods`` the sampling periods a task aims at; ``outcome`` the rules that
    name each run's outcome (``[outcome]``, nsctrl.study.outcome).
    """

    name: str
    description: str
    path: str
    text: str
    scenario: str
    scenario_dir: str
    controllers: tuple[str, ...] | None
    seed: int
    set: tuple[tuple[str, object], ...]
    sweeps: tuple[Sweep, ...]
    check: Check | None
    figures: tuple[FigureSpec, ...]
    task_periods: int
    outcome: OutcomeRules = OutcomeRules()


class _Reader:
    """A TOML table being read: unknown keys are rejected, values checked one by one."""

    def __init__(self, file: str, d, where: str, allowed: tuple[str, ...]):
        self.file, self.where = file, where
        if not isinstance(d, dict):
            raise self.error(where, d, f"expected a table with keys {', '.join(allowed)}")
        for key in d:
            if key not in allowed:
                raise self.error(self.at(key), d[key], f"unknown key (allowed: {', '.join(allowed)})")
        self.d = d

    def at(self, key) -> str:
        return f"{self.where}.{key}" if self.where else str(key)

    def error(self, field: str, value, problem: str) -> ConfigError:
        return ConfigError(self.file, field or "<file>", value, problem)

    def get(self, key: str, kind, default=MISSING, check=None):
        """``d[key]`` of type ``kind`` (``float`` accepts integers; ``bool`` is no number)."""
        if key not in self.d:
            if default is MISSING:
                raise self.error(self.at(key), MISSING, "required key is missing")
            return default
        value = self.d[key]
        if kind in (float, int):  # a bool is no number; a float field takes integers too
            ok = isinstance(value, (int, float) if kind is float else int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, kind)
        if not ok:
            raise self.error(self.at(key), value, f"expected {_KIND_NAMES[kind]}")
        if kind is float:
            value = float(value)
            if not math.isfinite(value):
                raise self.error(self.at(key), value, "must be finite")
        if check is not None and not check[0](value):
            raise self.error(self.at(key), value, check[1])
        return value

    def table(self, key: str, allowed: tuple[str, ...]) -> _Reader:
        return _Reader(self.file, self.d[key], self.at(key), allowed)


_KIND_NAMES = {float: "a number", int: "an integer", str: "a string", bool: "true or false",
               list: "a list", dict: "a table"}
_POSITIVE_INT = (lambda x: x >= 1, "must be >= 1")


def _field(reader: _Reader, where: str, path) -> str:
    try:
        fields.parse(path)
    except ValueError as exc:
        raise reader.error(where, path, str(exc)) from None
    return path


def _axis(r: _Reader) -> Axis:
    given = [k for k in ("field", "fields") if k in r.d]
    if len(given) != 1:
        raise r.error(r.where, r.d, 'expected one of field = "path" or fields = ["path", ...]')
    if given[0] == "field":
        names = (_field(r, r.at("field"), r.get("field", str)),)
    else:
        names = r.get("fields", list)
        if not names:
            raise r.error(r.at("fields"), names, "empty: name at least one field")
        names = tuple(_field(r, f"{r.at('fields')}[{i}]", f) for i, f in enumerate(names))
    kinds = [k for k in KINDS if k in r.d]
    if len(kinds) != 1:
        raise r.error(r.where, {k: r.d[k] for k in kinds} or r.d,
                      "expected exactly one of values = [...], grid = {...}, uniform = {...}, normal = {...}, "
                      "integers = {...}")
    kind = kinds[0]
    if kind == "values":
        values = r.get("values", list)
        if not values:
            raise r.error(r.at("values"), values, "empty axis: give at least one value")
        return Axis(names, kind, tuple(values), r.where)
    if kind == "grid":
        g = r.table("grid", ("start", "stop", "num", "scale"))
        start, stop = g.get("start", float), g.get("stop", float)
        num = g.get("num", int, check=_POSITIVE_INT)
        scale = g.get("scale", str, default="linear",
                      check=(lambda s: s in ("linear", "log"), 'expected "linear" or "log"'))
        if scale == "log" and not (start > 0 and stop > 0):
            raise g.error(g.where, g.d, "a log grid needs start > 0 and stop > 0")
        if num > 1 and start == stop:
            raise g.error(g.at("stop"), stop, f"equals start: a grid of {num} equal values")
        return Axis(names, kind, (start, stop, num, scale), r.where)
    a, b = DISTRIBUTIONS[kind]
    d = r.table(kind, (a, b))
    number = int if kind == "integers" else float
    first, second = d.get(a, number), d.get(b, number)
    if kind == "integers" and not -2**63 <= first < second <= 2**63 - 1:
        raise d.error(d.at(b), second, f"must be > low = {first!r}, both within -2**63 .. 2**63 - 1")
    if kind == "uniform" and not first < second:
        raise d.error(d.at(b), second, f"must be > low = {first!r}")
    if kind == "normal" and not second > 0:
        raise d.error(d.at(b), second, "must be > 0")
    return Axis(names, kind, (first, second), r.where)


def _sweep(r: _Reader, name: str) -> Sweep:
    axes = r.get("axes", list)
    if not axes:
        raise r.error(r.at("axes"), axes, "empty: a sweep needs at least one axis")
    parsed = tuple(_axis(_Reader(r.file, a, f"{r.at('axes')}[{i}]",
                                 ("field", "fields", *KINDS))) for i, a in enumerate(axes))
    seen: list[str] = []
    for axis in parsed:
        for f in axis.fields:
            clash = next((s for s in seen if fields.overlaps(s, f)), None)
            if clash is not None:
                raise r.error(axis.where, f, f"set twice in sweep {name!r} (also as {clash!r})")
            seen.append(f)
    random = any(a.random for a in parsed)
    draws = r.get("draws", int, default=None, check=_POSITIVE_INT)
    if random and draws is None:
        raise r.error(r.at("draws"), MISSING, "required with uniform, normal or integers axes (samples to draw)")
    if draws is not None and not random:
        raise r.error(r.at("draws"), draws, "only for sweeps with uniform, normal or integers axes")
    return Sweep(name, parsed, draws)


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    """``[set]`` as (path, value) pairs: tables are walked, anything else is a value; a
    key may itself be a path (``"controllers.pid.K_P[0]" = 500.0``)."""
    out = []
    for key, value in d.items():
        path = f"{prefix}.{key}" if prefix else key
        out += _flatten(value, path) if isinstance(value, dict) else [(path, value)]
    return out


#: The keys of a [[figures]] entry, by kind.
FIGURE_KEYS = {"map": ("name", "kind", "sweep", "x", "y", "metric"),
               "outcomes": ("name", "kind", "sweeps"),
               "distributions": ("name", "kind", "sweeps", "metrics")}


def _names(r: _Reader, key: str, check) -> tuple[str, ...]:
    """A non-empty list of distinct strings, each passing ``check`` (a pair as for get)."""
    values = r.get(key, list)
    if not values:
        raise r.error(r.at(key), values, "empty: name at least one")
    for i, v in enumerate(values):
        if not isinstance(v, str) or values.index(v) != i:
            raise r.error(f"{r.at(key)}[{i}]", v, "expected distinct strings")
        if not check[0](v):
            raise r.error(f"{r.at(key)}[{i}]", v, check[1])
    return tuple(values)


def _figure(file: str, f, where: str, raw: dict, sweeps: tuple[Sweep, ...]) -> FigureSpec:
    """One [[figures]] entry (FigureSpec); the keys allowed follow its kind."""
    kind = _Reader(file, f, where, tuple(dict.fromkeys(k for ks in FIGURE_KEYS.values() for k in ks))) \
        .get("kind", str, default="map", check=(lambda s: s in FIGURE_KEYS,
                                                 f"expected one of {', '.join(map(repr, FIGURE_KEYS))}"))
    fr = _Reader(file, f, where, FIGURE_KEYS[kind])
    known = (lambda s: s in raw, f"no such sweep (sweeps: {', '.join(raw)})")
    if kind != "map":
        chosen = _names(fr, "sweeps", known) if "sweeps" in fr.d else ()
        metrics = _names(fr, "metrics", (lambda s: fields._PATH.fullmatch(s) is not None,
                                         "not a metric name such as final_work_error_m")) \
            if kind == "distributions" else ()
        return FigureSpec(fr.get("name", str, default=kind), kind, sweeps=chosen, metrics=metrics)
    sweep = fr.get("sweep", str, check=known)
    axes = next(s for s in sweeps if s.name == sweep).axes
    if len(axes) != 2 or any(a.random for a in axes):
        raise fr.error(fr.at("sweep"), sweep, "a map needs a sweep of two axes of values or grids")
    swept = [p for a in axes for p in a.fields]
    xy = [fr.get(k, str, check=(lambda s: s in swept, f"not a field of sweep {sweep!r} "
                                                       f"(its fields: {', '.join(swept)})")) for k in "xy"]
    if any(xy[0] in a.fields and xy[1] in a.fields for a in axes):
        raise fr.error(fr.at("y"), xy[1], f"on the same axis as x = {xy[0]!r}: a map needs both axes")
    return FigureSpec(fr.get("name", str, default=f"{sweep}-map"), kind, sweep, *xy,
                      fr.get("metric", str, default="final_joint_error_rad"))


_STUDY_KEYS = ("name", "description", "scenario", "controllers", "seed", "task_periods", "set",
               "check", "outcome", "sweeps", "figures")


def _settings(r: _Reader, key: str, cls, settings: dict):
    """A table of settings with defaults (``[outcome]``): ``cls`` built from the keys of
    ``settings`` (key -> (type, (check, problem))) that the table gives."""
    if key not in r.d:
        return cls()
    t = r.table(key, tuple(settings))
    return cls(**{k: t.get(k, kind, check=check) for k, (kind, check) in settings.items() if k in t.d})


def study_from_dict(d: dict, file: str = "<study>", text: str = "", base_dir: str = ".") -> Study:
    """Check a parsed study file; ``base_dir`` is where a relative scenario path points."""
    r = _Reader(file, d, "", _STUDY_KEYS)
    scenario = r.get("scenario", str)
    controllers = r.get("controllers", list, default=None)
    if controllers is not None:
        if not controllers:
            raise r.error("controllers", controllers, "empty: name at least one controller")
        for i, c in enumerate(controllers):
            if not isinstance(c, str) or controllers.index(c) != i:
                raise r.error(f"controllers[{i}]", c, "expected distinct controller names")
        controllers = tuple(controllers)
    settings = _flatten(r.get("set", dict, default={}))
    for path, _ in settings:
        _field(r, f"set.{path}", path)
    check = None
    if "check" in r.d:
        c = r.table("check", ("region", "configurations"))
        check = Check(c.get("region", str, default="base",
                            check=(lambda s: s in ("base", "run"), 'expected "base" or "run"')),
                      c.get("configurations", int, default=200, check=_POSITIVE_INT))
    raw = r.get("sweeps", dict)
    if not raw:
        raise r.error("sweeps", raw, "empty: a study needs at least one sweep")
    sweeps = tuple(_sweep(_Reader(file, v, f"sweeps.{k}", ("axes", "draws")), k) for k, v in raw.items())
    figures = [_figure(file, f, f"figures[{i}]", raw, sweeps)
               for i, f in enumerate(r.get("figures", list, default=[]))]
    names = [f.name for f in figures]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise r.error(f"figures[{i}].name", n, "used by an earlier figure")
    return Study(
        name=r.get("name", str, default=Path(file).stem),
        description=r.get("description", str, default=""),
        path=file, text=text, scenario=scenario, scenario_dir=str(base_dir),
        controllers=controllers,
        seed=r.get("seed", int, default=0, check=(lambda x: x >= 0, "must be >= 0")),
        set=tuple(settings), sweeps=sweeps, check=check, figures=tuple(figures),
        task_periods=r.get("task_periods", int, default=1_000_000, check=_POSITIVE_INT),
        outcome=_settings(r, "outcome", OutcomeRules, OUTCOME_SETTINGS),
    )


def study_from_text(text: str, file: str = "<study>", base_dir: str = ".") -> Study:
    """Parse and check the text of a study file."""
    try:
        d = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # tomllib.TOMLDecodeError is a ValueError
        raise ConfigError(file, "<file>", file, f"not TOML: {exc}") from None
    return study_from_dict(d, file, text, base_dir)


def study_names() -> list[str]:
    """The studies shipped in ``nsctrl/studies/``."""
    folder = resources.files("nsctrl") / "studies"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_study(name_or_path: str | os.PathLike) -> Study:
    """Read a shipped study (a name, see :func:`study_names`) or a study file (a path:
    it has a path separator or ends in ``.toml``).

    Raises
    ------
    ConfigError
        For an unknown name and any unreadable or invalid file.
    """
    text_name = str(name_or_path)
    if isinstance(name_or_path, str) and not text_name.endswith(".toml") and os.sep not in text_name \
            and "/" not in text_name:
        names = study_names()
        if text_name not in names:
            raise ConfigError("<study>", "name", text_name, f"no such shipped study (available: "
                                                            f"{', '.join(names)}), and not a .toml path")
        source, label, base = resources.files("nsctrl") / "studies" / f"{text_name}.toml", \
            f"{text_name}.toml", resources.files("nsctrl") / "scenarios"
    else:
        source, label = Path(name_or_path), text_name
        base = source.parent
    try:
        data = source.read_bytes()
    except (OSError, ValueError) as exc:
        raise ConfigError(label, "<file>", text_name,
                          f"cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(label, "<file>", text_name, f"not UTF-8 text: {exc.reason}") from None
    return study_from_text(text, label, str(base))
