"""Animations of simulation results.

:func:`animate` writes a GIF (or MP4) of one run and :func:`animate_comparison` of runs
side by side (matplotlib, Pillow, ffmpeg); for spatial arms :func:`write_html` writes a
self-contained interactive 3-D view (meshcat, the optional extra ``viz``).
``python -m nsctrl.sim ... --animate`` calls them through :mod:`nsctrl.animate.cli`.

The names are imported on first use: ``import nsctrl.animate`` loads neither matplotlib
nor meshcat.
"""

from importlib import import_module

_EXPORTS = {
    "animate": "movie",
    "animate_comparison": "movie",
    "write_html": "viewer",
    "AnimationError": "frames",
    "frame_times": "frames",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'nsctrl.animate' has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)


def __dir__():
    return sorted([*globals(), *_EXPORTS])
