"""Study files: TOML in, frozen dataclasses out (``nsctrl/studies/stability-map.toml``
is the commented example).

A study names a base scenario, the controllers to run, changes to the scenario for
every run (``[set]``) and one or more *sweeps*, each the product of its *axes*; an
axis sets one or more scenario fields (dotted paths, :mod:`nsctrl.study.fields`) to
each of its values: a list, a grid, or seeded Monte-Carlo draws. Figures name the
sweep and the two fields of a map.

Only the structure is checked here (unknown keys, types, empty axes, impossible
grids or distributions, fields a sweep sets twice, figures naming what the study
does not sweep or of no such kind), with the reader toolkit of the robot and scenario
files (:mod:`nsctrl.spec.reader`); the values themselves are judged by the scenario's
validator when the runs are built (:mod:`nsctrl.study.design`). Every problem raises
:class:`~nsctrl.spec.ConfigError` with one line ``"<file>: <field> = <value>: <problem>"``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..spec.reader import (AT_LEAST_ONE, MISSING, NONNEGATIVE, ConfigError, Table, Where, data_dir,
                           flatten, integer, is_name, mapping, parse_toml, read_bytes, real,
                           shipped_names, strings, text)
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


POSITIVE_INT = AT_LEAST_ONE
AXIS_KEYS = ("field", "fields", *KINDS)


def _field(path, where: Where) -> str:
    """A scenario field path (:mod:`nsctrl.study.fields`)."""
    try:
        fields.parse(path)
    except ValueError as exc:
        raise where.error(path, str(exc)) from None
    return path


def _axis_fields(t: Table) -> tuple[str, ...]:
    given = [k for k in ("field", "fields") if k in t]
    if len(given) != 1:
        raise t.where.error(t.d, 'expected one of field = "path" or fields = ["path", ...]')
    if given[0] == "field":
        return (_field(t.get("field", text), t.where / "field"),)
    names = t.list("fields", empty="empty: name at least one field")
    return tuple(_field(f, (t.where / "fields").at(i)) for i, f in enumerate(names))


def _grid(t: Table) -> tuple:
    """``grid = { start, stop, num, scale }``: both ends included."""
    g = t.table("grid", ("start", "stop", "num", "scale"))
    start, stop = g.get("start", real), g.get("stop", real)
    num = g.get("num", integer, check=POSITIVE_INT)
    scale = g.get("scale", text, default="linear",
                  check=(lambda s: s in ("linear", "log"), 'expected "linear" or "log"'))
    if scale == "log" and not (start > 0 and stop > 0):
        raise g.where.error(g.d, "a log grid needs start > 0 and stop > 0")
    if num > 1 and start == stop:
        raise (g.where / "stop").error(stop, f"equals start: a grid of {num} equal values")
    return start, stop, num, scale


def _distribution(t: Table, kind: str) -> tuple:
    """``uniform``, ``normal`` or ``integers``: the two parameters of the draws."""
    a, b = DISTRIBUTIONS[kind]
    d = t.table(kind, (a, b))
    number = integer if kind == "integers" else real
    first, second = d.get(a, number), d.get(b, number)
    if kind == "integers" and not -2**63 <= first < second <= 2**63 - 1:
        raise (d.where / b).error(second, f"must be > low = {first!r}, both within -2**63 .. 2**63 - 1")
    if kind == "uniform" and not first < second:
        raise (d.where / b).error(second, f"must be > low = {first!r}")
    if kind == "normal" and not second > 0:
        raise (d.where / b).error(second, "must be > 0")
    return first, second


def _axis(value, where: Where) -> Axis:
    t = Table(value, where, AXIS_KEYS)
    names = _axis_fields(t)
    kinds = [k for k in KINDS if k in t]
    if len(kinds) != 1:
        raise where.error({k: t.d[k] for k in kinds} or t.d,
                          "expected exactly one of values = [...], grid = {...}, uniform = {...}, "
                          "normal = {...}, integers = {...}")
    kind = kinds[0]
    if kind == "values":
        spec = tuple(t.list("values", empty="empty axis: give at least one value"))
    elif kind == "grid":
        spec = _grid(t)
    else:
        spec = _distribution(t, kind)
    return Axis(names, kind, spec, where.field)


def _sweep(value, where: Where, name: str) -> Sweep:
    t = Table(value, where, ("axes", "draws"))
    axes = t.list("axes", empty="empty: a sweep needs at least one axis")
    parsed = tuple(_axis(a, (where / "axes").at(i)) for i, a in enumerate(axes))
    seen: list[str] = []
    for axis in parsed:
        for f in axis.fields:
            clash = next((s for s in seen if fields.overlaps(s, f)), None)
            if clash is not None:
                raise Where(where.file, axis.where).error(
                    f, f"set twice in sweep {name!r} (also as {clash!r})")
            seen.append(f)
    random = any(a.random for a in parsed)
    draws = t.get("draws", integer, default=None, check=POSITIVE_INT)
    if random and draws is None:
        raise (where / "draws").error(MISSING, "required with uniform, normal or integers axes "
                                               "(samples to draw)")
    if draws is not None and not random:
        raise (where / "draws").error(draws, "only for sweeps with uniform, normal or integers axes")
    return Sweep(name, parsed, draws)


#: The keys of a [[figures]] entry, by kind.
FIGURE_KEYS = {"map": ("name", "kind", "sweep", "x", "y", "metric"),
               "outcomes": ("name", "kind", "sweeps"),
               "distributions": ("name", "kind", "sweeps", "metrics")}


ALL_FIGURE_KEYS = tuple(dict.fromkeys(k for ks in FIGURE_KEYS.values() for k in ks))


def _figure(value, where: Where, raw: dict, sweeps: tuple[Sweep, ...]) -> FigureSpec:
    """One [[figures]] entry (FigureSpec); the keys allowed follow its kind."""
    kind = Table(value, where, ALL_FIGURE_KEYS).get(
        "kind", text, default="map",
        check=(lambda s: s in FIGURE_KEYS, f"expected one of {', '.join(map(repr, FIGURE_KEYS))}"))
    t = Table(value, where, FIGURE_KEYS[kind])
    known = (lambda s: s in raw, f"no such sweep (sweeps: {', '.join(raw)})")
    if kind != "map":
        chosen = t.get("sweeps", strings, default=(), check=known)
        metrics = t.get("metrics", strings, check=(
            fields.is_path, "not a metric name such as final_work_error_m")) \
            if kind == "distributions" else ()
        return FigureSpec(t.get("name", text, default=kind), kind, sweeps=chosen, metrics=metrics)
    sweep = t.get("sweep", text, check=known)
    axes = next(s for s in sweeps if s.name == sweep).axes
    if len(axes) != 2 or any(a.random for a in axes):
        raise (where / "sweep").error(sweep, "a map needs a sweep of two axes of values or grids")
    swept = [p for a in axes for p in a.fields]
    xy = [t.get(k, text, check=(lambda s: s in swept, f"not a field of sweep {sweep!r} "
                                                      f"(its fields: {', '.join(swept)})")) for k in "xy"]
    if any(xy[0] in a.fields and xy[1] in a.fields for a in axes):
        raise (where / "y").error(xy[1], f"on the same axis as x = {xy[0]!r}: a map needs both axes")
    return FigureSpec(t.get("name", text, default=f"{sweep}-map"), kind, sweep, *xy,
                      t.get("metric", text, default="final_joint_error_rad"))


STUDY_KEYS = ("name", "description", "scenario", "controllers", "seed", "task_periods", "set",
              "check", "outcome", "sweeps", "figures")


def _settings(t: Table, key: str, cls, settings: dict):
    """A table of settings with defaults (``[outcome]``): ``cls`` built from the keys of
    ``settings`` (key -> (float or int, (check, problem))), each absent one its default."""
    s, default = t.table(key, tuple(settings)), cls()
    read = {float: real, int: integer}
    return cls(**{k: s.get(k, read[kind], default=getattr(default, k), check=check)
                  for k, (kind, check) in settings.items()})


def _check(t: Table) -> Check | None:
    if "check" not in t:
        return None
    c = t.table("check", ("region", "configurations"))
    return Check(c.get("region", text, default="base",
                       check=(lambda s: s in ("base", "run"), 'expected "base" or "run"')),
                 c.get("configurations", integer, default=200, check=POSITIVE_INT))


def study_from_dict(d: dict, file: str = "<study>", text_: str = "", base_dir: str = ".") -> Study:
    """Check a parsed study file; ``base_dir`` is where a relative scenario path points."""
    t = Table(d, Where(file), STUDY_KEYS)
    scenario = t.get("scenario", text)
    controllers = t.get("controllers", strings, default=None,
                        what="name at least one controller", distinct="expected distinct controller names")
    settings = list(flatten(t.get("set", mapping, default={})).items())
    for path, _ in settings:
        _field(path, Where(file, f"set.{path}"))
    check = _check(t)
    raw = t.get("sweeps", mapping)
    if not raw:
        raise (t.where / "sweeps").error(raw, "empty: a study needs at least one sweep")
    sweeps = tuple(_sweep(v, t.where / "sweeps" / k, k) for k, v in raw.items())
    figures = [_figure(f, (t.where / "figures").at(i), raw, sweeps)
               for i, f in enumerate(t.list("figures", default=[]))]
    names = [f.name for f in figures]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise ((t.where / "figures").at(i) / "name").error(n, "used by an earlier figure")
    return Study(
        name=t.get("name", text, default=Path(file).stem),
        description=t.get("description", text, default=""),
        path=file, text=text_, scenario=scenario, scenario_dir=str(base_dir),
        controllers=controllers,
        seed=t.get("seed", integer, default=0, check=NONNEGATIVE),
        set=tuple(settings), sweeps=sweeps, check=check, figures=tuple(figures),
        task_periods=t.get("task_periods", integer, default=1_000_000, check=POSITIVE_INT),
        outcome=_settings(t, "outcome", OutcomeRules, OUTCOME_SETTINGS),
    )


def study_from_text(text_: str, file: str = "<study>", base_dir: str = ".") -> Study:
    """Parse and check the text of a study file."""
    return study_from_dict(parse_toml(text_.encode("utf-8"), file, Where(file, "<file>")),
                           file, text_, base_dir)


def study_names() -> list[str]:
    """The studies shipped in ``nsctrl/studies/``."""
    return shipped_names("studies")


def load_study(name_or_path: str | os.PathLike) -> Study:
    """Read a shipped study (a name, see :func:`study_names`) or a study file (a path:
    it has a path separator or ends in ``.toml``).

    Raises
    ------
    ConfigError
        For an unknown name and any unreadable or invalid file.
    """
    text_name = str(name_or_path)
    if is_name(name_or_path):
        names = study_names()
        if text_name not in names:
            raise ConfigError("<study>", "name", text_name, f"no such shipped study (available: "
                                                            f"{', '.join(names)}), and not a .toml path")
        source, label, base = data_dir("studies") / f"{text_name}.toml", f"{text_name}.toml", \
            data_dir("scenarios")
    else:
        source, label = Path(name_or_path), text_name
        base = source.parent
    where = Where(label, "<file>")
    data = read_bytes(source, where)
    try:
        text_ = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise where.error(text_name, f"not UTF-8 text: {exc.reason}") from None
    return study_from_text(text_, label, str(base))
