"""Rotations in NumPy for the command interpolants: Exp, Log, the left Jacobian, rpy.

The same formulas as the generated law's (derive/command.py, derive/controllers.py),
vectorised over a leading axis. Rotation vectors are in the base frame, rad.
"""

from __future__ import annotations

import numpy as np

SERIES_BELOW = 1e-2  # |phi| (rad) below which the Taylor series are used


def skew(v: np.ndarray) -> np.ndarray:
    """[v]_x for v of shape (..., 3): shape (..., 3, 3)."""
    v = np.asarray(v, float)
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def _coefficients(phi: np.ndarray):
    t2 = np.sum(phi * phi, axis=-1)
    th = np.sqrt(np.maximum(t2, SERIES_BELOW**2 / 4))
    small = t2 < SERIES_BELOW**2
    a = np.where(small, 1 - t2 / 6 * (1 - t2 / 20 * (1 - t2 / 42)), np.sin(th) / th)
    b = np.where(small, (1 - t2 / 12 * (1 - t2 / 30 * (1 - t2 / 56))) / 2, (1 - np.cos(th)) / np.maximum(t2, 1e-300))
    c = np.where(small, (1 - t2 / 20 * (1 - t2 / 42 * (1 - t2 / 72))) / 6, (th - np.sin(th)) / (np.maximum(t2, 1e-300) * th))
    return a[..., None, None], b[..., None, None], c[..., None, None]


def exp(phi) -> np.ndarray:
    """Exp(phi) = I + (sin th/th) K + ((1 - cos th)/th^2) K^2 (Rodrigues), K = [phi]_x."""
    phi = np.asarray(phi, float)
    a, b, _ = _coefficients(phi)
    K = skew(phi)
    return np.eye(3) + a * K + b * (K @ K)


def left_jacobian(phi) -> np.ndarray:
    """J_l(phi): the angular velocity of Exp(phi(t)) R_a is J_l(phi) dphi/dt (base frame)."""
    phi = np.asarray(phi, float)
    _, b, c = _coefficients(phi)
    K = skew(phi)
    return np.eye(3) + b * K + c * (K @ K)


def log(R) -> np.ndarray:
    """The rotation vector theta a of R (..., 3, 3) with 0 <= theta <= pi: the shortest
    rotation (near pi the axis from the symmetric part, as derive/controllers.rotation_log)."""
    R = np.asarray(R, float)
    c = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1.0, 1.0)
    v = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0],
                  R[..., 1, 0] - R[..., 0, 1]], -1) / 2
    s = np.linalg.norm(v, axis=-1)
    th = np.arctan2(s, c)
    ratio = np.where(th < 1e-3, 1 + th**2 / 6 + 7 * th**4 / 360, th / np.maximum(s, 1e-300))
    out = ratio[..., None] * v
    B = (R + np.swapaxes(R, -1, -2)) / 2 - c[..., None, None] * np.eye(3)
    k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
    col = np.take_along_axis(B, k[..., None, None], axis=-1)[..., 0]
    dkk = np.take_along_axis(np.diagonal(B, axis1=-2, axis2=-1), k[..., None], axis=-1)[..., 0]
    a = col / np.sqrt(np.maximum((1 - c) * dkk, 1e-300))[..., None]
    sign = np.where(np.sum(a * v, axis=-1) < 0, -1.0, 1.0)
    near_pi = (c < -0.9)[..., None]
    return np.where(near_pi, (th * sign)[..., None] * a, out)


def rpy_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (the URDF convention) for rpy of shape (..., 3)."""
    rpy = np.asarray(rpy, float)
    cr, sr = np.cos(rpy[..., 0]), np.sin(rpy[..., 0])
    cp, sp = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cy, sy = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], -2)


def unwrap(phi: np.ndarray) -> np.ndarray:
    """Rotation vectors (N, 3) made continuous along the rows: each row is replaced by the
    equivalent vector theta a +- 2 pi a closest to the previous row (the same rotation)."""
    out = np.array(phi, float)
    for k in range(1, len(out)):
        th = np.linalg.norm(out[k])
        if th < 1e-12:
            continue
        axis = out[k] / th
        cands = [out[k]] + [axis * (th + 2 * np.pi * j) for j in (-2, -1, 1, 2)]
        out[k] = min(cands, key=lambda c: np.linalg.norm(c - out[k - 1]))
    return out
