"""The task error the limit term can cause, bounded by the work-space observer's rejection
(docs/interpretation.md section 7).

The limit acceleration a_L = -dU_L/dq enters qdd_ref projected by the held N = I - J+ J,
so its task-space part J N a_L is zero at the sampling instants; what reaches the task
(the hold over a period, the DOB's realisation, the damped resolution near singular
configurations) is a disturbance d that the work-space observer (12) rejects: with the
joint DOB realising qdd_ref, the observer removes g_W/(s + g_W) [d] and the PD (15) sees
the rest, so on each task axis

    e(s) = h(s) d(s),    h(s) = s / ((s + g_W)(s^2 + K_D^work s + K_P^work)),

and for any d bounded by D the error is bounded by ||h||_1 D (the peak-to-peak gain of h:
the integral of |h(t)|). Taking D = max |J a_L|, the push as if it were not projected at
all, gives a bound that holds whatever the projection leaves. A constant push causes no
error once the observer has settled; only its changes do.
"""

from __future__ import annotations

import numpy as np

from .potential import gradient, spec_position_limits


def rejection_gain(K_P: float, K_D: float, g_W: float, samples: int = 400_001) -> float:
    """||h||_1 = integral of |h(t)| (s^2: m per m/s^2) for one task axis.

    The impulse response of h (modal form of its state-space realisation) is evaluated on
    ``samples`` points up to 40 time constants of the slowest pole and |h| integrated by
    the trapezoidal rule.
    """
    den = np.polymul([1.0, g_W], [1.0, K_D, K_P])  # (s + g_W)(s^2 + K_D s + K_P)
    A = np.zeros((3, 3))
    A[0, 1] = A[1, 2] = 1.0
    A[2] = -den[::-1][:3]
    C = np.array([0.0, 1.0, 0.0])  # the numerator s; impulse into the last state
    w, V = np.linalg.eig(A)
    coef = (C @ V) * np.linalg.solve(V, np.array([0.0, 0.0, 1.0]))
    t = np.linspace(0.0, 40.0 / min(abs(w.real)), samples)
    y = np.abs((np.exp(np.outer(t, w)) @ coef).real)
    return float((t[1] - t[0]) * (y.sum() - (y[0] + y[-1]) / 2))


def limit_task_bound(result, robot) -> dict:
    """The bound ||h||_1 max_t |(J a_L)_i| per task axis of a run with avoidance.

    Parameters
    ----------
    result : Result
        A run (``q``, ``scenario`` with ``[null] limit_margin``).
    robot : Robot
        Its task Jacobian.

    Returns
    -------
    dict
        ``gain`` (||h||_1 per axis, s^2), ``peak_push`` (max |J a_L| per axis, m/s^2 or
        rad/s^2) and ``bound`` (their product per axis, m or rad).
    """
    sc = result.scenario
    w, null = sc.work, sc.null
    lower, upper = spec_position_limits(sc.robot)
    a_L = -gradient(result.q, lower, upper, np.asarray(null.limit_margin), np.asarray(null.limit_gain))
    moving = np.flatnonzero(np.any(a_L != 0, axis=1))
    push = np.zeros(w.m)
    for k in moving:
        push = np.maximum(push, np.abs(robot.task_jacobian(result.q[k], w.task) @ a_L[k]))
    gain = np.array([rejection_gain(kp, kd, w.g_W) for kp, kd in zip(w.K_P, w.K_D)])
    return {"gain": gain, "peak_push": push, "bound": gain * push}
