"""``python -m nsctrl.sim ... --animate [--fps N] [--video gif|mp4]``: the options, their
checks before anything runs, and the files after the runs.

Writes ``<out>/<controller>.gif`` (or ``.mp4``) per controller, ``<out>/comparison.gif``
when several ran and, for spatial arms, ``<out>/<controller>.html`` (and
``comparison.html``): the interactive 3-D view.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .frames import AnimationError, check_fps, check_video, find_ffmpeg


def add_arguments(parser) -> None:
    """The animation options of an argparse parser (checked by :func:`prepare`, so that a bad
    value gives one line and exit 2 like every other bad input)."""
    parser.add_argument("--animate", action="store_true",
                        help="also write <controller>.gif per controller, comparison.gif when "
                             "several ran, and for spatial arms <controller>.html (a 3-D view)")
    parser.add_argument("--fps", default=None, metavar="N",
                        help="animation frames per second of simulated time (25)")
    parser.add_argument("--video", default=None, metavar="gif|mp4",
                        help="animation format (gif; mp4 needs ffmpeg)")


@dataclass(frozen=True)
class Plan:
    """What to write after the runs."""

    fps: float
    video: str
    html: bool

    def write(self, results: dict, out: Path) -> list[Path]:
        """The animation files of ``results`` (controller name to Result) in ``out``."""
        from .movie import animate, animate_comparison

        written = []
        for name, r in results.items():
            written.append(animate(r, out / f"{name}.{self.video}", fps=self.fps))
        if len(results) > 1:
            written.append(animate_comparison(results, out / f"comparison.{self.video}", fps=self.fps))
        if self.html:
            from .viewer import write_html

            for name, r in results.items():
                written.append(write_html(r, out / f"{name}.html", fps=self.fps))
            if len(results) > 1:
                written.append(write_html(results, out / "comparison.html", fps=self.fps))
        return written


def prepare(args, scenario) -> Plan | None:
    """Check the animation options against the scenario before anything runs; None when not
    animating. Raises :class:`AnimationError` (a ValueError: exit 2) naming the option."""
    if not args.animate:
        given = [f"--{k}" for k in ("fps", "video") if getattr(args, k) is not None]
        if given:
            raise AnimationError(f"{' and '.join(given)} need{'s' if len(given) == 1 else ''} --animate")
        return None
    try:
        fps = check_fps(25.0 if args.fps is None else args.fps)
    except AnimationError:
        raise AnimationError(f"--fps {args.fps}: not a positive number of frames per second of "
                             "simulated time (e.g. 25)") from None
    try:
        video = check_video("gif" if args.video is None else args.video)
        if video == "mp4":
            find_ffmpeg()
    except AnimationError as exc:
        raise AnimationError(f"--video {args.video}: {exc}") from None
    html = scenario.robot.position_dim == 3
    if html:
        from .viewer import check_viewer

        check_viewer()
    return Plan(fps=fps, video=video, html=html)
