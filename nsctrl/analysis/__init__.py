"""Stability analysis of the chapter's PID (Section 3.2): Assumptions 1-4, Proposition 1.

Proposition 1 states that PID gains chosen by Assumptions 1-4 make the equilibrium
(z, q, dq) = (K_I^-1 g(q_cmd), q_cmd, 0) of the torque-level closed loop (23)
asymptotically stable, with the Lyapunov candidate (27). This module checks a
robot's gains against those assumptions over a *region*, an array of joint
configurations (rows, rad) chosen by the caller: the configurations a run visits
(:func:`region_from_result`) or a sampled box of joint space (:func:`region_box`).
Everything the conditions need is evaluated at the region's configurations only,
so every "over the region" maximum or minimum below is an estimate from those
samples, not a bound over the continuum.

Two readings of the conditions are reported where they differ:

- *torque*: the loop (23), the robot's R(q) and g(q) under the PID torque law (20);
  this is the loop Proposition 1 is stated for, and the verdicts use it;
- *acceleration*: the null-space controller (31) behind the joint disturbance
  observer, where J_vn = I plays the role of R(q) and the observer cancels g(q).

All functions are pure and return frozen dataclasses. Units: q rad, gains as in
the scenario (N m/rad, N m/(rad s), N m s/rad for (20); 1/s^2, 1/s^3, 1/s for
(31)), alpha 1/s, g N m, R kg m^2, S in (27) J and its rate in W.

One module per concept: :mod:`~nsctrl.analysis.regions` (the configurations checked),
:mod:`~nsctrl.analysis.assumptions` (Assumptions 1-4), :mod:`~nsctrl.analysis.margins`
(the joint observer's and the whole sampled loop's margins),
:mod:`~nsctrl.analysis.lyapunov` ((27)-(30) along a run) and
:mod:`~nsctrl.analysis.scenario` (the whole check of a scenario). Every public name
is importable from ``nsctrl.analysis``.
"""

from .assumptions import (GRAVITY_FACTOR, AlphaCondition, AlphaInterval, GainDefiniteness,
                          GravityCondition, alpha_interval, assumption1, assumption2, assumptions34,
                          common_alpha, cross_term_radius)
from .lyapunov import LyapunovSummary, lyapunov_summary
from .margins import (DOB_LIMIT, DOBMargin, central_jacobian, dob_margin, hold_scenario,
                      period_map_radius, sampled_loop_limit, sampled_loop_radius)
from .regions import MAX_REGION, as_region, region_box, region_from_result
from .scenario import PID_KINDS, Analysis, analyse, analyse_scenario, pid_controller

__all__ = ["DOB_LIMIT", "GRAVITY_FACTOR", "MAX_REGION", "PID_KINDS", "AlphaCondition",
           "AlphaInterval", "Analysis", "DOBMargin", "GainDefiniteness", "GravityCondition",
           "LyapunovSummary", "alpha_interval", "analyse", "analyse_scenario", "as_region",
           "assumption1", "assumption2", "assumptions34", "central_jacobian", "common_alpha",
           "cross_term_radius",
           "dob_margin", "hold_scenario", "lyapunov_summary", "pid_controller",
           "period_map_radius", "region_box", "region_from_result", "sampled_loop_limit",
           "sampled_loop_radius"]
