"""Checks around a run: the feasibility of a scenario before it runs, and the likely
cause of a divergence after.

:func:`check_feasible` rejects, with a one-line :class:`~nsctrl.spec.ConfigError`
naming the field, a command out of reach, q(0) outside the joint limits or a singular
J J^T at q(0); :func:`likely_cause` words the diagnosis of a diverged run.
"""

from __future__ import annotations

import numpy as np

from .spec import ConfigError, Scenario
from .controller import Controller
from .dob import dob_margin
from .model import Robot
from .trajectory.command import check_paths, resolve


def cond_JJT(robot: Robot, q, task: str = "position") -> float:
    """Condition number of J(q) J(q)^T of a task (infinite at a singular configuration)."""
    J = robot.task_jacobian(q, task)
    return float(np.linalg.cond(J @ J.T))


def cond_estimate(robot: Robot, q, task: str = "position") -> float:
    """The laws' estimate of cond(J J^T) at q, what they record as ``cond_JJT`` and compare
    with ``singularity.cond_max`` (docs/controller.md, step 6): cond(J J^T) itself for a
    2 x 2 J J^T (planar arm), else kappa_F = ||J J^T||_F ||(J J^T)^-1||_F, with
    cond(J J^T) <= kappa_F <= m cond(J J^T) (infinite at a singular configuration).
    """
    J = robot.task_jacobian(q, task)
    A = J @ J.T
    if len(A) == 2:
        return float(np.linalg.cond(A))
    try:
        return float(np.linalg.norm(A) * np.linalg.norm(np.linalg.inv(A)))
    except np.linalg.LinAlgError:
        return float("inf")


def likely_cause(ctrl: Controller, q_last) -> str:
    """The likely cause of a divergence that ended at ``q_last`` (rad), as one clause.

    The joint observer's sampling margin (:func:`nsctrl.dob.dob_margin`) when it is 1.5 or
    more, a singular configuration when cond(J J^T) > 1e6, else the gains.

    Parameters
    ----------
    ctrl : Controller
        The run's controller (its scenario, model and parameter vector c).
    q_last : array of n floats, rad
        The last recorded configuration (non-finite entries: no margin is evaluated).
    """
    sc = ctrl.scenario
    J_n = ctrl.model.lib.unpack(ctrl.law, "c", ctrl.c)["J_n"]
    if np.all(np.isfinite(q_last)):
        m = dob_margin(ctrl.model, J_n, sc.Ts, sc.dob.g_dis, q_last).margin
        if m >= 1.5:
            return (f"likely cause: the joint disturbance observer's sampling margin, "
                    f"Ts*g_dis*rho(J_n R^-1) = {m:.2f} (the observer alone is stable below 2, the "
                    "whole loop somewhat lower): lower dob.g_dis or Ts (python -m nsctrl.check shows "
                    "the limits)")
        if cond_JJT(ctrl.model, q_last, sc.work.task) > 1e6:
            return "likely cause: a singular configuration (J J^T ill-conditioned)"
    return "likely cause: gains too high for Ts, or an unstable null-space loop; check the gains"


def check_feasible(scenario: Scenario, robot: Robot) -> None:
    """Reject, before anything runs, a scenario the arm cannot do.

    Raises :class:`~nsctrl.spec.ConfigError` naming the field when the position
    command lies outside the reach (planar: the annulus; spatial: the ball about the
    first joint whose radius is the length of the chain of joint origins at q(0)),
    when q(0) is outside a joint's position limits, or when J J^T is singular at q(0)
    (the laws' condition estimate, :func:`cond_estimate`, above ``singularity.cond_max``).
    A moving command (nsctrl/trajectory/) is checked point by point as well
    (:func:`~nsctrl.trajectory.command.check_paths`, after making a relative path absolute).
    """
    scenario = resolve(scenario, robot)
    check_paths(scenario, robot)
    file = scenario.path or scenario.name
    x_cmd, spec = scenario.work.x_cmd, robot.spec
    problem = spec.reach_problem(x_cmd, robot.points(scenario.q0).tolist())
    if problem:
        raise ConfigError(file, f"work.{spec.position_key}", x_cmd, problem)
    lim = robot.limits
    for i, (v, lo, hi) in enumerate(zip(scenario.q0, lim.lower, lim.upper)):
        if not lo <= v <= hi:
            raise ConfigError(file, f"initial.q[{i}]", v, f"outside the position limits "
                              f"[{lo:g}, {hi:g}] of {robot.joint_names[i]}")
    cond = cond_estimate(robot, scenario.q0, scenario.work.task)
    if not cond <= scenario.singularity.cond_max:
        raise ConfigError(file, "initial.q", scenario.q0,
                          f"J J^T is singular there (condition number {cond:.3g} > "
                          f"singularity.cond_max = {scenario.singularity.cond_max:g})")
