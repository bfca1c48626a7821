"""Studies: sweeps of gains, disturbances and model errors by the thousand, on all
local cores or on a Dask cluster (``python -m nsctrl.study``, docs/studies.md).

A study file (TOML; ``nsctrl/studies/stability-map.toml`` is the commented example)
names a base scenario, the controllers, changes for every run and sweeps whose axes
set any scenario field by its dotted path (``controllers.pid.K_P[0]``, ``dob.g_dis``);
every run gives one row of a table: its parameters, its outcome and the metrics of
metrics.json.

The package, by concept: :mod:`~nsctrl.study.spec` (the file), :mod:`~nsctrl.study.fields`
(the paths), :mod:`~nsctrl.study.design` (axis values and run order),
:mod:`~nsctrl.study.plan` (every run built and validated), :mod:`~nsctrl.study.runner`
(a task in a worker), :mod:`~nsctrl.study.executors` (local pool, Dask),
:mod:`~nsctrl.study.store` (parts, resume, the table), :mod:`~nsctrl.study.driver`
(:func:`run`), :mod:`~nsctrl.study.figures` and :mod:`~nsctrl.study.cli`.
"""

from .._lazy import lazy

_EXPORTS = {"run": "driver", "load_study": "spec", "study_names": "spec", "Study": "spec",
            "StudyFailed": "executors"}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy(__name__, _EXPORTS)
