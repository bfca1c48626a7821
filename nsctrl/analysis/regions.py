"""Regions: the configurations over which the analysis evaluates its conditions.

A region is an array of joint configurations (rows, rad) chosen by the caller: the
configurations a run visits (:func:`region_from_result`) or a sampled box of joint
space (:func:`region_box`). Every "over the region" maximum or minimum of the
analysis is an estimate from these samples, not a bound over the continuum.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Robot

#: Default largest number of configurations taken from a run by region_from_result.
MAX_REGION = 10_001


def region_from_result(result, max_points: int = MAX_REGION) -> np.ndarray:
    """The configurations a run visited, q(0) first.

    Parameters
    ----------
    result : Result or TorquePIDResult
        A run (``result.q`` (N, n) rad, ``result.scenario.q0``). Non-finite rows
        (the end of a diverged run) are dropped.
    max_points : int
        At most this many configurations, equally spaced in sample index and
        including the first and the last (a 60 000-step run is thinned).

    Returns
    -------
    ndarray, (M, n), rad
        ``q(0)`` followed by the visited configurations.
    """
    q = np.asarray(result.q, float)
    q = q[np.all(np.isfinite(q), axis=1)]
    if len(q) > max_points:
        q = q[np.unique(np.linspace(0, len(q) - 1, max_points).round().astype(int))]
    q0 = np.asarray(result.scenario.q0, float)
    if len(q) == 0 or not np.array_equal(q[0], q0):
        q = np.vstack([q0, q])
    return q


def region_box(robot: Robot, lo=-math.pi, hi=math.pi, samples: int = 2000, seed: int = 0) -> np.ndarray:
    """Uniformly sampled configurations of the box lo <= q <= hi.

    Parameters
    ----------
    robot : Robot
        Gives the number of joints n.
    lo, hi : float or array of n floats, rad
        Bounds of the box (scalars apply to every joint); default the whole joint
        space [-pi, pi]^n of the planar arm.
    samples : int
        Number of configurations (>= 1).
    seed : int
        Seed of the random generator (the same seed gives the same region).

    Returns
    -------
    ndarray, (samples, n), rad
    """
    lo = np.broadcast_to(np.asarray(lo, float), (robot.n,))
    hi = np.broadcast_to(np.asarray(hi, float), (robot.n,))
    if samples < 1 or not np.all(np.isfinite(lo) & np.isfinite(hi) & (lo <= hi)):
        raise ValueError(f"region box: need samples >= 1 and finite lo <= hi, got samples = "
                         f"{samples}, lo = {lo.tolist()}, hi = {hi.tolist()}")
    return np.random.default_rng(seed).uniform(lo, hi, size=(samples, robot.n))


def as_region(region) -> np.ndarray:
    """A region as an (M, n) float array of finite configurations (one configuration: one row).

    Parameters
    ----------
    region : array_like, (M, n) or (n,), rad
        Joint configurations, one per row.

    Returns
    -------
    ndarray, (M, n), rad

    Raises
    ------
    ValueError
        If it is empty or has a non-finite entry.
    """
    q = np.atleast_2d(np.asarray(region, float))
    if q.shape[0] == 0 or not np.all(np.isfinite(q)):
        raise ValueError("region: expected a non-empty array of finite configurations")
    return q
