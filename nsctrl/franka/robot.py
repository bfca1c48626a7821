"""The arm through pylibfranka (Franka Robotics' Python bindings of libfranka; ``nsctrl[franka]``).

:func:`connect` opens the connection (one line on failure), :class:`RobotIO` is the
torque loop's view of the robot (``readOnce`` / ``writeOnce``), :func:`reflex_of` names
the cause of a ``ControlException`` or ``NetworkException``.
"""

from __future__ import annotations

import time

import numpy as np

INSTALL = "pip install 'nsctrl[franka]' (pylibfranka, Franka Robotics' libfranka bindings)"


class CheckError(RuntimeError):
    """A check before the motion failed: one line, exit 2, nothing moved."""


def pylibfranka():
    """The pylibfranka module, or CheckError saying how to install it."""
    try:
        import pylibfranka as franka
    except ImportError:
        raise CheckError(f"pylibfranka is not installed: {INSTALL}") from None
    return franka


def connect(host: str, realtime: str):
    """``pylibfranka.Robot(host, RealtimeConfig)``; CheckError with one line when the host
    refuses or real-time scheduling is not available."""
    franka = pylibfranka()
    config = franka.RealtimeConfig.kEnforce if realtime == "enforce" else \
        franka.RealtimeConfig.kIgnore
    try:
        return franka.Robot(host, config)
    except franka.RealtimeException as exc:
        raise CheckError(f"{host}: {exc} (a real-time kernel is needed for --realtime enforce; "
                         "a simulator such as franka-sim needs --realtime ignore)") from None
    except (franka.NetworkException, franka.FrankaException, RuntimeError) as exc:
        raise CheckError(f"cannot connect to {host}: {exc}") from None


def is_fault(exc: BaseException) -> bool:
    """Whether ``exc`` is libfranka's reflex or network error (a fault ending the motion)."""
    franka = pylibfranka()
    return isinstance(exc, (franka.ControlException, franka.NetworkException,
                            franka.CommandException, franka.FrankaException))


def reflex_of(exc: BaseException) -> str:
    """The cause of a fault in one line (libfranka's message names the reflex)."""
    text = " ".join(str(exc).split())
    kind = type(exc).__name__
    return f"{kind}: {text}" if text else kind


class RobotIO:
    """The torque loop's robot: ``readOnce`` -> (q, dq, Duration in ms), ``writeOnce`` of the
    sent torque (``motion_finished`` on the last cycle), and tau_J, the external-torque
    estimate and the command success rate of the last state into the recorder. ``t_read``
    is the clock (ns) as readOnce returns, ``t_write`` as writeOnce is called: the cycle's
    compute time between them includes the conversions to and from pylibfranka's types."""

    def __init__(self, control):
        franka = pylibfranka()
        self.control, self._torques, self.state = control, franka.Torques, None
        self._clock = time.perf_counter_ns
        self.t_read = self.t_write = 0

    def read(self):
        state, duration = self.control.readOnce()
        self.t_read = self._clock()
        self.state = state
        return np.asarray(state.q, float), np.asarray(state.dq, float), duration.to_sec() * 1e3

    def write(self, tau, finished: bool) -> None:
        command = self._torques(tau)
        command.motion_finished = finished
        self.t_write = self._clock()
        self.control.writeOnce(command)

    def extras(self, rec, k: int) -> None:
        st = self.state
        rec.tau_J[k] = st.tau_J
        rec.tau_ext[k] = st.tau_ext_hat_filtered
        rec.success[k] = st.control_command_success_rate
