"""The command table: a :class:`~nsctrl.trajectory.command.Command`'s moving parts as one
float64 vector, evaluated into r every sampling period inside the compiled loop
(``nsctrl/csrc/command.c``; docs/controller.md, "The command r").

Every moving command is piecewise polynomial in time, segment by segment between its
knots t_0 < ... < t_N, so the table holds the polynomials themselves, not samples:

* ``POLY`` pieces (positions and joint angles of waypoints and sampled files, and the
  rotation vector phi of a sampled file, :class:`~nsctrl.trajectory.spline.Hermite5`):
  per segment the quintic's coefficients c_0 .. c_5 in u = (t - t_i) / h_i, for each of
  the d coordinates; position, rate and acceleration are written at three offsets of r.
* ``GEODESIC`` pieces (orientation waypoints,
  :class:`~nsctrl.trajectory.waypoints.WaypointRotation`): per segment the geodesic
  d_i = Log(R_{i+1} R_i^T), then the anchors R_0 .. R_N (column-major, as R_a in r):
  phi = s(u) d_i about R_a = R_i, s(u) = 10u^3 - 15u^4 + 6u^5, and from t_N on phi = 0
  about R_N. The rotation is never interpolated across an anchor change: R_cmd =
  Exp(phi) R_a is continuous at every waypoint because phi = d_i there and
  Exp(d_i) R_i = R_{i+1}.

What does not move (the sampled orientation's anchor R_0, constant blocks) is in r at
t = 0 (:attr:`Command.r0`), which the loop starts from. Layout: the number of pieces, then
each piece as a header of HEADER entries (kind, N, d, the offsets in r of position, rate,
acceleration and anchor, -1 for none), its N + 1 knots and its coefficients (segment by
segment, N x 6 x d for POLY; N x 3, then (N + 1) x 9 anchors for GEODESIC).
"""

from __future__ import annotations

import numpy as np

from .sampled import SampledRotation
from .spline import Hermite5
from .waypoints import WaypointRotation

POLY, GEODESIC = 0, 1
HEADER = 7
MAX_PIECES = 8  # NSCTRL_MAX_PIECES of nsctrl/csrc/nsctrl_module.h


def poly_piece(curve: Hermite5, pos: int, vel: int, acc: int) -> np.ndarray:
    """A POLY piece: the quintics of ``curve`` written at the offsets pos, vel, acc of r."""
    _, N, d = curve.coef.shape
    head = [POLY, N, d, pos, vel, acc, -1]
    return np.concatenate([head, curve.t, curve.coef.transpose(1, 0, 2).ravel()])


def geodesic_piece(rot: WaypointRotation, pos: int, vel: int, acc: int, anchor: int) -> np.ndarray:
    """A GEODESIC piece: the segment geodesics of ``rot`` and their anchors."""
    N = len(rot.d)
    head = [GEODESIC, N, 3, pos, vel, acc, anchor]
    anchors = rot.R.transpose(0, 2, 1).reshape(-1)  # each R column-major
    return np.concatenate([head, rot.t, rot.d.ravel(), anchors])


def command_table(task: Hermite5 | None, rotation, joints: Hermite5 | None, offsets: dict,
                  p: int) -> np.ndarray:
    """The table of a command's moving parts: the task position curve, the orientation
    (a WaypointRotation or SampledRotation) and the joint curve, each None when constant;
    ``offsets`` the slices of r by block, p the task's position coordinates. A constant
    command gives the table of no pieces, ``[0.0]``."""
    o, pieces = offsets, []
    if task is not None:
        pieces.append(poly_piece(task, o["x_cmd"].start, o["xd_cmd"].start, o["xdd_cmd"].start))
    if isinstance(rotation, WaypointRotation):
        pieces.append(geodesic_piece(rotation, o["phi_cmd"].start, o["xd_cmd"].start + p,
                                     o["xdd_cmd"].start + p, o["R_a"].start))
    elif isinstance(rotation, SampledRotation):
        pieces.append(poly_piece(rotation.curve, o["phi_cmd"].start, o["xd_cmd"].start + p,
                                 o["xdd_cmd"].start + p))
    elif rotation is not None:
        raise TypeError(f"no command table for an orientation of type {type(rotation).__name__}")
    if joints is not None:
        pieces.append(poly_piece(joints, o["q_cmd"].start, o["qd_cmd"].start, o["qdd_cmd"].start))
    assert len(pieces) <= MAX_PIECES
    return np.ascontiguousarray(np.concatenate([[float(len(pieces))], *pieces]), dtype=float)
