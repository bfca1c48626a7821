"""A self-contained interactive 3-D view of spatial runs: one HTML file, no network needed.

Built with meshcat (PyPI ``meshcat``, the optional extra ``viz``): its scene commands
(``meshcat.geometry``, ``meshcat.animation``) describe the arm, and its static-HTML export
inlines its three.js viewer (``meshcat/viewer/dist/main.min.js``, no URL to fetch) with the
scene as data: URLs. meshcat's own ``Visualizer.static_html()`` asks a meshcat server
(two local sockets, a subprocess) for that page; :class:`_SceneRecorder` is a meshcat
window that keeps the scene in-process instead and builds the same page, so writing a
file starts no server. The page adds a title, a legend and a clock over the viewer.

The scene: per run, a base column, the links as cylinders between consecutive joint
origins with spheres at the joints (capsules), the tip path, the target (a frame for the
pose task, a ball for the position task) and the tip frame; several runs side by side
along y. Play, pause, reset and the time slider are meshcat's (the "Animations" folder
of its control panel); the slider is in seconds of simulated time.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from ..io import atomic_path
from .frames import AnimationError, check_fps, frames_of

#: Arm colours by run (the first, the second, ...), as in the GIFs' blue.
RUN_COLOURS = (0x1F4E9C, 0xC0571B, 0x2E8B57, 0x7B3F9E)
AXIS_COLOURS = (0xD62728, 0x2CA02C, 0x1F77B4)


def _meshcat():
    try:
        import meshcat  # noqa: F401
        import meshcat.animation
        import meshcat.geometry
        from meshcat.servers.tree import SceneTree, find_node, walk
    except ImportError as exc:
        raise AnimationError(f"the HTML view needs meshcat, which is missing ({exc}): pip install "
                             "'nsctrl[viz]' (or pip install meshcat)") from None
    return meshcat, SceneTree, find_node, walk


def check_viewer() -> None:
    """Raise :class:`AnimationError` (one line) when meshcat cannot be imported."""
    _meshcat()


class _SceneRecorder:
    """A meshcat window (what ``meshcat.Visualizer(window=...)`` sends its commands to) that
    keeps the scene tree in-process, as meshcat's server does, and returns it as the
    static HTML page of meshcat's ``get_scene`` (here with an overlay: ``extra``)."""

    def __init__(self):
        _, SceneTree, self._find, self._walk = _meshcat()
        self.tree = SceneTree()

    def send(self, command):
        import umsgpack

        data = command.lower()
        packed = umsgpack.packb(data)
        path = [p for p in data["path"].split("/") if p]
        node = self._find(self.tree, path)
        kind = data["type"]
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise AnimationError(f"meshcat command {kind!r} is not supported in a static page")

    def commands(self) -> list[bytes]:
        """The scene as msgpack blobs, in the order of meshcat's server."""
        out = []
        for node in self._walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def page(self, title: str, overlay: str) -> str:
        import meshcat.servers.zmqserver as server

        with open(Path(server.VIEWER_ROOT) / "main.min.js", encoding="utf-8") as fh:
            viewer_js = fh.read()
        blobs = json.dumps([base64.b64encode(c).decode("ascii") for c in self.commands()])
        return _PAGE.format(title=html.escape(title), viewer_js=viewer_js.replace("</script", "<\\/script"),
                            blobs=blobs, overlay=overlay)


# The page of meshcat's server (get_scene), with the scene commands applied in order from
# base64 strings (rather than one fetch() per command) and an overlay.
_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#nsctrl-overlay {{ position: fixed; left: 12px; top: 10px; font: 14px sans-serif; color: #222;
  background: rgba(255, 255, 255, 0.75); padding: 6px 10px; border-radius: 4px; pointer-events: none; }}
