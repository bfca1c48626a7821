"""Sampling margin of the joint disturbance observer (docs/interpretation.md section 3.5).

The observer of docs/controller.md step 9 is a forward-Euler filter at the sampling
period Ts; its loop is stable only while Ts g_dis rho(J_n R(q)^-1) < 2. This module
holds the one evaluation of that margin, used by the divergence diagnosis of
:func:`nsctrl.simulate`, the exported C header, ``python -m nsctrl.check`` and the
analysis (:mod:`nsctrl.analysis.margins`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import Robot

#: DOB sampling limit of Ts g_dis rho(J_n R^-1) (docs/interpretation.md section 3.5).
DOB_LIMIT = 2.0


@dataclass(frozen=True)
class DOBMargin:
    """Sampling margin of the joint DOB: Ts g_dis rho(J_n R(q)^-1) < 2 (docs/interpretation.md section 3.5).

    Attributes
    ----------
    margin : float
        max over the region of Ts g_dis rho(J_n R(q)^-1) (dimensionless).
    stable : bool
        margin < 2.
    worst_q : ndarray, rad
        The configuration of the maximum.
    max_stable_g_dis : float, rad/s
        2 g_dis / margin: the observer is stable over the region for g_dis below it.
    per_q : ndarray (M,)
        The margin at each configuration of the region.
    Ts, g_dis : float
        s, rad/s.
    J_n : ndarray, kg m^2
    """

    margin: float
    stable: bool
    worst_q: np.ndarray
    max_stable_g_dis: float
    per_q: np.ndarray
    Ts: float
    g_dis: float
    J_n: np.ndarray


def dob_margin(robot: Robot, J_n, Ts: float, g_dis: float, region) -> DOBMargin:
    """The DOB sampling margin Ts g_dis rho(J_n R(q)^-1) over a region of configurations;
    R(q) + diag(armature) for a robot with the drive terms of a ``[plant]`` (docs/franka.md).

    The condition concerns the observer mode alone; the sampled velocity feedback of
    the controllers (K_D in (31), K_D^work and the work-space observer) moves that
    mode further out, so the true limit of the closed loop lies a few percent below
    ``max_stable_g_dis`` (:func:`nsctrl.analysis.sampled_loop_limit`,
    tests/test_analysis.py).

    Parameters
    ----------
    robot : Robot
        Its inertia matrix R(q), kg m^2.
    J_n : array of n floats, kg m^2
        The observer's nominal inertia (the diagonal of J_n).
    Ts : float
        Sampling period, s.
    g_dis : float
        Observer cut-off, rad/s.
    region : array (M, n) or (n,), rad
        The configurations (one configuration: a single row).

    Returns
    -------
    DOBMargin
    """
    Q = np.atleast_2d(np.asarray(region, float))
    if Q.ndim != 2 or Q.shape[0] == 0 or Q.shape[1] != robot.n or not np.all(np.isfinite(Q)):
        raise ValueError(f"dob_margin: region must be a non-empty array of finite configurations "
                         f"with {robot.n} columns, got shape {np.shape(region)}")
    J_n = np.asarray(J_n, float)
    armature = getattr(robot.joint_dynamics, "armature", ())  # a plant's drives (docs/franka.md)
    A = np.diag(armature) if len(armature) else 0.0
    per_q = np.array([Ts * g_dis * float(np.max(np.abs(np.linalg.eigvals(
        np.diag(J_n) @ np.linalg.inv(robot.R(q) + A))))) for q in Q])
    worst = int(np.argmax(per_q))
    m = float(per_q[worst])
    return DOBMargin(m, bool(m < DOB_LIMIT), Q[worst].copy(), DOB_LIMIT * g_dis / m, per_q, Ts,
                     g_dis, J_n)
