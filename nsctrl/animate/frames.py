"""What an animation shows when: frame times, their samples, and the checks of the options.

Nothing here draws; :mod:`.movie` draws, :mod:`.viewer` builds the HTML view.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

#: Video formats, by the suffix of the output path.
FORMATS = ("gif", "mp4")


class AnimationError(ValueError):
    """A bad animation option or a missing tool; the message is one line naming it.

    A ValueError, so that ``python -m nsctrl.sim`` reports it as bad input (exit 2).
    """


def check_fps(fps) -> float:
    """``fps`` as a float: finite and > 0 (frames per second of simulated time)."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise AnimationError(f"fps = {fps!r} is not a number (frames per second of simulated "
                             "time, e.g. 25)") from None
    if not (math.isfinite(value) and value > 0):
        raise AnimationError(f"fps = {fps!r} must be a positive number of frames per second of "
                             "simulated time (e.g. 25)")
    return value


def check_video(video) -> str:
    """``video`` as one of :data:`FORMATS` (``gif`` or ``mp4``)."""
    v = str(video).lower().lstrip(".")
    if v not in FORMATS:
        raise AnimationError(f"video format {video!r} is not one of {', '.join(FORMATS)}")
    return v


def format_of(path) -> str:
    """The video format of an output path, from its suffix (.gif or .mp4)."""
    suffix = Path(path).suffix
    if suffix.lower().lstrip(".") not in FORMATS:
        raise AnimationError(f"{path}: unknown animation format {suffix or '(no suffix)'!r}; "
                             "use a path ending in .gif or .mp4")
    return suffix.lower().lstrip(".")


def find_ffmpeg() -> str:
    """The ffmpeg executable: matplotlib's ``animation.ffmpeg_path`` (default ``ffmpeg``) on
    PATH, else the binary of the ``imageio-ffmpeg`` package when it is installed.

    Raises :class:`AnimationError` (one line, what is missing and how to get it) otherwise.
    """
    import matplotlib

    name = matplotlib.rcParams["animation.ffmpeg_path"]
    found = shutil.which(name)
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        pass
    else:
        try:
            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError:
            exe = None
        if exe and (shutil.which(exe) or Path(exe).is_file()):
            return exe
    raise AnimationError(f"MP4 needs ffmpeg, which is missing: {name!r} is not on PATH and the "
                         "imageio-ffmpeg package is not installed (apt-get install ffmpeg, or pip "
                         "install imageio-ffmpeg; or write a GIF)")


def frame_times(duration: float, fps: float, samples: int | None = None) -> np.ndarray:
    """Simulated instants of the frames: ``round(duration * fps)`` of them (at least one),
    equally spaced from t = 0 to the end of the run, both included (10 s at 25 fps: 250
    frames). ``samples`` (the recorded samples) caps the count: no instant is shown twice."""
    fps = check_fps(fps)
    n = max(1, int(round(duration * fps)))
    if samples is not None:
        n = min(n, samples)
    return np.linspace(0.0, duration, n) if n > 1 else np.zeros(1)


def sample_indices(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """For each frame instant, the index of the nearest recorded sample of ``t`` (the last
    one past the end of a shorter run)."""
    t = np.asarray(t, float)
    right = np.clip(np.searchsorted(t, times), 1, len(t) - 1) if len(t) > 1 else np.zeros(len(times), int)
    if len(t) == 1:
        return right
    left = right - 1
    nearer_left = (times - t[left]) <= (t[right] - times)
    return np.where(nearer_left, left, right)


def frames_of(results, fps: float) -> tuple[np.ndarray, list[np.ndarray]]:
    """Frame instants over the longest of ``results`` and, per result, its sample indices."""
    duration = max(float(r.t[-1]) for r in results)
    samples = max(len(r.t) for r in results)
    times = frame_times(duration, fps, samples)
    return times, [sample_indices(r.t, times) for r in results]
