"""The command vector r of the generated law (docs/controller.md, "The command r").

:class:`Command` turns a scenario's command (the constant ``[work]`` target and the
quintic blend of ``[null]``, or waypoints and sampled files) into rows of r at given
times; :func:`resolve` makes ``relative`` paths absolute; :func:`check_paths` rejects a
path the arm cannot follow before anything runs.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..spec import ConfigError, Scenario, matrix_rpy
from . import so3
from .sampled import SampledRotation, spline
from .spec import Trajectory
from .table import command_table
from .waypoints import WaypointRotation, waypoint_curve


def start_pose(scenario: Scenario, robot) -> tuple[np.ndarray, np.ndarray | None]:
    """Task position x(q(0)) (m) and, for the pose task, tip rotation R(q(0))."""
    q0 = np.asarray(scenario.q0, float)
    R0 = robot.pose(q0)[:3, :3] if scenario.work.task == "pose" else None
    return np.asarray(robot.fk(q0), float), R0


def _rotations(path: Trajectory) -> np.ndarray:
    rot = np.asarray(path.rotation, float)
    return so3.rpy_matrix(rot) if path.rotation_kind == "rpy" else so3.exp(rot)


def resolve(scenario: Scenario, robot) -> Scenario:
    """The scenario with relative paths made absolute (offsets added to x(q(0)) or q(0),
    rotations applied to R(q(0))) and ``x_cmd``, ``rpy``, ``q_cmd`` their final values."""
    work, null = scenario.work, scenario.null
    if work.path is not None and work.path.relative:
        x0, R0 = start_pose(scenario, robot)
        pts = np.asarray(work.path.points, float) + x0
        rot = None
        if R0 is not None:
            R = (_rotations(work.path) @ R0 if work.path.rotation is not None
                 else np.broadcast_to(R0, (len(pts), 3, 3)))
            rot = tuple(map(tuple, so3.log(R)))
        path = replace(work.path, points=tuple(map(tuple, pts)), rotation=rot,
                       rotation_kind="rotvec", relative=False)
        rpy = matrix_rpy(so3.exp(np.asarray(rot[-1])).tolist()) if rot is not None else None
        work = replace(work, path=path, x_cmd=tuple(pts[-1]), rpy=rpy)
    if null.path is not None:
        q = np.asarray(null.path.points, float)
        if null.path.relative:
            q = q + np.asarray(scenario.q0, float)
        null = replace(null, path=replace(null.path, points=tuple(map(tuple, q)), relative=False),
                       q_cmd=tuple(q[-1]), blend_time=0.0)
    return replace(scenario, work=work, null=null)


def check_paths(scenario: Scenario, robot) -> None:
    """Reject (ConfigError naming the waypoint or row) a task point out of reach, by the
    criterion of nsctrl.simulation.check_feasible, or a joint waypoint outside the limits.
    ``scenario`` must be resolved (:func:`resolve`)."""
    path = scenario.work.path
    if path is not None:
        pts = np.asarray(path.points, float)
        if pts.shape[1] == 2:
            r_min, r_max = robot.reach()
            r = np.hypot(pts[:, 0], pts[:, 1])
            bad = np.flatnonzero((r < r_min) | (r > r_max))
            why = f"outside the reachable annulus {r_min:.4g} m <= |x| <= {r_max:.4g} m"
        else:
            base = robot.points(np.asarray(scenario.q0, float))
            reach = float(np.sum(np.linalg.norm(np.diff(base, axis=0), axis=1)))
            bad = np.flatnonzero(np.linalg.norm(pts - base[0], axis=1) > reach)
            why = f"out of reach (the arm reaches {reach:.4g} m from its first joint)"
        if bad.size:
            i = int(bad[0])
            where = (f"work.waypoints[{i}].position" if path.kind == "waypoints"
                     else f"sample {i + 1} (t = {path.t[i]:g} s)")
            raise ConfigError(path.source.split(": ")[0], where, tuple(pts[i]), why)
    null = scenario.null.path
    if null is not None:
        lim = robot.limits
        q = np.asarray(null.points, float)
        for i, row in enumerate(q):
            for j, v in enumerate(row):
                if not lim.lower[j] <= v <= lim.upper[j]:
                    raise ConfigError(null.source.split(": ")[0], f"null.waypoints[{i}].q[{j}]", v,
                                      f"outside the position limits [{lim.lower[j]:g}, "
                                      f"{lim.upper[j]:g}] of {robot.joint_names[j]}")


def blend(q_start, q_final, T: float, t: float):
    """The chapter's quintic blend (docs/controller.md step 3) at t: (q, qd, qdd)."""
    q_start, q_final = np.asarray(q_start, float), np.asarray(q_final, float)
    if T <= 0:
        return q_final.copy(), np.zeros_like(q_final), np.zeros_like(q_final)
    u = min(max(t / T, 0.0), 1.0)
    s, ds, dds = u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2, 60 * u * (1 - u) * (1 - 2 * u)
    d = q_final - q_start
    return q_start + d * s, d * ds / T, d * dds / T**2


