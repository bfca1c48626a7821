"""The whole check of one scenario: Assumptions 1-4 of its PID gains and its sampled-loop margins."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spec import Scenario
from ..controller import nominal_inertia
from ..dob import DOBMargin, dob_margin
from ..model import Robot
from .assumptions import (AlphaInterval, alpha_interval, assumption1, assumption2, assumptions34,
                          cross_term_radius)
from .margins import sampled_loop_limit
from .regions import as_region


@dataclass(frozen=True)
class Analysis:
    """Assumptions 1-4 and the DOB margin of one scenario over one region.

    Attributes
    ----------
    scenario : str
    controller : str or None
        The controller whose gains were checked (None: the scenario has no PID).
    kind : str or None
        ``"pid"`` (31) or ``"torque-pid"`` (20), None without a PID.
    note : str
        Which assumptions apply to which controller.
    region : ndarray (M, n), rad
    region_label : str
        How the region was chosen.
    gravity : float, m/s^2
    assumptions : dict of str to dataclass or None
        ``"1"`` :class:`GainDefiniteness`, ``"2"`` :class:`GravityCondition`,
        ``"3"``, ``"4"`` :class:`AlphaCondition`; None when there is no PID.
    alpha : AlphaInterval or None
    dob : DOBMargin
    radius30 : float or None, rad
        :func:`cross_term_radius` at the alpha tested (None when there is no PID).
    dob_loop_limit : float or None, rad/s
        :func:`sampled_loop_limit` of the scenario's selected sampled controller (pid or
        nso) holding the arm at the DOB's worst configuration; None for a torque-pid.
    """

    scenario: str
    controller: str | None
    kind: str | None
    note: str
    region: np.ndarray
    region_label: str
    gravity: float
    assumptions: dict | None
    alpha: AlphaInterval | None
    dob: DOBMargin
    radius30: float | None = None
    dob_loop_limit: float | None = None


PID_KINDS = ("pid", "torque-pid")


def pid_controller(scenario: Scenario) -> str | None:
    """The controller whose gains Assumptions 1-4 concern: the selected one if it is a
    PID (``pid`` (31) or ``torque-pid`` (20)), else the scenario's first PID, else None."""
    named = dict(scenario.controllers)
    names = [scenario.controller] + list(scenario.controller_names())
    return next((k for k in names if named[k].kind in PID_KINDS), None)


def analyse(robot: Robot, K_P, K_I, K_D, q_cmd, region, alpha: float | None = None) -> dict:
    """Assumptions 1-4 for gains (20)/(31) and a constant command over a region.

    Returns
    -------
    dict
        ``{"1": GainDefiniteness, "2": GravityCondition, "3": AlphaCondition,
        "4": AlphaCondition, "interval": AlphaInterval, "radius30": float or None}``.
    """
    interval = alpha_interval(robot, K_P, K_I, K_D, region)
    a3, a4 = assumptions34(interval, alpha)
    radius = None if a3.alpha is None else cross_term_radius(robot, K_D, a3.alpha, region)
    return {"1": assumption1(K_P, K_I, K_D), "2": assumption2(robot, K_P, q_cmd, region),
            "3": a3, "4": a4, "interval": interval, "radius30": radius}


def analyse_scenario(scenario: Scenario, region, region_label: str = "",
                     robot: Robot | None = None, controller: str | None = None) -> Analysis:
    """Assumptions 1-4 of the scenario's PID gains and its DOB margin over ``region``.

    The gains are those of ``controller`` (a name in the scenario; if it is not a PID
    the assumptions do not apply), default :func:`pid_controller`; the command is the final
    ``null.q_cmd`` (Proposition 1 is a regulator result); alpha is the
    torque-pid's, or :func:`common_alpha` for a ``pid`` (the chapter gives none).
    J_n is :func:`nsctrl.controller.nominal_inertia` (default diag R(q(0))).
    """
    robot = robot if robot is not None else Robot(scenario.robot)
    Q = as_region(region)
    dob = dob_margin(robot, nominal_inertia(scenario, robot), scenario.Ts, scenario.dob.g_dis, Q)
    loop = (sampled_loop_limit(scenario, robot, dob.worst_q)
            if scenario.gains.kind in ("pid", "nso") else None)
    name = pid_controller(scenario) if controller is None else controller
    selected = scenario.gains.kind
    if name is not None and dict(scenario.controllers)[name].kind not in PID_KINDS:
        name = None
    if name is None:
        note = (f"no PID controller in this scenario (controllers: "
                f"{', '.join(scenario.controller_names())}): Assumptions 1-4 and Proposition 1 concern "
                "the PID (20)/(31), not the null-space observer approach (32); the DOB margin applies "
                "to both sampled controllers (pid, nso)")
        return Analysis(scenario.name, None, None, note, Q, region_label, scenario.robot.gravity,
                        None, None, dob, dob_loop_limit=loop)
    gains = dict(scenario.controllers)[name]
    kind = gains.kind
    found = analyse(robot, gains.K_P, gains.K_I, gains.K_D, scenario.null.q_cmd, Q,
                    getattr(gains, "alpha", None))
    interval, radius = found.pop("interval"), found.pop("radius30")
    if kind == "pid":
        note = ("Assumptions 1-4 checked for the gains of the null-space PID (31) as in the torque-level "
                "loop (23) of Proposition 1 (robot R(q), g(q)); the alpha interval is also given for "
                "(31) itself, J_vn = I in place of R(q); behind the joint DOB g(q) is cancelled and (24) "
                "reduces to e^T K_P e >= 0")
    else:
        note = ("Assumptions 1-4 checked for the torque-level PID (20) of the loop (23); the joint "
                "DOB is not part of (23): its margin concerns the sampled controllers pid/nso")
    if name != scenario.controller:
        note += f"; the selected controller {scenario.controller!r} ({selected}) is not a PID"
    return Analysis(scenario.name, name, kind, note, Q, region_label, scenario.robot.gravity,
                    found, interval, dob, radius, loop)
