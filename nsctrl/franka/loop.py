"""The 1 kHz torque loop: one code path for the robot and for nsctrl's simulation of it.

Each cycle (docs/franka.md): read the state (libfranka's ``readOnce``, or the simulated
plant), then one compiled call (``csrc/cycle.c``): the generated controller step
(:class:`nsctrl.Controller`'s law, parameter row k of
:func:`~nsctrl.franka.commands.parameter_table`), the torque limits and the observer's
correction (settings of :class:`~nsctrl.franka.safety.TorqueLimiter`), the guards
(:class:`~nsctrl.franka.safety.Guards`) and the recording; then write the torque
(``motion_finished`` on the last cycle, at a guard, or when a stop was asked for). The
compute time of a cycle is from the state's arrival to the write call. The loop runs with
the garbage collector off and allocates only what the robot's bindings return.

:class:`PlantIO` is the simulated robot: nsctrl's generated plant with the scenario's
``[plant]`` armature, damping and friction and without gravity (the Franka compensates it),
integrated by RK4 with the torque held over the cycle.
"""

from __future__ import annotations

import gc
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from ..model import Robot


class Recorder:
    """Every cycle's signals in preallocated arrays (rows 0..k-1 are complete).

    t (s), q (rad), dq (rad/s), tau_law (the law's torque before the limits), tau (sent),
    tau_J (measured), tau_ext (the robot's external-torque estimate), N m; y and s (the
    controller's diagnostics and state after the step), bite (largest torque cut by a limit,
    N m), compute_us (state arrival -> write call), duration_ms (libfranka's Duration since
    the previous state), success (control command success rate).

    The arrays are written through once here, before any cycle: ``np.zeros`` maps fresh
    pages that the kernel supplies (and zeroes, 2 MB at a time where transparent huge pages
    are on) at their first write, which would otherwise fall inside the real-time loop, every
    few cycles (a 60 s run of the FR3 records tens of MB).
    """

    def __init__(self, rows: int, n: int, ny: int, ns: int):
        def z(*shape):
            a = np.empty(shape)
            a.fill(0.0)  # every page written now, not in the loop
            return a

        self.t, self.q, self.dq, self.tau_law, self.tau = z(rows), z(rows, n), z(rows, n), \
            z(rows, n), z(rows, n)
        self.tau_J, self.tau_ext, self.y, self.s = z(rows, n), z(rows, n), z(rows, ny), z(rows, ns)
        self.bite, self.compute_us, self.duration_ms, self.success = z(rows), z(rows), z(rows), \
            z(rows)
        self.k = 0

    NAMES = ("t", "q", "dq", "tau_law", "tau", "tau_J", "tau_ext", "y", "s", "bite",
             "compute_us", "duration_ms", "success")

    def arrays(self) -> dict[str, np.ndarray]:
        """The complete rows (copies)."""
        return {name: getattr(self, name)[:self.k].copy() for name in self.NAMES}


@dataclass
class Stop:
    """Set ``requested`` (a signal handler) to finish the motion at the next cycle."""

    requested: bool = False
    signal: int = 0


@dataclass(frozen=True)
class Outcome:
    """How a loop ended: ``done`` (duration over), ``stopped`` (a stop was asked for) or
    ``guard`` (with the guard's line in ``message``); cycles run."""

    reason: str
    cycles: int
    message: str = ""


def bind_cycle(law: "Law", limiter, guards, rec: Recorder, s: np.ndarray):
    """The compiled cycle (``csrc/cycle.c`` through :meth:`nsctrl.library.Library.cycle`) of
    ``law`` with the limiter's and the guards' settings, writing the recorder's arrays and
    updating the controller state ``s`` in place."""
    return law.lib.cycle(
        law=law.name, p=law.p, C=law.C, Rt=law.Rt, s=s, Ts=law.Ts, rate_step=limiter.step,
        tau_max=limiter.tau_max, clip_effort=limiter.clip_effort, gain=limiter.gain,
        xi=limiter.xi.start, q_lower=guards.lo, q_upper=guards.hi, dq_max=guards.vmax,
        sent=limiter.sent, rec_t=rec.t, rec_q=rec.q, rec_dq=rec.dq, rec_tau_law=rec.tau_law,
        rec_tau=rec.tau, rec_y=rec.y, rec_s=rec.s, rec_bite=rec.bite)


