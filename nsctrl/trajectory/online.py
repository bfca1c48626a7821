"""Online targets: a jerk-limited motion of the command to each new target, by Ruckig.

:class:`OnlineTargets` serves ``Controller.set_target`` and ``Controller.set_null_target``
(docs/controller.md, "Online targets"). Each new target starts a time-optimal
state-to-state motion (Ruckig's online interface, https://ruckig.com) from the current
command state, position, velocity and acceleration, to the target at rest, under the
velocity, acceleration and jerk limits of ``[work.motion_limits]`` (and
``[null.motion_limits]``); every sampling period advances it by Ts. The command
never breaks those limits (Ruckig's guarantee; checked in tests/test_trajectory_online.py).

The orientation moves as the rotation vector phi about an anchor R_a
(R_cmd = Exp(phi) R_a, as everywhere in r), the target phi = Log(R_target R_a^T), the
shortest rotation from the anchor; the limits of the orientation rows bound the rates
of phi (the angular velocity is J_l(phi) dphi, equal to dphi at the anchor). The anchor
is kept while the target and the command stay within REANCHOR of it, so that a stream of
targets moves phi continuously under the limits; beyond, the anchor moves to the current
command rotation (phi = 0, dphi = its angular velocity, ddphi = its angular acceleration:
the rotation and its rates are continuous, the rates of phi change with the chart).
"""

from __future__ import annotations

import struct

import numpy as np
from ruckig import InputParameter, OutputParameter, Result, Ruckig

from . import so3

FINISHED = Result.Finished
REANCHOR = np.pi / 2  # rad: |phi| beyond which a new orientation target re-anchors R_a


class _Axis:
    """One Ruckig instance driving the blocks (pos, vel, acc) = slices of r."""

    def __init__(self, limits, Ts: float, blocks: tuple[slice, slice, slice], what: str):
        if limits is None:
            raise ValueError(f"online targets need [{what}.motion_limits] (velocity, acceleration, "
                             "jerk) in the scenario")
        self.dofs = len(limits.velocity)
        self.otg = Ruckig(self.dofs, Ts)
        self.inp, self.out = InputParameter(self.dofs), OutputParameter(self.dofs)
        self.inp.max_velocity = list(limits.velocity)
        self.inp.max_acceleration = list(limits.acceleration)
        self.inp.max_jerk = list(limits.jerk)
        self.pos, self.vel, self.acc = blocks
        # position, velocity and acceleration contiguous in r: written by one struct.pack_into
        # into r's buffer per period (cheaper than NumPy assignments from Ruckig's lists)
        assert self.pos.stop == self.vel.start and self.vel.stop == self.acc.start
        self.packer = struct.Struct(f"{3 * self.dofs}d")
        self.byte_offset = 8 * self.pos.start
        self.r = self.buffer = None
        self.active = False

    def start(self, r: np.ndarray, target) -> None:
        """A new target (at rest) from the command state in r."""
        inp = self.inp
        inp.current_position = r[self.pos].tolist()
        inp.current_velocity = r[self.vel].tolist()
        inp.current_acceleration = r[self.acc].tolist()
        inp.target_position = [float(v) for v in target]
        inp.target_velocity = [0.0] * self.dofs
        inp.target_acceleration = [0.0] * self.dofs
        self.active = True

    def advance(self, r: np.ndarray) -> None:
        """One period: the command state Ts later, written into r."""
        res = self.otg.update(self.inp, self.out)
        if res < 0:
            raise ValueError(f"Ruckig could not plan the motion to the target (result {res})")
        out = self.out
        if r is not self.r:
            self.r, self.buffer = r, memoryview(r).cast("B")
        self.packer.pack_into(self.buffer, self.byte_offset, *out.new_position, *out.new_velocity,
                              *out.new_acceleration)
        out.pass_to_input(self.inp)
        self.active = res != FINISHED


class OnlineTargets:
    """The online task and null-space targets of one Controller (created on the first call)."""

    def __init__(self, offsets: dict, Ts: float, work_limits, null_limits):
        self.o, self.Ts = offsets, Ts
        self.work_limits, self.null_limits = work_limits, null_limits
        self.task = self.null = None
        self.m = offsets["xd_cmd"].stop - offsets["xd_cmd"].start
        self.pose = "R_a" in offsets

    def set_task(self, r: np.ndarray, position, rpy=None) -> None:
        """New task target: position (m, base frame) and, pose task, rpy (rad) or None (keep
        the orientation target)."""
        o, m = self.o, self.m
        p = o["x_cmd"].stop - o["x_cmd"].start
        position = np.asarray(position, float).reshape(-1)
        if position.size != p or not np.all(np.isfinite(position)):
            raise ValueError(f"set_target: position must be {p} finite numbers, got {position}")
        if self.task is None:
            k0 = o["x_cmd"].start
            self.task = _Axis(self.work_limits, self.Ts, (slice(k0, k0 + m), o["xd_cmd"], o["xdd_cmd"]),
                              "work")
            self.target = r[k0:k0 + m].copy()
        if rpy is not None:
            if not self.pose:
                raise ValueError("set_target: rpy is for the pose task only")
            R_t = so3.rpy_matrix(np.asarray(rpy, float))
            phi_t = so3.log(R_t @ r[o["R_a"]].reshape(3, 3))  # R_a^T from its column-major rows
            if max(np.linalg.norm(phi_t), np.linalg.norm(r[o["phi_cmd"]])) > REANCHOR:
                self._reanchor(r)
                phi_t = so3.log(R_t @ r[o["R_a"]].reshape(3, 3))
            self.target[p:] = phi_t
        self.target[:p] = position
        self.task.start(r, self.target)

    def _reanchor(self, r: np.ndarray) -> None:
        """R_a := Exp(phi) R_a, phi := 0, its rates := angular velocity and acceleration."""
        o = self.o
        p = o["x_cmd"].stop - o["x_cmd"].start
        phi = r[o["phi_cmd"]].copy()
        dphi = r[o["xd_cmd"]][p:].copy()
        ddphi = r[o["xdd_cmd"]][p:].copy()
        R_a = r[o["R_a"]].reshape(3, 3).T
        Jl = so3.left_jacobian(phi)
        eps = 1e-6
        dJl = (so3.left_jacobian(phi + eps * dphi) - so3.left_jacobian(phi - eps * dphi)) / (2 * eps)
        r[o["R_a"]] = (so3.exp(phi) @ R_a).flatten(order="F")
        r[o["phi_cmd"]] = 0.0
        r[o["xd_cmd"].start + p:o["xd_cmd"].stop] = Jl @ dphi
        r[o["xdd_cmd"].start + p:o["xdd_cmd"].stop] = Jl @ ddphi + dJl @ dphi

    def set_null(self, r: np.ndarray, q) -> None:
        """New null-space joint target q (rad)."""
        o = self.o
        n = o["q_cmd"].stop - o["q_cmd"].start
        q = np.asarray(q, float).reshape(-1)
        if q.size != n or not np.all(np.isfinite(q)):
            raise ValueError(f"set_null_target: q must be {n} finite numbers, got {q}")
        if self.null is None:
            self.null = _Axis(self.null_limits, self.Ts, (o["q_cmd"], o["qd_cmd"], o["qdd_cmd"]), "null")
        self.null.start(r, q)

    def advance(self, r: np.ndarray) -> None:
        """One sampling period of every active motion."""
        if self.task is not None and self.task.active:
            self.task.advance(r)
        if self.null is not None and self.null.active:
            self.null.advance(r)