#nsctrl-clock {{ font: 16px monospace; }}
.nsctrl-swatch {{ display: inline-block; width: 12px; height: 12px; margin-right: 4px;
  vertical-align: -1px; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="nsctrl-overlay">{overlay}<div id="nsctrl-clock">t = 0.00 s</div></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var blobs = {blobs};
  for (var i = 0; i < blobs.length; i++) {{
    var s = atob(blobs[i]), bytes = new Uint8Array(s.length);
    for (var j = 0; j < s.length; j++) bytes[j] = s.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
  var clock = document.getElementById("nsctrl-clock");
  function tick() {{
    clock.textContent = "t = " + viewer.animator.time.toFixed(2) + " s";
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>
</html>
"""


def _rotation_y_to(u: np.ndarray) -> np.ndarray:
    """The smallest rotation taking the y axis (meshcat's cylinder axis) to the unit vector u."""
    y = np.array([0.0, 1.0, 0.0])
    v, c = np.cross(y, u), float(np.dot(y, u))
    if c < -1 + 1e-9:
        return np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K / (1 + c)


def _transform(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def _link(a, b) -> np.ndarray:
    d = b - a
    return _transform(_rotation_y_to(d / np.linalg.norm(d)), (a + b) / 2)


def _frame(vis, scale, radius, g):
    """Three cylinders along x (red), y (green), z (blue) of a frame, from its origin."""
    rots = (_rotation_y_to(np.array([1.0, 0, 0])), np.eye(3), _rotation_y_to(np.array([0, 0, 1.0])))
    for name, R, colour in zip("xyz", rots, AXIS_COLOURS):
        node = vis[name]
        node.set_object(g.Cylinder(scale, radius), g.MeshLambertMaterial(color=colour))
        node.set_transform(_transform(R, R @ np.array([0.0, scale / 2, 0.0])))


def _run_scene(vis, anim, result, samples, colour, scale, g):
    """The still parts of one run under ``vis`` and its motion into ``anim``."""
    from ..model import Robot

    pts = result.points
    radius = 0.03 * scale
    lengths = np.linalg.norm(np.diff(pts[0], axis=0), axis=1)
    links = [i for i, l in enumerate(lengths) if l > 1e-6]
    if np.linalg.norm(pts[0, 0]) > 1e-6:  # the base column to the first joint
        vis["base"].set_object(g.Cylinder(float(np.linalg.norm(pts[0, 0])), 1.4 * radius),
                               g.MeshLambertMaterial(color=0x555555))
        vis["base"].set_transform(_link(np.zeros(3), pts[0, 0]))
    arm = g.MeshLambertMaterial(color=colour)
    joint = g.MeshLambertMaterial(color=0x333333)
    for i in links:  # animated nodes stay groups; their geometry is a child ("shape")
        vis[f"link{i + 1}"]["shape"].set_object(g.Cylinder(float(lengths[i]), radius), arm)
    for j in range(pts.shape[1] - 1):
        vis[f"joint{j + 1}"]["shape"].set_object(g.Sphere(1.15 * radius), joint)
    path = np.ascontiguousarray(result.x.T, dtype=np.float32)
    vis["tip_path"].set_object(g.Line(g.PointsGeometry(path), g.LineBasicMaterial(color=0xFF7F0E)))
    work = result.scenario.work
    target = np.asarray(result.x_cmd[-1], float)
    if work.task == "pose":
        _frame(vis["target"], 0.12 * scale, 0.25 * radius, g)
        vis["target"].set_transform(_transform(np.asarray(work.R_cmd(), float), target))
    else:
        vis["target"].set_object(g.Sphere(0.8 * radius), g.MeshLambertMaterial(color=0xD62728,
                                                                              opacity=0.6,
                                                                              transparent=True))
        vis["target"].set_transform(_transform(p=target))
    robot = Robot(result.scenario.robot)
    _frame(vis["tip"]["shape"], 0.08 * scale, 0.15 * radius, g)
    for f, k in enumerate(samples):
        p = pts[k]
        with anim.at_frame(vis, f) as frame:
            for i in links:
                frame[f"link{i + 1}"].set_transform(_link(p[i], p[i + 1]))
            for j in range(p.shape[0] - 1):
                frame[f"joint{j + 1}"].set_transform(_transform(p=p[j]))
            frame["tip"].set_transform(robot.pose(result.q[k]))


def _legend(results, colours) -> str:
    from ..plots import controller_title

    rows = []
    for r, c in zip(results, colours):
        rows.append(f'<div><span class="nsctrl-swatch" style="background:#{c:06x}"></span>'
                    f'{html.escape(controller_title(r))}</div>')
    target = ("target frame: thick axes" if results[0].scenario.work.task == "pose"
              else "target: red ball")
    return (f"<b>{html.escape(results[0].scenario.name)}</b>"
            + "".join(rows)
            + f"<div style='font-size:12px'>{target}; tip frame: thin axes; tip path: orange<br>"
              "play, pause, time slider: Open Controls &rarr; Animations</div>")


def write_html(results, path, *, fps: float = 25.0) -> Path:
    """Write a self-contained HTML 3-D view of spatial runs (one file, opens offline).

    Parameters
    ----------
    results : Result, sequence or dict of Results
        Spatial runs (3-D ``points``); several are shown side by side along y.
    path : str or Path
        The HTML file (written atomically).
    fps : float
        Key frames per second of simulated time (the viewer interpolates between them).

    Raises
    ------
    AnimationError
        When meshcat is missing or a result is planar.
    """
    meshcat, *_ = _meshcat()
    g, animation = meshcat.geometry, meshcat.animation
    if not isinstance(results, (list, tuple, dict)):
        results = [results]
    results = list(results.values()) if isinstance(results, dict) else list(results)
    for r in results:
        if r.scenario.robot.position_dim != 3:
            raise AnimationError(f"{r.scenario.name}/{r.controller}: the HTML view is for spatial "
                                 "arms (this run is planar)")
    fps = check_fps(fps)
    times, indices = frames_of(results, fps)
    d = np.vstack([r.points.reshape(-1, 3) for r in results] + [np.zeros((1, 3))])
    size = float(np.max(d.max(axis=0) - d.min(axis=0)))
    chain = max(float(np.sum(np.linalg.norm(np.diff(r.points[0], axis=0), axis=1))) for r in results)
    spacing = 1.1 * (d[:, 1].max() - d[:, 1].min()) + 0.2 * chain
    recorder = _SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    # key frames at the frame instants: the clip's frame rate maps frame f to times[f]
    rate = (len(times) - 1) / times[-1] if len(times) > 1 and times[-1] > 0 else fps
    anim = animation.Animation(default_framerate=rate)
    colours = RUN_COLOURS[: len(results)]
    offsets = (np.arange(len(results)) - (len(results) - 1) / 2) * spacing
    for r, idx, colour, dy in zip(results, indices, colours, offsets):
        run = vis["runs"][r.controller]
        run.set_transform(_transform(p=[0.0, dy, 0.0]))
        _run_scene(run, anim, r, idx, colour, chain, g)
    vis.set_animation(anim, play=True, repetitions=float("inf"))
    # meshcat's orbit controls turn about the origin: the scene (and its ground grid) is
    # shifted so that the middle of the arms is there
    centre = np.array([0.5 * (d[:, 0].max() + d[:, 0].min()), 0.0, 0.5 * (d[:, 2].max() + d[:, 2].min())])
    vis.set_transform(_transform(p=-centre))
    # meshcat's own grid (20 m of lines through the camera) and axes (at the orbit centre)
    # give way to a floor plate under the arms
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    lo, hi = d.min(axis=0), d.max(axis=0)
    floor = np.array([hi[0] - lo[0] + 0.4 * chain, hi[1] - lo[1] + spacing * (len(results) - 1)
                      + 0.4 * chain, 0.01 * chain])
    vis["floor"].set_object(g.Box(floor), g.MeshLambertMaterial(color=0xE8E8E8, opacity=0.8))
    vis["floor"].set_transform(_transform(p=[(lo[0] + hi[0]) / 2, 0.0, -floor[2] / 2]))
    width = max(size, float(floor[1]))
    view = 1.6 * width * np.array([0.88, -0.3, 0.37])  # from the front, a little right and above
    # the camera's frame is y-up: (x, y, z) of the scene is (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property("position", [view[0], view[2], -view[1]])
    title = f"{results[0].scenario.name}: " + ", ".join(r.controller for r in results)
    page = recorder.page(title, _legend(results, colours))
    with atomic_path(path) as tmp:
        Path(tmp).write_text(page, encoding="utf-8")
    return Path(path)