def run(io, law, limiter, guards, rec: Recorder, stop: Stop) -> Outcome:
    """Run the loop until the parameter table ends, a guard trips or a stop is asked for.

    ``law`` is a :class:`Law`; ``io`` has ``read() -> (q, dq, duration_ms)``, ``extras(rec,
    row)`` (tau_J, tau_ext, success into the recorder) and ``write(tau, finished)``, and
    the clock readings ``t_read`` (the state's arrival) and ``t_write`` (just before the
    command goes out), ns: the cycle's compute time is their difference. The
    robot's time is the sum of the Durations (a lost cycle advances the commands by two
    periods, as libfranka's examples do); the law runs at t = k Ts with row k of the
    parameter table. The law, the limits, the guards and the recording of a cycle are one
    compiled call (:func:`bind_cycle`); a non-finite law torque holds the previous command
    and ends the motion like a guard. Exceptions of ``io`` (a reflex, the network)
    propagate; the rows recorded until then stay complete.
    """
    N, R, n = law.C.shape[0] - 1, len(rec.t), len(limiter.sent)
    s = law.s0.copy()
    cycle = bind_cycle(law, limiter, guards, rec, s)
    period_ms, sent = law.Ts * 1e3, limiter.sent
    enabled = gc.isenabled()
    gc.disable()
    try:
        r, k, code = 0, 0, 0
        while True:
            q, dq, dur = io.read()
            if r:
                k = min(N, k + max(1, int(dur / period_ms + 0.5)))
            code = cycle(r, k, q, dq)
            finished = k >= N or stop.requested or code != 0 or r + 1 >= R
            io.write(sent, finished)
            rec.compute_us[r], rec.duration_ms[r] = (io.t_write - io.t_read) * 1e-3, dur
            io.extras(rec, r)
            rec.k = r = r + 1
            if finished:
                break
    finally:
        if enabled:
            gc.enable()
    if code:
        return Outcome("guard", rec.k, guards.message(code, q, dq) if code <= n else
                       "the law's torque is not finite (the previous command held, the motion "
                       "finished)")
    return Outcome("stopped" if stop.requested and k < N else "done", rec.k)


@contextmanager
def realtime_priority(priority: int = 20):
    """SCHED_FIFO at ``priority`` for the calling thread while the loop runs, when the system
    permits it (best effort: libfranka's ``--realtime enforce`` does this on a real-time
    kernel; with ``ignore`` a loaded machine would otherwise stall the loop for tens of ms,
    and the robot aborts after 20 lost cycles). Yields whether it took effect."""
    try:
        old = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, PermissionError, OSError):
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, old[0], old[1])


@contextmanager
def core_awake(lib, enabled: bool = True):
    """The calling thread's core kept out of idle while the loop runs (``csrc/awake.c``
    through :meth:`nsctrl.library.Library.awake`; docs/franka.md, "Timing"): the thread is
    pinned to its core and a spinner at SCHED_IDLE fills that core's idle time, so that the
    state arriving after the ~1 ms wait finds the core running and its caches warm. Yields
    a line for the run's metrics: ``"cpu N"``, ``"off"`` (``enabled`` false) or why the
    system refused (best effort, like :func:`realtime_priority`)."""
    if not enabled:
        yield "off"
        return
    try:
        awake = lib.awake()
    except OSError as exc:
        yield f"not available ({exc})"
        return
    try:
        yield f"cpu {awake.cpu}"
    finally:
        awake.stop()


@dataclass(frozen=True)
class Law:
    """The generated controller step (``name`` in the model's library ``lib``) with its robot
    vector p, parameter table C and command table Rt (rows k), initial state s0 and Ts."""

    lib: object
    name: str
    p: np.ndarray
    C: np.ndarray
    Rt: np.ndarray
    s0: np.ndarray
    Ts: float


def make_law(model: Robot, law: str, C: np.ndarray, Rt: np.ndarray, q0, Ts: float) -> Law:
    """The law ``<kind>_<task>`` of ``model`` (unbound: p and c passed each cycle) with its
    rest-consistent initial state at q0 (docs/controller.md)."""
    init = model.lib.function(f"{law}_init", model.p, C[0])
    s0 = np.asarray(init(np.asarray(q0, float), np.zeros(model.n)), float)
    return Law(lib=model.lib, name=f"{law}_step", p=np.ascontiguousarray(model.p, float),
               C=np.ascontiguousarray(C, float), Rt=np.ascontiguousarray(Rt, float), s0=s0, Ts=Ts)


class PlantIO:
    """The simulated robot: ``plant`` (gravity-free, with its drive terms) from (q0, dq0),
    RK4 with ``substeps`` steps per cycle, the torque held over the cycle."""

    def __init__(self, plant: Robot, q0, dq0, Ts: float, substeps: int = 4, delay: int = 1):
        self.plant, self.Ts, self.substeps = plant, Ts, substeps
        self.q, self.dq = np.array(q0, float), np.array(dq0, float)
        self._rk4 = plant.lib.function("rk4", plant.p)
        self._queue = [np.zeros(plant.n) for _ in range(delay + 1)]
        self.t_read = self.t_write = 0
        self._last = self._queue[0]

    def read(self):
        self.t_read = time.perf_counter_ns()
        return self.q.copy(), self.dq.copy(), self.Ts * 1e3

    def write(self, tau, finished: bool) -> None:
        """Integrate one cycle with the torque sent ``delay`` cycles before (the FCI applies
        a command from the next cycle on: the state of cycle k is published before the
        command answering it arrives)."""
        self.t_write = time.perf_counter_ns()
        self._queue.append(np.array(tau, float))
        self._last = tau = self._queue.pop(0)
        dt = self.Ts / self.substeps
        for _ in range(self.substeps):
            self.q, self.dq = self._rk4(self.q, self.dq, tau, dt)
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.dq))):
            raise FloatingPointError("the simulated plant diverged (a non-finite state)")

    def extras(self, rec: Recorder, k: int) -> None:
        rec.tau_J[k] = self._last
        rec.success[k] = 1.0
