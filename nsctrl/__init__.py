"""nsctrl: null-space PID control of redundant manipulators (the chapter
"Motion Behavior of Null Space in Redundant Robotic Manipulators").

Flow of the package: ``build`` (compile the generated C) -> ``model``
(:class:`Robot`) -> ``controller`` (:class:`Controller`) -> ``simulation``
(:func:`simulate`) -> ``metrics``, ``plots``, ``analysis`` and the CLIs
``python -m nsctrl.sim`` and ``python -m nsctrl.check``.
"""

from .model import Robot

__all__ = ["Robot"]
__version__ = "0.1.0"
