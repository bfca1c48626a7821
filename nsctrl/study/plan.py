"""From a study file to runs that can start: the base scenario, ``[set]``, the
controllers, every run built and validated, and the study's fingerprint.

Every run is built here, in this process, before anything runs or is written: a
value the scenario rejects (its validator, or :func:`nsctrl.feasibility.check_feasible`:
an unreachable x_cmd, a singular q(0)) stops the study with one line naming the
study file, the scenario field and the value, and which run it is. The validated
scenarios are kept (about 3 KB a run) and sent to the workers in their tasks, so that
no run is built twice.
"""

from __future__ import annotations

import hashlib
import json
import os
import tomllib
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..spec import ConfigError, Scenario, load_scenario, scenario_from_dict, scenario_names
from ..model import model_id_of
from . import fields
from .design import Design, Run
from .outcome import OutcomeRules
from .spec import Check, Study

__all__ = ["Base", "Prepared", "prepare", "SAMPLED"]

#: The controller kinds a study can run (nsctrl.simulate's sampled loop).
SAMPLED = ("pid", "nso")


@dataclass(frozen=True)
class Base:
    """The base of every run: builds a run's scenario (:meth:`scenario`), and carries the
    ``[check]`` settings and region to the workers.

    Attributes
    ----------
    document : dict
        The base scenario's TOML document with ``[set]`` applied (a robot preset or
        file given inline where that is the same robot, which makes its fields axes too).
    label : str
        The scenario's file as error messages name it.
    directory : str
        Where a ``robot.file`` of the scenario is taken from.
    check : Check or None
        Per-run Assumptions 1-4 and DOB limits.
    region : ndarray or None, rad
        The configurations of the base run (``check.region = "base"``).
    rules : OutcomeRules
        The study's ``[outcome]`` rules (nsctrl.study.outcome).
    nominal : tuple of (str, float)
        Per controller, the peak |tau| (N m) of the nominal run: the base scenario with
        ``[set]``, which the torque rule compares each run with.
    """

    document: dict
    label: str
    directory: str
    check: Check | None = None
    region: np.ndarray | None = None
    rules: OutcomeRules = OutcomeRules()
    nominal: tuple[tuple[str, float], ...] = ()

    def nominal_peak(self, controller: str) -> float | None:
        """The nominal run's peak |tau| with ``controller`` (None if it has none)."""
        return dict(self.nominal).get(controller)

    def scenario(self, run: Run) -> Scenario:
        """The validated scenario of ``run``."""
        doc = fields.assigned(self.document, run.assignments)
        return scenario_from_dict(doc, self.label, run.controller, base=Path(self.directory))


@dataclass(frozen=True)
class Prepared:
    """A study ready to run: ``scenarios[i]`` is run i, validated, with ``periods[i]``
    sampling periods; ``fingerprint`` (sha256) changes with anything that changes a
    result; ``robots`` holds one robot of each number of joints in the study, for the
    workers to load their libraries when they start (one the worker has not loaded would
    be loaded at its first run)."""

    study: Study
    base: Base
    design: Design
    scenarios: list[Scenario]
    periods: np.ndarray
    fingerprint: str
    scenario: str
    robots: tuple


def _source(study: Study):
    """(label, readable source, directory) of the study's base scenario."""
    ref = study.scenario
    if not ref.endswith(".toml") and "/" not in ref and os.sep not in ref:
        if ref not in scenario_names():
            raise ConfigError(study.path, "scenario", ref, f"no such shipped scenario (available: "
                                                           f"{', '.join(scenario_names())}), and not a .toml path")
        folder = resources.files("nsctrl") / "scenarios"
        return f"{ref}.toml", folder / f"{ref}.toml", str(folder)
    path = Path(study.scenario_dir) / ref
    if not path.is_file():
        raise ConfigError(study.path, "scenario", ref, f"no such file ({path})")
    return str(path), path, str(path.parent)


def _inline_robot(document: dict, label: str, directory: str) -> dict:
    """The document with a ``robot.preset`` or ``robot.file`` replaced by that file's
    fields, if that gives the same scenario (else the document as it is)."""
    robot = document.get("robot")
    if not (isinstance(robot, dict) and len(robot) == 1 and {"preset", "file"} & robot.keys()):
        return document
    key, ref = next(iter(robot.items()))
    source = (resources.files("nsctrl") / "robots" / f"{ref}.toml" if key == "preset"
              else Path(directory) / str(ref))
    try:
        candidate = {**document, "robot": tomllib.loads(source.read_text())}
        same = (scenario_from_dict(candidate, label, base=Path(directory))
                == scenario_from_dict(document, label, base=Path(directory)))
    except (OSError, ValueError):  # ConfigError and TOMLDecodeError are ValueErrors
        return document
    return candidate if same else document


