"""Animations of simulation results.

:func:`animate` writes a GIF (or MP4) of one run and :func:`animate_comparison` of runs
side by side (matplotlib, Pillow, ffmpeg); for spatial arms :func:`write_html` writes a
self-contained interactive 3-D view (meshcat, the optional extra ``viz``).
``python -m nsctrl.sim ... --animate`` calls them through :mod:`nsctrl.animate.cli`.

The names are imported on first use: ``import nsctrl.animate`` loads neither matplotlib
nor meshcat.
"""

from .._lazy import lazy

_EXPORTS = {
    "animate": "movie",
    "animate_comparison": "movie",
    "write_html": "viewer",
    "AnimationError": "frames",
    "frame_times": "frames",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy(__name__, _EXPORTS)
