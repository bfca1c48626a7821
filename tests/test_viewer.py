"""The HTML 3-D view of spatial runs: one self-contained file (no URL to fetch), the same
scene meshcat's own static-HTML export gives, and, opened in headless Chromium (Debian's
``chromium``, installed by the set-up when missing), a canvas that is not blank, no
console errors, no request leaving the file, and a time slider that moves the arm."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest
from PIL import Image

import nsctrl
from nsctrl.animate import AnimationError, write_html

from browser import Browser, chromium
from ci_policy import missing, require

require("meshcat", part="meshcat (the HTML view)")


@pytest.fixture(scope="module")
def panda_pose():
    sc = nsctrl.load_scenario("panda-pose")
    return {c: nsctrl.simulate(sc.with_controller(c), progress=False) for c in ("pid", "nso")}


@pytest.fixture(scope="module")
def pages(panda_pose, tmp_path_factory):
    out = tmp_path_factory.mktemp("html")
    return {"pid": write_html(panda_pose["pid"], out / "pid.html", fps=10),
            "comparison": write_html(panda_pose, out / "comparison.html", fps=10)}


@pytest.fixture(scope="module")
def browser():
    exe, reason = chromium()
    if exe is None:
        missing("chromium (Debian's package: apt-get install chromium)", reason)
    with Browser(exe, width=1000, height=700) as b:
        yield b


def test_the_page_is_one_file_with_its_viewer_inlined(pages):
    page = pages["comparison"].read_text()
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", page)  # nothing loaded from elsewhere
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls  # an XML namespace, never fetched
    assert not [p for p in pages["pid"].parent.iterdir() if p.name.startswith(".")]


def test_a_planar_run_has_no_3d_view(tmp_path):
    r = nsctrl.simulate(nsctrl.load_scenario("paper"), progress=False)
    with pytest.raises(AnimationError, match="spatial"):
        write_html(r, tmp_path / "pid.html")
    assert list(tmp_path.iterdir()) == []


def test_the_scene_is_what_meshcats_own_static_html_exports():
    """The page's scene commands equal those of meshcat's Visualizer.static_html() (which asks
    meshcat's server, started here on the loopback interface) for the same scene."""
    import meshcat
    import meshcat.animation as ma
    import meshcat.geometry as g
    import umsgpack

    from nsctrl.animate.viewer import _SceneRecorder

    def build(vis):
        vis["arm"]["shape"].set_object(g.Cylinder(0.3, 0.02), g.MeshLambertMaterial(color=0x1F4E9C))
        vis["target"].set_transform(np.diag([1.0, -1.0, -1.0, 1.0]))
        vis["/Grid"].set_property("visible", False)
        anim = ma.Animation(default_framerate=10)
        for f in range(3):
            with anim.at_frame(vis, f) as frame:
                T = np.eye(4)
                T[0, 3] = 0.1 * f
                frame["arm"].set_transform(T)
        vis.set_animation(anim, play=True, repetitions=float("inf"))

    uuid = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")

    def without_ids(x):  # each geometry, material and object gets a new random uuid
        if isinstance(x, dict):
            return {k: without_ids(v) for k, v in x.items()}
        if isinstance(x, list):
            return [without_ids(v) for v in x]
        return "<uuid>" if isinstance(x, str) and uuid.match(x) else x

    real = meshcat.Visualizer()
    try:
        build(real)
        theirs_page = real.static_html()
    finally:
        if real.window.server_proc is not None:
            real.window.server_proc.kill()
            real.window.server_proc.wait()
    recorder = _SceneRecorder()
    build(meshcat.Visualizer(window=recorder))
    theirs = [umsgpack.unpackb(base64.b64decode(b))
              for b in re.findall(r'base64,([A-Za-z0-9+/=]+)"', theirs_page)]
    ours = [umsgpack.unpackb(c) for c in recorder.commands()]
    assert len(ours) == len(theirs) == 4
    assert without_ids(ours) == without_ids(theirs)


# -- in the browser -----------------------------------------------------------------------

def drawn_fraction(png: bytes, box) -> float:
    """Fraction of the pixels in ``box`` (left, top, right, bottom) that differ from their
    row's background (meshcat's background is a vertical gradient: one colour a row)."""
    import io

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    left, top, right, bottom = box
    crop = rgb[top:bottom, left:right]
    background = np.median(crop, axis=1, keepdims=True)
    return float((np.abs(crop - background).max(axis=-1) > 40).mean())


#: Where the arms are: clear of the legend (top left) and of meshcat's panel (top right).
ARMS = (280, 130, 740, 660)

ROW = """(function (name, part) {
  var rows = document.querySelectorAll('.dg li.cr');
  for (var i = 0; i < rows.length; i++) {
    var label = rows[i].querySelector('.property-name');
    if (label && label.textContent.trim() === name) {
      var r = (part ? rows[i].querySelector(part) : rows[i]).getBoundingClientRect();
      return [r.left, r.top, r.width, r.height];
    }
  }
  return null;
})"""


def centre(rect):
    return rect[0] + rect[2] / 2, rect[1] + rect[3] / 2


def test_the_page_renders_both_arms_offline_and_the_slider_moves_them(browser, pages):
    browser.open(pages["comparison"].as_uri(), wait=2.0)
    assert browser.errors() == []
    schemes = {u.split(":", 1)[0] for u in browser.requested_urls()}
    assert schemes <= {"file", "data"}, browser.requested_urls()  # nothing from the network
    width, height = browser.evaluate(
        "[document.querySelector('#meshcat-pane canvas').width,"
        " document.querySelector('#meshcat-pane canvas').height]")
    assert width >= 900 and height >= 600
    assert browser.evaluate("Object.keys(viewer.scene_tree.find(['meshcat', 'runs']).children)"
                            ".sort().join()") == "nso,pid"
    shot = browser.screenshot()
    assert drawn_fraction(shot, ARMS) > 0.03  # not blank: the arms, their bases, the floor
    assert browser.evaluate("viewer.animator.playing") is True

    # as a person would: open meshcat's controls, pause, drag the time slider
    button = browser.evaluate("(function () { var r = document.querySelector('.dg .close-button')"
                              ".getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()")
    browser.click(*centre(button))
    browser.pump(0.3)
    browser.click(*centre(browser.evaluate(ROW + "('pause')")))
    browser.pump(0.3)
    assert browser.evaluate("viewer.animator.playing") is False
    slider = browser.evaluate(ROW + "('time', '.slider')")
    assert slider is not None, "no time slider in meshcat's Animations panel"
    shots, times = [], []
    for fraction in (0.2, 0.8):
        x, y = slider[0] + fraction * slider[2], slider[1] + slider[3] / 2
        browser.mouse("mousePressed", x, y)
        browser.mouse("mouseReleased", x, y, buttons=0)
        browser.pump(0.5)
        times.append(browser.evaluate("viewer.animator.time"))
        shots.append(browser.screenshot())
    duration = browser.evaluate("viewer.animator.duration")
    assert duration == pytest.approx(10.0)
    assert times[0] == pytest.approx(0.2 * duration, abs=0.3)
    assert times[1] == pytest.approx(0.8 * duration, abs=0.3)
    assert browser.evaluate("document.getElementById('nsctrl-clock').textContent") == \
        f"t = {times[1]:.2f} s"
    a, b = (np.asarray(Image.open(__import__("io").BytesIO(s)).convert("RGB")).astype(int)
            for s in shots)
    left, top, right, bottom = ARMS
    moved = np.abs(a - b)[top:bottom, left:right].max(axis=-1) > 40
    assert moved.mean() > 0.01, moved.mean()  # the arms are elsewhere at 8 s than at 2 s
    assert browser.errors() == []


def test_one_run_renders_too(browser, pages):
    browser.events.clear()
    browser.open(pages["pid"].as_uri(), wait=1.5)
    assert browser.errors() == []
    assert drawn_fraction(browser.screenshot(), ARMS) > 0.02
    assert browser.evaluate("Object.keys(viewer.scene_tree.find(['meshcat', 'runs']).children)"
                            ".join()") == "pid"