def _rejected(study: Study, exc: ConfigError, context: str) -> ConfigError:
    """A scenario's ConfigError as the study's: the study file, the scenario's field and value."""
    return ConfigError(study.path, exc.field, exc.value, f"{exc.problem} ({context})")


def _describe(run: Run, label: str) -> str:
    sets = ", ".join(f"{p} = {v!r}" for p, v in run.assignments)
    return f"run {run.index}: sweep {run.sweep!r}, {sets}, controller {run.controller!r}; base scenario {label}"


def prepare(study: Study) -> Prepared:
    """Build and validate every run of ``study``.

    Raises
    ------
    ConfigError
        One line: the study file, the field, the value and what is wrong.
    """
    from ..model import Robot
    from ..feasibility import check_feasible

    label, source, directory = _source(study)
    load_scenario(source if isinstance(source, Path) else study.scenario)  # its own errors first
    document = _inline_robot(tomllib.loads(source.read_text()), label, directory)
    for path, value in study.set:
        try:
            fields.assign(document, path, value)
        except ValueError as exc:
            raise ConfigError(study.path, f"set.{path}", value, str(exc)) from None
    try:
        based = scenario_from_dict(document, label, base=Path(directory))
    except ConfigError as exc:
        raise _rejected(study, exc, f"[set] applied to base scenario {label}") from None
    available = based.controller_names()
    controllers = study.controllers or (based.controller,)
    for i, name in enumerate(controllers):
        where = f"controllers[{i}]" if study.controllers else "controllers"
        if name not in available:
            raise ConfigError(study.path, where, name, f"no such controller in scenario {label} "
                                                       f"(available: {', '.join(available)})")
        kind = dict(based.controllers)[name].kind
        if kind not in SAMPLED:
            raise ConfigError(study.path, where, name, f"a {kind} controller: studies run the sampled "
                                                       f"controllers ({', '.join(SAMPLED)})")
    for axis in (a for sweep in study.sweeps for a in sweep.axes):
        for path in axis.fields:  # whether the document has the place (the values come below)
            try:
                fields.assigned(document, [(path, None)])
            except ValueError as exc:
                raise ConfigError(study.path, axis.where, path, str(exc)) from None
    design = Design(study, controllers, document)
    base = Base(document, label, directory, study.check)
    periods = np.empty(design.total, dtype=np.int64)
    scenarios, robots = [], {}
    for i in range(design.total):
        run = design.run(i)
        try:
            sc = base.scenario(run)
            robot = robots.get(sc.robot) or robots.setdefault(sc.robot, Robot(sc.robot))
            check_feasible(sc, robot)
        except ConfigError as exc:
            raise _rejected(study, exc, _describe(run, label)) from None
        periods[i] = sc.n_periods
        scenarios.append(sc)
    base = _with_nominal(study, based, controllers, base, label)
    return Prepared(study, base, design, scenarios, periods, _fingerprint(study, base, design), label,
                    tuple({model_id_of(spec): spec for spec in reversed(robots)}.values()))


def _with_nominal(study: Study, based: Scenario, controllers, base: Base, label: str) -> Base:
    """``base`` with the nominal runs' peak torques (every controller's base run) and, for
    ``check.region = "base"``, the configurations of the first one."""
    from dataclasses import replace

    from ..analysis import region_from_result
    from ..simulation import SimulationError, simulate

    peaks, region = [], None
    for i, name in enumerate(controllers):
        try:
            result = simulate(based.with_controller(name), progress=False)
        except SimulationError as exc:
            result = exc.result
        except ConfigError as exc:
            raise _rejected(study, exc, f"the nominal run of controller {name!r}; {label}") from None
        if result is not None and len(result.t):
            tau = np.abs(result.tau[np.all(np.isfinite(result.tau), axis=1)])
            if tau.size:
                peaks.append((name, float(tau.max())))
        if i == 0 and study.check is not None and study.check.region == "base":
            region = region_from_result(result, study.check.configurations)
    return replace(base, region=region, rules=study.outcome, nominal=tuple(peaks))


def _fingerprint(study: Study, base: Base, design: Design) -> str:
    from .. import __version__

    what = {"nsctrl": __version__, "document": base.document, "controllers": design.controllers,
            "factors": design.factors, "check": asdict(study.check) if study.check else None,
            "outcome": asdict(study.outcome)}
    return hashlib.sha256(json.dumps(what, sort_keys=True, default=repr).encode()).hexdigest()
