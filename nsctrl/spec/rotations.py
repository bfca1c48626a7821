"""Roll-pitch-yaw rotations, in one place: the URDF reader's ``<origin rpy>``
(:mod:`nsctrl.spec.urdf`), the pose task's commanded orientation
(:attr:`nsctrl.spec.task.WorkSpace.rpy`) and the analysis of a run.

The URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll), angles in rad, matrices as
tuples of rows of plain Python floats (so that a model id computed from them does
not depend on a BLAS). Reference: URDF XML specification, http://wiki.ros.org/urdf/XML.
"""

from __future__ import annotations

import math

__all__ = ["rpy_matrix", "matrix_rpy", "transform"]


def rpy_matrix(rpy) -> tuple[tuple[float, ...], ...]:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF convention), rows.

    Parameters
    ----------
    rpy : sequence of 3 float
        Roll, pitch, yaw, rad.
    """
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return ((cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr))


def matrix_rpy(R) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a rotation matrix (rows), the inverse of :func:`rpy_matrix`, rad."""
    return (math.atan2(R[2][1], R[2][2]), -math.asin(max(-1.0, min(1.0, R[2][0]))),
            math.atan2(R[1][0], R[0][0]))


def transform(xyz, rpy) -> tuple[tuple[float, ...], ...]:
    """4 x 4 homogeneous transform (rows, m) of a translation ``xyz`` and a rotation ``rpy``."""
    R = rpy_matrix(rpy)
    return (*(row + (float(x),) for row, x in zip(R, xyz)), (0.0, 0.0, 0.0, 1.0))
