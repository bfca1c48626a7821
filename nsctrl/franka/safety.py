"""What the robot needs between the law and the wire: torque limits and guards (docs/franka.md).

* :class:`TorqueLimiter`: the sent torque changes by at most ``torque_rate`` Ts per cycle
  per joint (the FCI aborts above 1000 N m/s), starting from zero, and stays within the
  effort limits; the joint disturbance observer is then fed the torque actually sent
  (docs/controller.md, "On the robot"), so a limit that bites causes no wind-up.
* :class:`Guards`: a joint nearer its position limit than ``joint_margin`` or faster than
  ``velocity_fraction`` of its velocity limit ends the motion, naming the joint.

Both are settings of the compiled cycle (``csrc/cycle.c``): the 1 kHz loop allocates
nothing for them.
"""

from __future__ import annotations

import numpy as np

from ..library import offset as layout_offset


class TorqueLimiter:
    """The per-cycle torque rate and effort limits, and the observer's correction.

    The settings of the compiled cycle (``csrc/cycle.c``, ``limit``), which each cycle
    computes tau_sent = clip(tau, prev - rate Ts, prev + rate Ts) (prev the previous sent
    torque, zero before the first cycle), then clip(tau_sent, -tau_max, tau_max) unless the
    law clips already, and corrects the observer: its update (docs/controller.md step 9) is
    linear in the applied torque, xi_d' = xi_d + Ts g_dis (tau + ...), so replacing the
    law's tau by the sent one adds Ts g_dis (tau_sent - tau) to the block ``xi_d`` of the
    state. The largest |tau - tau_sent| (N m) is recorded as the cycle's ``bite``.

    Parameters
    ----------
    n : int
        Joints.
    rate : float
        Largest change of the sent torque per second, N m/s (per cycle: rate Ts).
    tau_max : array
        Effort limits, N m.
    Ts : float
        Sampling period, s.
    g_dis : float
        Joint observer cut-off, rad/s.
    state_layout : list
        The controller state's layout (the observer's block ``xi_d``).
    law_clips : bool
        Whether the law's own torque is within ``tau_max`` already (the scenario's
        ``actuation.torque_limit`` with the same limits).
    """

    def __init__(self, n: int, rate: float, tau_max, Ts: float, g_dis: float, state_layout,
                 law_clips: bool = False):
        self.step = rate * Ts  # N m per cycle
        self.tau_max = np.ascontiguousarray(tau_max, float)
        # a law that clips at tau_max already: the rate clip keeps the sent torque between the
        # previous one and the law's, so within the effort limits
        self.clip_effort = not law_clips
        self.gain = Ts * g_dis  # d xi_d / d tau in step 9 of docs/controller.md
        o = layout_offset(state_layout, "xi_d")
        self.xi = slice(o, o + n)
        self.sent = np.zeros(n)  # the torque to send, written by each cycle


class Guards:
    """Ends the motion before a joint reaches its limits or its speed limit.

    The compiled cycle (``csrc/cycle.c``, ``guard``) tests q against [lo, hi] (the limits
    less the margin) and |dq| against vmax each cycle and returns a code: 1 + j for joint
    j outside [lo, hi] (the first in joint order), -(1 + j) for the joint with the largest
    |dq| / vmax above 1, 0 when every joint is within its guards. ``message(code, q, dq)``
    is the line naming the joint and by how much.
    """

    def __init__(self, names, lower, upper, velocity, margin: float, fraction: float):
        self.names = tuple(names)
        self.lo = np.ascontiguousarray(lower, float) + margin
        self.hi = np.ascontiguousarray(upper, float) - margin
        self.vmax = np.ascontiguousarray(velocity, float) * fraction
        self.margin, self.fraction = margin, fraction
        self.velocity = np.asarray(velocity, float)

    def message(self, code: int, q, dq) -> str:
        """The line for the cycle's guard code (nonzero, |code| <= n) at (q, dq)."""
        j = abs(code) - 1
        if code > 0:
            side = "lower" if q[j] < self.lo[j] else "upper"
            limit = self.lo[j] - self.margin if side == "lower" else self.hi[j] + self.margin
            return (f"joint {self.names[j]} at {q[j]:.4f} rad, nearer its {side} limit "
                    f"{limit:g} rad than the margin {self.margin:g} rad")
        return (f"joint {self.names[j]} at {dq[j]:.3f} rad/s, faster than {self.fraction:g} of "
                f"its velocity limit {self.velocity[j]:g} rad/s")