class Command:
    """Rows of r for a (resolved) scenario, layout ``layout`` (the manifest's ``r``).

    Attributes
    ----------
    constant : bool
        No path: r is the same at every instant (``r0``).
    r0 : ndarray
        r at t = 0.
    table : ndarray
        The moving parts as polynomials (:mod:`.table`), evaluated by the compiled loop
        every period (``nsctrl/csrc/command.c``); ``[0.0]`` (no piece) for a constant r.
        Read-only.
    """

    def __init__(self, scenario: Scenario, layout):
        self.layout = list(layout)
        self.offsets, k = {}, 0
        for name, size in self.layout:
            self.offsets[name] = slice(k, k + size)
            k += size
        self.size = k
        w, null = scenario.work, scenario.null
        self.p = len(w.x_cmd)
        self.pose = "R_a" in self.offsets
        self.task = self.rotation = self.joints = None
        if w.path is not None:
            t = w.path.t
            pts = np.asarray(w.path.points, float)
            sampled = w.path.kind == "sampled"
            self.task = spline(t, pts) if sampled else waypoint_curve(t, pts)
            if self.pose:
                R = (_rotations(w.path) if w.path.rotation is not None
                     else np.broadcast_to(np.asarray(w.R_cmd()), (len(t), 3, 3)))
                self.rotation = (SampledRotation if sampled else WaypointRotation)(t, R)
        if null.path is not None:
            self.joints = waypoint_curve(null.path.t, null.path.points)
        self.constant = self.task is None and self.joints is None
        base = {"x_cmd": w.x_cmd, "xd_cmd": w.xd_cmd, "xdd_cmd": np.zeros(len(w.xd_cmd)),
                "q_cmd": null.q_cmd, "qd_cmd": np.zeros(len(null.q_cmd)),
                "qdd_cmd": np.zeros(len(null.q_cmd))}
        if self.pose:
            base.update(phi_cmd=np.zeros(3), R_a=np.array(w.R_cmd()).flatten(order="F"))
        self.base = np.concatenate([np.asarray(base[n], float).reshape(-1) for n, _ in self.layout])
        self.r0 = self.samples(np.zeros(1))[0]
        self.table = command_table(self.task, self.rotation, self.joints, self.offsets, self.p)
        self.table.setflags(write=False)  # read by the loop and by Controller's copy as it is

    def samples(self, t) -> np.ndarray:
        """r at the times t (s): shape (len(t), size), in NumPy (the compiled loop evaluates
        :attr:`table` instead, to the same values)."""
        t = np.atleast_1d(np.asarray(t, float))
        r = np.broadcast_to(self.base, (len(t), self.size)).copy()
        o, p = self.offsets, self.p
        if self.task is not None:
            x, xd, xdd = self.task(t)
            r[:, o["x_cmd"]] = x
            r[:, o["xd_cmd"].start:o["xd_cmd"].start + p] = xd
            r[:, o["xdd_cmd"].start:o["xdd_cmd"].start + p] = xdd
        if self.rotation is not None:
            phi, dphi, ddphi, R_a = self.rotation(t)
            r[:, o["phi_cmd"]] = phi
            r[:, o["xd_cmd"].start + p:o["xd_cmd"].stop] = dphi
            r[:, o["xdd_cmd"].start + p:o["xdd_cmd"].stop] = ddphi
            r[:, o["R_a"]] = R_a
        if self.joints is not None:
            q, qd, qdd = self.joints(t)
            r[:, o["q_cmd"]], r[:, o["qd_cmd"]], r[:, o["qdd_cmd"]] = q, qd, qdd
        return r

    def position(self, t) -> np.ndarray:
        """The commanded task position at the times t (len(t), p), m."""
        return self.samples(t)[:, self.offsets["x_cmd"]]

    def rotation_matrices(self, t) -> np.ndarray:
        """The commanded tip rotation R_cmd = Exp(phi) R_a at the times t (len(t), 3, 3)."""
        r = self.samples(t)
        R_a = r[:, self.offsets["R_a"]].reshape(-1, 3, 3).transpose(0, 2, 1)
        return so3.exp(r[:, self.offsets["phi_cmd"]]) @ R_a
