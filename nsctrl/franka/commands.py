"""Commands of a robot run: from the measured start posture to the targets by smooth blends.

A step command trips the robot's reflexes, so on the robot both commands start where the
arm is measured and blend to their targets (docs/franka.md, docs/controller.md "On the
robot"):

* task: position p(t) = p0 + (p1 - p0) sigma(u), orientation R(t) = exp(sigma(u) [theta a])
  R0 with theta a = log(R1 R0^T), u = t / task_blend, sigma the quintic 10u^3 - 15u^4 + 6u^5;
  the feed-forward task velocity xd_cmd = (p1 - p0, theta a) sigma'(u) / task_blend;
* null space: the joint command through the waypoints (t_i, q_i) from (0, q0), each segment
  a quintic blend (or ``[null] q_cmd`` reached at ``null.blend_time``).

:func:`parameter_table` turns the joint command into the controller's parameter vector c
and :func:`command_table` the task command into its command input r (docs/controller.md,
"The command r": x_cmd, the rotation vector phi_cmd about the start rotation R_a = R0,
their first and second time derivatives as feedforward) for every sampling instant
(rows k = 0..N), so the 1 kHz loop passes row k of each and computes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..spec import ConfigError, Scenario
from ..controller import controller_params
from ..library import offset as layout_offset
from ..model import Robot
from ..feasibility import check_feasible
from .table import FrankaSpec


def quintic(u):
    """sigma(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] (clipped outside) and its derivative."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u**2), 30 * u**2 * (1 - u) ** 2


def quintic_dd(u):
    """sigma''(u) = 60u (1 - u) (1 - 2u) on [0, 1], zero outside."""
    inside = (u >= 0.0) & (u <= 1.0)
    return np.where(inside, 60 * u * (1 - u) * (1 - 2 * u), 0.0)


def rotation_vector(R) -> np.ndarray:
    """theta a of a rotation matrix (|theta| < pi), rad."""
    c = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    s = np.linalg.norm(v)
    theta = np.arctan2(s, c)
    return v * (theta / s if s > 1e-12 else 1.0)


def rotation_matrix(w) -> np.ndarray:
    """exp([w]x) by Rodrigues' formula."""
    theta = np.linalg.norm(w)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if theta < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(theta) / theta * K + (1 - np.cos(theta)) / theta**2 * K @ K


@dataclass(frozen=True)
class Targets:
    """Where a run starts and goes: flange position p0 -> p1 (m), rotation R0 -> R1 (pose
    task), and the null-space joint waypoints (t_i s, q_i rad) after (0, q0)."""

    q0: np.ndarray
    p0: np.ndarray
    p1: np.ndarray
    R0: np.ndarray
    R1: np.ndarray | None
    waypoints: tuple[tuple[float, np.ndarray], ...]


def targets(scenario: Scenario, spec: FrankaSpec, model: Robot, q0) -> Targets:
    """The targets from the measured posture q0: the scenario's offsets from its own
    ``[initial]`` posture applied at q0 (``relative``), or the scenario's values."""
    q0 = np.asarray(q0, float)
    qn = np.asarray(scenario.q0, float)
    Tn, T0 = model.pose(qn), model.pose(q0)
    p1 = np.asarray(scenario.work.x_cmd, float)
    R1 = np.array(scenario.work.R_cmd()) if scenario.work.rpy is not None else None
    wps = spec.waypoints or ((scenario.null.blend_time, scenario.null.q_cmd),)
    wps = tuple((float(t), np.asarray(q, float)) for t, q in ((w[0], w[1]) if isinstance(w, tuple)
                                                              else (w.t, w.q) for w in wps))
    if spec.targets == "relative":
        p1 = T0[:3, 3] + (p1 - Tn[:3, 3])
        if R1 is not None:
            R1 = R1 @ Tn[:3, :3].T @ T0[:3, :3]
        wps = tuple((t, q0 + (q - qn)) for t, q in wps)
    return Targets(q0=q0, p0=T0[:3, 3].copy(), p1=p1, R0=T0[:3, :3].copy(), R1=R1, waypoints=wps)


