"""Sampled-loop margins: the joint observer's margin and the whole sampled loop's.

The observer-only condition Ts g_dis rho(J_n R(q)^-1) < 2 is :func:`nsctrl.dob.dob_margin`
(re-exported here); :func:`period_map_radius` linearises one period of the whole
sampled loop (the generated controller, :meth:`nsctrl.Controller.period`, then the
plant's RK4 with tau held) and :func:`sampled_loop_limit` finds the largest stable
g_dis from it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..spec import Scenario, matrix_rpy
from ..controller import Controller, nominal_inertia
from ..dob import DOB_LIMIT, DOBMargin, dob_margin
from ..model import Robot

__all__ = ["DOB_LIMIT", "DOBMargin", "dob_margin", "hold_scenario", "central_jacobian",
           "period_map_radius", "sampled_loop_radius", "sampled_loop_limit"]


def hold_scenario(scenario: Scenario, robot: Robot, q) -> Scenario:
    """The scenario holding the arm at rest at q: x_cmd = f(q) (and the orientation of the
    tip at q for the pose task), q_cmd = q, no blend."""
    q = tuple(float(v) for v in q)
    w = scenario.work
    rpy = matrix_rpy(robot.pose(q)[:3, :3].tolist()) if w.rpy is not None else None
    return replace(scenario, q0=q, dq0=(0.0,) * scenario.n,
                   work=replace(w, x_cmd=tuple(robot.fk(q)), xd_cmd=(0.0,) * w.m, rpy=rpy, path=None),
                   null=replace(scenario.null, q_cmd=q, blend_time=0.0, path=None))


def central_jacobian(f, x0: np.ndarray, step: float = 1e-7) -> np.ndarray:
    """The Jacobian of ``f`` at ``x0`` by central differences, the step of entry j being
    ``step * max(1, |x0_j|)``; (len(f(x0)), len(x0))."""
    columns = []
    for j in range(x0.size):
        h = step * max(1.0, abs(x0[j]))
        e = np.zeros_like(x0)
        e[j] = h
        columns.append((f(x0 + e) - f(x0 - e)) / (2 * h))
    return np.stack(columns, axis=1)


def period_map_radius(scenario: Scenario, robot: Robot, step: float = 1e-7) -> float:
    """Spectral radius of the linearised one-period map of the whole sampled loop.

    The state is (q, dq, controller state); one period is the generated controller
    (docs/controller.md) followed by the RK4 plant with tau held. The map is
    linearised at the scenario's rest-consistent initial state (an equilibrium for a
    :func:`hold_scenario`) by central differences; torque limits and quantisation are
    not part of the linearisation. Below 1: the loop is locally stable.
    """
    ctrl = Controller(scenario, robot)
    n, dt = scenario.n, scenario.Ts / scenario.substeps
    x0 = np.concatenate([scenario.q0, scenario.dq0, ctrl.s])

    def F(x):
        q, dq, s = x[:n], x[n:2 * n], x[2 * n:]
        tau, s_next, _ = ctrl.period(q, dq, s, 0.0)
        for _ in range(scenario.substeps):
            q, dq = robot.rk4_step(q, dq, tau, dt)
        return np.concatenate([q, dq, s_next])

    A = central_jacobian(F, x0, step)
    # the integral z_i of a joint with K_I,i = 0 feeds nothing back: a pure integrator
    # (eigenvalue 1) that does not take part in the loop; leave it out
    keep = np.ones(x0.size, bool)
    if ctrl.kind == "pid":
        k = 2 * n + ctrl.model.lib.offset(ctrl.law, "s", "z")
        keep[k:k + n] = np.asarray(scenario.gains.K_I) != 0
    A = A[np.ix_(keep, keep)]
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _held(scenario: Scenario, robot: Robot, q) -> Scenario:
    """The :func:`hold_scenario` at q with the scenario's J_n written into its [dob]."""
    J_n = nominal_inertia(scenario, robot)
    base = hold_scenario(scenario, robot, q)
    return replace(base, dob=replace(scenario.dob, J_n=tuple(J_n)))


def _radius_at(held: Scenario, robot: Robot, g_dis: float) -> float:
    return period_map_radius(replace(held, dob=replace(held.dob, g_dis=g_dis)), robot)


def sampled_loop_radius(scenario: Scenario, robot: Robot, q, g_dis: float | None = None) -> float:
    """Spectral radius of the linearised sampled loop holding the arm at rest at q with the
    scenario's J_n and ``g_dis`` (rad/s; default the scenario's): below 1 it is stable."""
    return _radius_at(_held(scenario, robot, q), robot,
                      scenario.dob.g_dis if g_dis is None else g_dis)


def sampled_loop_limit(scenario: Scenario, robot: Robot, q, rtol: float = 1e-4) -> float:
    """Largest g_dis (rad/s) for which the linearised sampled loop holding the arm at q is
    stable (period-map spectral radius < 1), by bisection.

    Unlike the observer-only condition Ts g_dis rho(J_n R^-1) < 2 (:func:`dob_margin`),
    this includes the controllers' sampled velocity feedback (K_D of (31), K_D^work, the
    work-space observer), which moves the observer mode out: the true limit is lower.
    J_n is the scenario's (default diag R(q(0)) of the scenario, not of q).
    The search starts from a thousandth of the observer-only limit; where the loop is
    unstable there (a J_n far above the arm's inertia needs a fast observer to hide the
    mismatch: the robot scenarios' drives) it starts from the scenario's own g_dis.
    Returns 0 if the loop is unstable at both (the null-space or work-space gains alone
    are unstable at this Ts, or the scenario's g_dis is).
    """
    held = _held(scenario, robot, q)

    def unstable(g):
        return _radius_at(held, robot, g) >= 1.0

    hi = dob_margin(robot, np.asarray(held.dob.J_n), scenario.Ts, scenario.dob.g_dis,
                    [q]).max_stable_g_dis * 1.5
    lo = hi / 1000
    if unstable(lo):
        lo = scenario.dob.g_dis
        if unstable(lo):
            return 0.0
        hi = max(hi, 2 * lo)
    while not unstable(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > rtol * hi:
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return lo
