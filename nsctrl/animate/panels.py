"""The drawing of one run in one axes, planar or spatial, for the frames of an animation.

A panel draws its still parts once (fixed limits, the initial arm faintly, the command
or the target frame) and keeps a few *animated* artists (the arm, the end-effector path
so far, the tip frame) that :meth:`update` moves to a sample of the run; :mod:`.movie`
draws the still parts once and only the animated artists on every frame (blitting).
"""

from __future__ import annotations

import numpy as np

ARM = "#1f4e9c"       # the arm now
GHOST = "#b0b8c8"     # the arm at t = 0
PATH = "C1"           # the end-effector path so far
TARGET = "C3"         # the command
AXES_RGB = ("#d62728", "#2ca02c", "#1f77b4")  # x, y, z of a frame


def cube_limits(points: np.ndarray, pad: float = 0.08) -> np.ndarray:
    """Limits (d x 2) of a square / cube about every point, padded: equal aspect."""
    p = np.asarray(points, float).reshape(-1, points.shape[-1])
    p = p[np.all(np.isfinite(p), axis=1)]
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 1e-3) * (1 + pad)
    return np.column_stack([centre - half, centre + half])


def extent_of(results) -> np.ndarray:
    """Every point the runs visit or aim at, with the base (for common, fixed limits)."""
    d = results[0].scenario.robot.position_dim
    pts = [np.zeros((1, d))]
    for r in results:
        pts += [r.points.reshape(-1, d), np.asarray(r.x_cmd, float).reshape(-1, d)]
    return np.vstack(pts)


class PlanarPanel:
    """One planar run: links and joints, the path of the tip so far, x_cmd."""

    def __init__(self, ax, result, limits, title: str):
        self.result = result
        pts = result.points
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(title, fontsize="medium")
        ax.plot([0], [0], marker="s", color="k", markersize=8, linestyle="none")
        ax.plot(pts[0, :, 0], pts[0, :, 1], color=GHOST, marker="o", markersize=4, linewidth=2,
                label="t = 0")
        ax.plot(*np.asarray(result.x_cmd[-1], float)[:2], color=TARGET, marker="x", markersize=11,
                markeredgewidth=2.5, linestyle="none", label="x cmd")
        (self.path,) = ax.plot([], [], color=PATH, linewidth=1.5, label="tip path", animated=True)
        (self.arm,) = ax.plot([], [], color=ARM, marker="o", markersize=6, linewidth=3.5,
                              solid_capstyle="round", label="arm", animated=True)
        ax.legend(loc="upper left", fontsize="small", handles=[self.arm, self.path] + ax.lines[1:3])
        self.artists = [self.path, self.arm]

    def update(self, k: int):
        r = self.result
        self.arm.set_data(r.points[k, :, 0], r.points[k, :, 1])
        self.path.set_data(r.x[: k + 1, 0], r.x[: k + 1, 1])
        return self.artists


def _frame_lines(ax, origin, R, length, animated=False, linewidth=2.5):
    lines = []
    for i in range(3):
        end = origin + length * R[:, i]
        (line,) = ax.plot(*np.column_stack([origin, end]), color=AXES_RGB[i], linewidth=linewidth,
                          animated=animated)
        lines.append(line)
    return lines


class SpatialPanel:
    """One spatial run in mplot3d: fixed cube limits and viewpoint, equal aspect; the base
    column, the arm (links between joint origins), the tip path so far, the target (a frame
    for the pose task, a cross for the position task) and the tip frame."""

    def __init__(self, ax, result, limits, title: str, *, robot=None, elev: float = 22.0,
                 azim: float = -55.0):
        self.result = result
        pts = result.points
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
        ax.set_zlim(*limits[2])
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [m]", labelpad=-6)
        ax.set_ylabel("y [m]", labelpad=-6)
        ax.set_zlabel("z [m]", labelpad=-6)
        ax.tick_params(labelsize="x-small", pad=-2)
        ax.set_title(title, fontsize="medium", y=0.96)
        length = 0.12 * float(limits[0, 1] - limits[0, 0])
        base = np.zeros(3)
        ax.plot(*np.column_stack([base, pts[0, 0]]), color="0.35", linewidth=7)
        (ghost,) = ax.plot(*pts[0].T, color=GHOST, marker="o", markersize=3, linewidth=2,
                           label="t = 0")
        work = result.scenario.work
        target = np.asarray(result.x_cmd[-1], float)
        if work.task == "pose":
            (cmd, *_) = _frame_lines(ax, target, np.asarray(work.R_cmd(), float), length, linewidth=3)
            cmd.set_label("target frame")
        else:
            (cmd,) = ax.plot(*target.reshape(3, 1), color=TARGET, marker="x", markersize=10,
                             markeredgewidth=2.5, linestyle="none", label="x cmd")
        (self.path,) = ax.plot([], [], [], color=PATH, linewidth=1.5, animated=True,
                               label="tip path")
        (self.arm,) = ax.plot([], [], [], color=ARM, marker="o", markersize=4, linewidth=4,
                              solid_capstyle="round", animated=True, label="arm")
        ax.legend(handles=[self.arm, self.path, ghost, cmd], loc="upper left", fontsize="x-small")
        self.artists = [self.path, self.arm]
        if robot is not None and hasattr(robot, "pose"):
            self.length = 0.6 * length
            self.tip = _frame_lines(ax, pts[0, -1], np.eye(3), self.length, animated=True,
                                    linewidth=1.5)
            self.artists += self.tip
            self.robot = robot

    def update(self, k: int):
        r = self.result
        p = r.points[k]
        self.arm.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        self.path.set_data_3d(r.x[: k + 1, 0], r.x[: k + 1, 1], r.x[: k + 1, 2])
        if len(self.artists) > 2:
            T = self.robot.pose(r.q[k])
            for i, line in enumerate(self.tip):
                seg = np.column_stack([T[:3, 3], T[:3, 3] + self.length * T[:3, i]])
                line.set_data_3d(seg[0], seg[1], seg[2])
        return self.artists
