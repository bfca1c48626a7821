"""nsctrl: null-space PID control of redundant manipulators (the chapter
"Motion Behavior of Null Space in Redundant Robotic Manipulators").

Flow of the package: ``build`` (compile the generated C) -> ``model``
(:class:`Robot`) -> ``controller`` (:class:`Controller`) -> ``simulation``
(:func:`simulate`) -> ``metrics``, ``plots``, ``analysis`` and the CLIs
``python -m nsctrl.sim`` and ``python -m nsctrl.check``.

The names below are imported on first use, so ``import nsctrl`` compiles nothing.
"""

from ._lazy import lazy

__version__ = "0.1.0"

_EXPORTS = {
    "Robot": "model",
    "Controller": "controller",
    "simulate": "simulation",
    "simulate_torque_pid": "torque_pid",
    "Result": "simulation",
    "SimulationError": "simulation",
    "load_scenario": "spec",
    "load_robot": "spec",
    "ConfigError": "spec",
    "Scenario": "spec",
    "BuildError": "build",
}


__getattr__, __dir__ = lazy(__name__, _EXPORTS)


__all__ = sorted(_EXPORTS)


# nsctrl.simulate_batch: many scenarios on all cores (nsctrl/batch.py), lazy like the above.
_EXPORTS["simulate_batch"] = "batch"
__all__ = sorted(_EXPORTS)
