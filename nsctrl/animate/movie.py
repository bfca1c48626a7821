"""GIF and MP4 animations of simulation results: :func:`animate` (one run) and
:func:`animate_comparison` (runs side by side).

One figure is made per animation and reused for every frame: its still parts are drawn
once into the Agg canvas and copied; each frame restores that copy and draws only the
animated artists (the arm, the path so far, the tip frame, the clock), then hands the
pixels to the writer (Pillow for GIF, an ffmpeg pipe for MP4). The file is written to
a temporary name and renamed into place (nsctrl.io), so a failure leaves nothing behind.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..io import atomic_path
from .frames import AnimationError, check_fps, find_ffmpeg, format_of, frames_of
from .panels import (ARM, AXES_RGB, GHOST, PATH, TARGET, PlanarPanel, SpatialPanel, cube_limits,
                     extent_of)


def _title(result) -> str:
    from ..plots import controller_title

    return controller_title(result)


def _robot_of(result):
    """The Robot of a spatial result (for the tip frame), or None."""
    if result.scenario.robot.position_dim != 3:
        return None
    from ..model import Robot

    return Robot(result.scenario.robot)


def _figure(results, size, dpi):
    spatial = results[0].scenario.robot.position_dim == 3
    if any((r.scenario.robot.position_dim == 3) != spatial for r in results):
        raise AnimationError("cannot animate planar and spatial results side by side")
    n = len(results)
    if size is None:
        size = (4.6 * n, 5.0) if spatial else (4.4 * n, 4.9)
    fig = Figure(figsize=size, dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    limits = cube_limits(extent_of(results))
    panels = []
    for i, r in enumerate(results):
        title = _title(r) if n > 1 else ""  # one run: the figure's title names it
        if spatial:
            ax = fig.add_subplot(1, n, i + 1, projection="3d")
            panels.append(SpatialPanel(ax, r, limits, title, robot=_robot_of(r)))
        else:
            ax = fig.add_subplot(1, n, i + 1)
            panels.append(PlanarPanel(ax, r, limits, title))
    name = results[0].scenario.name
    fig.suptitle(f"{name}: " + (" vs ".join(_title(r) for r in results) if n > 1 else _title(results[0])),
                 fontsize="medium", y=0.985)
    if spatial:
        fig.subplots_adjust(left=0.0, right=1.0, bottom=0.0, top=0.95 if n == 1 else 0.9, wspace=0.0)
    else:
        fig.subplots_adjust(left=0.13 / n, right=1 - 0.03 / n, bottom=0.1, top=0.9 if n == 1 else 0.86, wspace=0.28)
    clock = fig.text(0.5, 0.935, "", ha="center", va="center", fontsize="medium",
                     family="monospace", animated=True)
    return fig, canvas, panels, clock


class _Frames:
    """Pixels of every frame from one figure: the still parts drawn once, then blitting."""

    def __init__(self, fig, canvas, panels, clock):
        self.fig, self.canvas, self.panels, self.clock = fig, canvas, panels, clock
        canvas.draw()
        self.background = canvas.copy_from_bbox(fig.bbox)
        self.size = canvas.get_width_height()

    def render(self, samples, t: float) -> np.ndarray:
        """RGB pixels (h x w x 3, uint8) of the frame showing sample ``samples[i]`` of panel i."""
        self.canvas.restore_region(self.background)
        for panel, k in zip(self.panels, samples):
            for artist in panel.update(int(k)):
                artist.axes.draw_artist(artist)
        self.clock.set_text(f"t = {t:5.2f} s")
        self.fig.draw_artist(self.clock)
        return np.asarray(self.canvas.buffer_rgba())[..., :3]


def _swatches(width: int, height: int = 48) -> np.ndarray:
    """Blocks of the colours the panels draw in: the palette keeps them even where they
    cover few pixels (a thin frame axis), next to the shades of the anti-aliased edges."""
    from matplotlib.colors import to_rgb

    colours = [ARM, GHOST, PATH, TARGET, *AXES_RGB, "0.35", "k", "w"]
    row = np.repeat(np.array([to_rgb(c) for c in colours]) * 255, -(-width // len(colours)), axis=0)
    return np.repeat(row[None, :width], height, axis=0).astype(np.uint8)


class _GifWriter:
    """Frames into a GIF with one palette (from the first and last frames and the colours the
    panels draw in), no dithering: the still parts stay identical from frame to frame and
    Pillow stores only the box that changed."""

    def __init__(self, tmp: Path, fps: float, size):
        self.tmp, self.duration, self.images = tmp, 1000.0 / fps, []

    def add(self, rgb: np.ndarray):
        from PIL import Image

        self.images.append(Image.fromarray(np.ascontiguousarray(rgb)))

    def finish(self):
        from PIL import Image

        first, last = np.asarray(self.images[0]), np.asarray(self.images[-1])
        both = np.vstack([first, last, _swatches(first.shape[1])])
        palette = Image.fromarray(both).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        colours = palette.getpalette()
        frames = []
        for im in self.images:  # the same palette object in every frame: Pillow then writes
            p = Image.fromarray(np.asarray(im.quantize(palette=palette, dither=Image.Dither.NONE)),
                                "P")  # one global table and only the changed box of each frame
            p.putpalette(colours)
            frames.append(p)
        frames[0].save(self.tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=self.duration, loop=0, disposal=1)

    def abort(self):
        self.images.clear()


class _Mp4Writer:
    """Frames piped raw into ffmpeg (H.264, yuv420p: plays in browsers and players)."""

    def __init__(self, tmp: Path, fps: float, size):
        self.ffmpeg = find_ffmpeg()
        w, h = size
        self.proc = subprocess.Popen(
            [self.ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
             "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-",
             "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
             "-movflags", "+faststart", "-f", "mp4", str(tmp)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def add(self, rgb: np.ndarray):
        try:
            self.proc.stdin.write(np.ascontiguousarray(rgb).tobytes())
        except BrokenPipeError:
            self._failed()

    def _failed(self):
        self.proc.kill()
        self.proc.wait()
        err = self.proc.stderr.read().decode(errors="replace").strip().splitlines()
        raise AnimationError(f"ffmpeg ({self.ffmpeg}) failed: "
                             f"{err[-1] if err else 'exit status ' + str(self.proc.returncode)}")

    def finish(self):
        try:
            self.proc.stdin.close()
        except BrokenPipeError:
            pass
        if self.proc.wait() != 0:
            self._failed()

    def abort(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


def _write(results, path, fps, size, dpi) -> Path:
    path = Path(path)
    fmt = format_of(path)
    fps = check_fps(fps)
    if fmt == "mp4":
        find_ffmpeg()  # before any frame is drawn
    times, indices = frames_of(results, fps)
    frames = _Frames(*_figure(results, size, dpi))
    with atomic_path(path) as tmp:
        writer = (_GifWriter if fmt == "gif" else _Mp4Writer)(tmp, fps, frames.size)
        try:
            for f, t in enumerate(times):
                writer.add(frames.render([idx[f] for idx in indices], t))
            writer.finish()
        except BaseException:
            writer.abort()
            raise
    return path


def animate(result, path, *, fps: float = 25.0, size=None, dpi: float = 100) -> Path:
    """Write an animation of one run: the arm, the end-effector path so far, the command
    (x_cmd; for the pose task the target frame, and the tip frame) and a clock.

    Parameters
    ----------
    result : nsctrl.simulation.Result
        A planar (2-D view) or spatial (3-D view: fixed limits and viewpoint, equal
        aspect) run.
    path : str or Path
        Output file; ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg, see
        :func:`~nsctrl.animate.frames.find_ffmpeg`).
    fps : float
        Frames per second of simulated time (> 0), also the playback rate: the
        animation plays in real time. ``round(T fps)`` frames from t = 0 to the end T.
    size : (float, float), optional
        Figure size in inches; ``dpi`` its resolution (pixels = size x dpi).

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    AnimationError
        (a ValueError) on a bad option or a missing ffmpeg, before anything is written.
    """
    return _write([result], path, fps, size, dpi)


def animate_comparison(results, path, *, fps: float = 25.0, size=None, dpi: float = 100) -> Path:
    """Like :func:`animate` with several runs side by side (e.g. both controllers), in
    one figure with common axes limits and one clock.

    ``results`` is a sequence of results or a dict of them (its values, in order).
    """
    results = list(results.values()) if isinstance(results, dict) else list(results)
    if not results:
        raise AnimationError("animate_comparison: no results to animate")
    return _write(results, path, fps, size, dpi)
