"""The Lyapunov function (27) and its rate (28)-(30) along a torque-level run of (23)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Robot


@dataclass(frozen=True)
class LyapunovSummary:
    """(27)-(30) along a run of (23) (:func:`nsctrl.torque_pid.simulate_torque_pid`).

    Attributes
    ----------
    steps : int
        Recorded RK4 steps (every step of the run).
    ad_vs_28 : float
        max over the steps of |dS_ad - dS28| / max(|dS_ad|, |dS28|): the AD
        derivative of (27) along (23) against the formula (28).
    integral_error : float
        max over t of |int_0^t (28) dt - (S(t) - S(0))| / (max S - min S), the
        integral by the trapezoidal rule over the steps.
    violations29, violations30 : int
        Steps where (28) > (29), (28) > (30) (beyond 1e-12 relative).
    t29, t30 : tuple of float or None, s
        First and last time of those steps.
    cross_positive : int
        Steps where the cross term alpha e^T(-Rdot/2 + S) dq that (30) drops is > 0:
        there (30) does not follow from (29) by dropping it.
    max_cross : float, W
    max_dq : float, rad/s
    final_error : float, rad
        max |q_cmd - q| at the end.
    S_initial, S_final : float, J
    S_min, t_S_min : float, J and s
        The smallest S along the run and when; S_min < S_final means S rose on the
        way to the equilibrium ((28) > 0 there).
    S_equilibrium : float or None, J
        (27) at the equilibrium (K_I^-1 g(q_cmd), q_cmd, 0):
        alpha/2 g^T K_I^-1 g + U(q_cmd); (27) is centred only if this is 0.
    """

    steps: int
    ad_vs_28: float
    integral_error: float
    violations29: int
    t29: tuple | None
    violations30: int
    t30: tuple | None
    cross_positive: int
    max_cross: float
    max_dq: float
    final_error: float
    S_initial: float
    S_final: float
    S_min: float
    t_S_min: float
    S_equilibrium: float | None


def lyapunov_summary(tresult, robot: Robot | None = None, rtol: float = 1e-12) -> LyapunovSummary:
    """Compare (28), (29), (30) and the AD rate of (27) along a torque-level run."""
    r = tresult
    robot = robot if robot is not None else Robot(r.scenario.robot)
    scale = np.maximum(np.abs(r.dS_ad), np.abs(r.dS28))
    ad = float(np.max(np.abs(r.dS_ad - r.dS28) / np.where(scale > 0, scale, 1.0)))
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (r.dS28[1:] + r.dS28[:-1]) * np.diff(r.t))])
    span = float(np.ptp(r.S27)) or 1.0

    def above(bound):  # (28) > bound beyond rounding
        return r.dS28 > bound + rtol * np.maximum(np.abs(bound), np.abs(r.dS28))

    def times(mask):  # first and last time of the steps in mask
        return (float(r.t[mask][0]), float(r.t[mask][-1])) if mask.any() else None

    v29, v30 = above(r.bound29), above(r.bound30)
    q_cmd = np.asarray(r.q_cmd[-1], float)
    S_eq = None
    if np.all(r.K_I > 0):
        g = robot.g(q_cmd)
        S_eq = float(r.alpha / 2 * g @ (g / r.K_I) + robot.U(q_cmd))
    return LyapunovSummary(
        steps=len(r.t), ad_vs_28=ad,
        integral_error=float(np.max(np.abs(integral - (r.S27 - r.S27[0]))) / span),
        violations29=int(v29.sum()), t29=times(v29), violations30=int(v30.sum()), t30=times(v30),
        cross_positive=int((r.cross > 0).sum()), max_cross=float(r.cross.max()),
        max_dq=float(np.abs(r.dq).max()), final_error=float(np.abs(r.q_cmd[-1] - r.q[-1]).max()),
        S_initial=float(r.S27[0]), S_final=float(r.S27[-1]), S_min=float(r.S27.min()),
        t_S_min=float(r.t[np.argmin(r.S27)]), S_equilibrium=S_eq)