def check_targets(scenario: Scenario, spec: FrankaSpec, model: Robot, tg: Targets) -> Scenario:
    """The scenario as it runs from the measured posture (its q0, x_cmd, R_cmd, q_cmd set);
    ConfigError naming the field when a target is out of reach or a waypoint nearer a joint
    limit than ``joint_margin``."""
    file = scenario.path or scenario.name
    lim, m = model.limits, spec.joint_margin
    for i, (_, q) in enumerate(tg.waypoints):
        bad = (q < lim.lower + m) | (q > lim.upper - m)
        if bad.any():
            j = int(np.argmax(bad))
            raise ConfigError(file, "franka.waypoint" if spec.waypoints else "null.q_cmd",
                              round(float(q[j]), 4),
                              f"joint {model.joint_names[j]} would be nearer its limits "
                              f"[{lim.lower[j]:g}, {lim.upper[j]:g}] than {m:g} rad from the "
                              f"start {tg.q0[j]:.4f} rad (waypoint {i})")
    work = replace(scenario.work, x_cmd=tuple(tg.p1))
    if tg.R1 is not None:
        r = np.arctan2(tg.R1[2, 1], tg.R1[2, 2])
        p = -np.arcsin(np.clip(tg.R1[2, 0], -1, 1))
        y = np.arctan2(tg.R1[1, 0], tg.R1[0, 0])
        work = replace(work, rpy=(float(r), float(p), float(y)))
    run = replace(scenario, q0=tuple(tg.q0), dq0=(0.0,) * scenario.n, work=work,
                  null=replace(scenario.null, q_cmd=tuple(tg.waypoints[-1][1])))
    check_feasible(run, model)  # reach, start inside the limits, J J^T regular at q0
    return run


def joint_command(tg: Targets, t: np.ndarray) -> np.ndarray:
    """q_cmd(t) through the waypoints by quintic segments (rad), rows of t."""
    out = np.repeat(tg.q0[None, :], len(t), axis=0)
    t_prev, q_prev = 0.0, tg.q0
    for t_i, q_i in tg.waypoints:
        span = t_i - t_prev
        u = (t - t_prev) / span if span > 0 else (t >= t_i).astype(float)
        s, _ = quintic(u)
        seg = t >= t_prev
        out[seg] = q_prev + (q_i - q_prev) * s[seg, None]
        t_prev, q_prev = t_i, q_i
    return out


def parameter_table(run: Scenario, spec: FrankaSpec, model: Robot, tg: Targets) -> np.ndarray:
    """The controller parameter vector c at every sampling instant k = 0..N, shape (N+1, nc):
    the joint command by q_start = q_final = q_cmd(t_k), so the generated blend returns
    q_cmd(t_k) itself."""
    c = controller_params(run, model)
    lay = model.lib.layout(run.law, "c")
    t = np.arange(run.n_periods + 1) * run.Ts
    C = np.repeat(c[None, :], len(t), axis=0)
    q_cmd = joint_command(tg, t)
    for name in ("q_start", "q_final"):
        o = layout_offset(lay, name)
        C[:, o:o + run.n] = q_cmd
    return C


def command_table(run: Scenario, spec: FrankaSpec, model: Robot, tg: Targets) -> np.ndarray:
    """The command input r at every sampling instant k = 0..N, shape (N+1, nr): position
    p0 + (p1 - p0) sigma, orientation Exp(theta a sigma) R0 (phi_cmd = theta a sigma about
    R_a = R0), their velocities and accelerations (sigma', sigma'' over the blend time)."""
    lay = model.lib.layout(run.law, "r")
    t = np.arange(run.n_periods + 1) * run.Ts
    Rt = np.zeros((len(t), sum(size for _, size in lay)))
    T = spec.task_blend
    if T > 0:
        s, ds = quintic(t / T)
        ds, dds = ds / T, quintic_dd(t / T) / T**2
    else:
        s, ds, dds = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    dp = tg.p1 - tg.p0
    o = lambda name: layout_offset(lay, name)  # noqa: E731
    Rt[:, o("x_cmd"):o("x_cmd") + 3] = tg.p0 + dp * s[:, None]
    Rt[:, o("xd_cmd"):o("xd_cmd") + 3] = dp * ds[:, None]
    Rt[:, o("xdd_cmd"):o("xdd_cmd") + 3] = dp * dds[:, None]
    if tg.R1 is not None:
        w = rotation_vector(tg.R1 @ tg.R0.T)
        Rt[:, o("phi_cmd"):o("phi_cmd") + 3] = w * s[:, None]
        Rt[:, o("xd_cmd") + 3:o("xd_cmd") + 6] = w * ds[:, None]
        Rt[:, o("xdd_cmd") + 3:o("xdd_cmd") + 6] = w * dds[:, None]
        Rt[:, o("R_a"):o("R_a") + 9] = tg.R0.flatten(order="F")
    Rt[:, o("q_cmd"):o("q_cmd") + run.n] = joint_command(tg, t)  # recorded; the blend drives
    return Rt
