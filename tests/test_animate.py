"""Animations as a person sees them: GIFs read back frame by frame with Pillow, MP4s counted
by ffmpeg, and the HTML 3-D view opened in headless Chromium (test_viewer.py); the CLI's
--animate options, their one-line errors and exit codes, nothing half-written."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import nsctrl
from nsctrl.animate import AnimationError, animate, animate_comparison, frame_times
from nsctrl.animate.frames import check_fps, find_ffmpeg
from nsctrl.animate.panels import ARM
from ci_policy import missing


@pytest.fixture(scope="module")
def paper():
    sc = nsctrl.load_scenario("paper")
    return {c: nsctrl.simulate(sc.with_controller(c), progress=False) for c in ("pid", "nso")}


@pytest.fixture(scope="module")
def panda_pose():
    sc = nsctrl.load_scenario("panda-pose")
    return {c: nsctrl.simulate(sc.with_controller(c), progress=False) for c in ("pid", "nso")}


def gif_frames(path) -> tuple[list[np.ndarray], list[int]]:
    """Every frame of a GIF as RGB pixels (as a viewer composes them) and its durations (ms)."""
    frames, durations = [], []
    with Image.open(path) as im:
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")).astype(int))
            durations.append(im.info["duration"])
    return frames, durations


def arm_mask(rgb: np.ndarray, colour: str = ARM, tol: int = 40) -> np.ndarray:
    """Pixels in the colour of the moving arm."""
    target = np.array([int(colour[i:i + 2], 16) for i in (1, 3, 5)])
    return np.abs(rgb - target).max(axis=-1) < tol


def assert_arm_moves(frames, min_pixels: int = 300):
    """The arm is drawn in every frame, and it leaves its initial posture: where it is drawn
    a quarter, half way and at the end of the run is not where it was at the start."""
    masks = [arm_mask(f) for f in frames]
    assert all(m.sum() > min_pixels for m in masks), [int(m.sum()) for m in masks]
    for k in (len(masks) // 4, len(masks) // 2, -1):
        assert (masks[0] ^ masks[k]).sum() > min_pixels, k  # pixels the arm left or reached


# -- frames -------------------------------------------------------------------------------


def test_frame_times_sample_the_run_at_the_requested_rate():
    t = frame_times(10.0, 25)
    assert len(t) == 250 and t[0] == 0.0 and t[-1] == 10.0
    assert np.allclose(np.diff(t), 10.0 / 249)
    assert len(frame_times(10.0, 10)) == 100
    assert len(frame_times(0.5, 25, samples=6)) == 6  # never more frames than samples
    assert len(frame_times(0.01, 25)) == 1


@pytest.mark.parametrize("fps", [0, -1, float("nan"), float("inf"), "abc", None])
def test_bad_fps_is_one_line(fps):
    with pytest.raises(AnimationError) as err:
        check_fps(fps)
    assert "\n" not in str(err.value) and "fps" in str(err.value)


# -- GIFs ---------------------------------------------------------------------------------


def test_gif_of_the_paper_run_has_one_frame_per_25th_of_a_second_and_the_arm_moves(paper, tmp_path):
    path = animate(paper["pid"], tmp_path / "pid.gif")
    frames, durations = gif_frames(path)
    assert len(frames) == 250  # 10 s at the default 25 frames per simulated second
    assert set(durations) == {40}  # plays in real time
    assert_arm_moves(frames)
    # the clock runs: the top of the figure (where it is) changes from frame to frame
    top = [f[: f.shape[0] // 10] for f in frames[:3]]
    assert np.any(top[0] != top[1]) and np.any(top[1] != top[2])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pid.gif"]  # no temporary left


def test_comparison_gif_shows_both_controllers_side_by_side(paper, tmp_path):
    path = animate_comparison(paper, tmp_path / "comparison.gif", fps=10)
    frames, durations = gif_frames(path)
    assert len(frames) == 100 and set(durations) == {100}
    single, _ = gif_frames(animate(paper["pid"], tmp_path / "pid.gif", fps=1))
    assert frames[0].shape[1] > 1.8 * single[0].shape[1]  # two panels
    half = frames[0].shape[1] // 2
    for side in (slice(None, half), slice(half, None)):
        assert_arm_moves([f[:, side] for f in frames])
    # the controllers move the null space differently: the two arms differ in mid-run
    mid = frames[20]
    left, right = arm_mask(mid[:, :half]), arm_mask(mid[:, half: 2 * half])
    assert (left ^ right).sum() > 100


def test_gif_of_a_spatial_run_is_a_3d_view_with_the_target_frame(panda_pose, tmp_path):
    path = animate(panda_pose["pid"], tmp_path / "pid.gif", fps=5)
    frames, _ = gif_frames(path)
    assert len(frames) == 50
    assert_arm_moves(frames, min_pixels=150)
    for colour in ("#d62728", "#2ca02c", "#1f77b4"):  # the target frame's x, y, z axes
        assert arm_mask(frames[-1], colour, tol=30).sum() > 20, colour


# -- MP4 ----------------------------------------------------------------------------------


def mp4_frames(path) -> int:
    """Frames of a video, counted by decoding it with ffmpeg."""
    r = subprocess.run([find_ffmpeg(), "-hide_banner", "-i", str(path), "-map", "0:v:0", "-f",
                        "null", "-"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    counts = [line.split("frame=")[1].split()[0] for line in r.stderr.replace("\r", "\n").splitlines()
              if "frame=" in line]
    return int(counts[-1])


def test_mp4_when_ffmpeg_is_there(paper, tmp_path):
    try:
        find_ffmpeg()
    except AnimationError as exc:
        missing("ffmpeg (imageio-ffmpeg, test extra)", str(exc))
    path = animate(paper["nso"], tmp_path / "nso.mp4", fps=10)
    assert path.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    assert mp4_frames(path) == 100


@pytest.fixture
def no_ffmpeg(monkeypatch):
    """Neither an ffmpeg on PATH (matplotlib's animation.ffmpeg_path) nor imageio-ffmpeg."""
    import matplotlib

    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", "no-such-ffmpeg")
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails


def test_mp4_without_ffmpeg_says_what_is_missing_and_writes_nothing(paper, tmp_path, no_ffmpeg):
    with pytest.raises(AnimationError) as err:
        animate(paper["pid"], tmp_path / "pid.mp4")
    message = str(err.value)
    assert "\n" not in message and "ffmpeg" in message and "imageio-ffmpeg" in message
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["pid.avi", "pid"])
def test_unknown_video_format_writes_nothing(paper, tmp_path, name):
    with pytest.raises(AnimationError, match="gif or .mp4"):
        animate(paper["pid"], tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_animation_leaves_nothing(paper, tmp_path, monkeypatch):
    from nsctrl.animate import movie

    calls = []

    def interrupted(self, samples, t):
        calls.append(t)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return original(self, samples, t)

    original = movie._Frames.render
    monkeypatch.setattr(movie._Frames, "render", interrupted)
    with pytest.raises(KeyboardInterrupt):
        animate(paper["pid"], tmp_path / "pid.gif")
    assert list(tmp_path.iterdir()) == []


# -- the CLI ------------------------------------------------------------------------------


def cli(*args, cwd, prelude: str = ""):
    code = (f"{prelude}\nimport sys\nfrom nsctrl.sim import main\n"
            f"sys.exit(main({list(args)!r}))")
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


@pytest.mark.parametrize("args, words", [
    (("--animate", "--fps", "0"), "--fps 0"),
    (("--animate", "--fps", "-2"), "--fps -2"),
    (("--animate", "--fps", "fast"), "--fps fast"),
    (("--animate", "--video", "avi"), "--video avi"),
    (("--fps", "10"), "--fps needs --animate"),
])
def test_cli_bad_animation_options_exit_2_with_one_line_and_write_nothing(tmp_path, args, words):
    r = cli("paper", "--out", "out", "--quiet", *args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert lines[0].startswith("python -m nsctrl.sim: error: ")
    assert not (tmp_path / "out").exists()


def test_cli_mp4_without_ffmpeg_exits_2_before_running(tmp_path):
    prelude = ("import os, matplotlib\nmatplotlib.rcParams['animation.ffmpeg_path'] = 'no-such-ffmpeg'\n"
               "os.environ['IMAGEIO_FFMPEG_EXE'] = '/no/such/ffmpeg'")
    r = cli("paper", "--out", "out", "--animate", "--video", "mp4", cwd=tmp_path, prelude=prelude)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--video mp4: MP4 needs ffmpeg" in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


def test_cli_animate_planar_writes_a_gif_per_controller_and_the_comparison(tmp_path):
    r = cli("paper", "--out", "out", "--quiet", "--no-plots", "--animate", "--fps", "5", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    for name in ("pid", "nso", "comparison"):
        frames, durations = gif_frames(out / f"{name}.gif")
        assert len(frames) == 50 and set(durations) == {200}
    assert not list(out.glob("*.html"))  # the 3-D view is for spatial arms
    assert not list(out.glob(".*"))  # no temporary left


def test_cli_animate_spatial_also_writes_the_html_views(tmp_path):
    r = cli("panda-pose", "--out", "out", "--quiet", "--no-plots", "--animate", "--fps", "2",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    for name in ("pid", "nso", "comparison"):
        assert len(gif_frames(out / f"{name}.gif")[0]) == 20
        page = (out / f"{name}.html").read_text()
        assert "MeshCat.Viewer" in page
    both = (out / "comparison.html").read_text()
    assert "null-space PID" in both and "null-space observer" in both
    assert "animations: " in r.stdout
