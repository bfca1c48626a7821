"""Closed-loop simulation: the generated controller against the robot's dynamics (1).

The plant is continuous: (1) is integrated by RK4 (``substeps`` steps per
sampling period) with tau held over each period (zero-order hold). The
controller sees q (quantised when the scenario asks) and dq at the sampling
instants. The loop runs in compiled code (``csrc/loop.c``), in chunks so
that a long run can report progress; Python never runs once per period, nor once per
chunk for a moving command (its polynomials are evaluated in C, ``csrc/command.c``).
The scenario reaches the compiled loop through :func:`nsctrl.controller.loop_vectors`
and :meth:`nsctrl.library.Library.simulate` (named fields). The checks before and
after a run are in :mod:`nsctrl.feasibility`; the torque-level loop (23) is
:mod:`nsctrl.torque_pid`.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np

from .spec import Scenario
from .controller import Controller, loop_vectors
from .feasibility import check_feasible, cond_estimate, likely_cause
from .construction import perturbed
from .model import Robot
from .trajectory.command import resolve
from .recording import CHUNK_ROWS, PREVIEW_POINTS, Recorder, Store, check_chunk_rows, derive

__all__ = ["CHUNK", "Result", "SimulationError", "check_feasible", "n_records", "simulate"]

CHUNK = 20_000  # sampling periods per call into C between progress reports


class SimulationError(RuntimeError):
    """The simulation could not run or diverged; ``result`` holds what was recorded."""

    def __init__(self, message: str, result: "Result | None" = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class Result:
    """Recorded signals of one run (N samples; every ``record_every``-th period and the last),
    as python-control's ``TimeResponseData``: one named array per signal, time first.

    Attributes
    ----------
    scenario : Scenario
        The scenario that ran.
    controller : str
        The controller's name (``pid``, ``nso``).
    t : ndarray
        Sample times, s, shape (N,).
    q, dq : ndarray
        Joint positions (rad) and velocities (rad/s), shape (N, n).
    tau : ndarray
        Commanded joint torques, N m, shape (N, n).
    x, x_cmd : ndarray
        Tip position and its command, m (2 planar, 3 spatial), shape (N, p).
    e_x : ndarray
        Task error x_cmd - x, m, then for the pose task the orientation error
        log(R_cmd R^T), rad, shape (N, m).
    xd : ndarray
        Task velocity, m/s then rad/s, shape (N, m).
    q_cmd : ndarray
        Joint command of the null-space controller, rad, shape (N, n).
    xdd_dis_hat : ndarray
        The work-space observer's disturbance estimate (12), m/s^2 then rad/s^2.
    tau_dis_hat : ndarray
        The joint disturbance observers' estimates, N m, shape (N, n).
    qdd_ref_work, qdd_ref_null, qdd_dis_hat : ndarray
        The work-space and null-space parts of (14) and the null-space observer's estimate
        (32), rad/s^2, shape (N, n).
    z : ndarray
        The PID's integral (31), rad s (zero for the observer), shape (N, n).
    cond_JJT : ndarray
        Condition number of J J^T (the damping's measure), shape (N,).
    state : ndarray
        The controller's state vector s at the end of the run.
    points : ndarray
        Joint and tip positions, m, shape (N, n + 1, d), for drawing.
    tracked : tuple
        The joints with a null-space command.
    tau_ext : ndarray
        Joint torque of the scenario's disturbances on the plant, N m, shape (N, n).
    q_meas, dq_meas : ndarray or None
        What the controller measured, with noise; None without ``[noise]``.
    wall_time : float
        Wall-clock time of the simulation, s.
    completed : bool
        False when the run was stopped before its duration.
    store : Store or None
        Where a run simulated with ``store=`` wrote its signals (:class:`nsctrl.recording.Store`);
        the arrays above are then read-only memory maps of its files (``wall_time`` leaves out
        the time spent writing them, ``store.write_s``). None: in memory.
    """

    scenario: Scenario
    controller: str
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    x: np.ndarray
    e_x: np.ndarray
    xd: np.ndarray
    x_cmd: np.ndarray
    q_cmd: np.ndarray
    xdd_dis_hat: np.ndarray
    tau_dis_hat: np.ndarray
    qdd_ref_work: np.ndarray
    qdd_ref_null: np.ndarray
    qdd_dis_hat: np.ndarray
    z: np.ndarray
    cond_JJT: np.ndarray
    state: np.ndarray
    points: np.ndarray
    tracked: tuple
    tau_ext: np.ndarray = None
    q_meas: np.ndarray | None = None
    dq_meas: np.ndarray | None = None
    wall_time: float = 0.0
    completed: bool = True
    store: Store | None = None

    SIGNALS = ("t", "q", "dq", "tau", "x", "e_x", "xd", "x_cmd", "q_cmd", "xdd_dis_hat",
               "tau_dis_hat", "qdd_ref_work", "qdd_ref_null", "qdd_dis_hat", "z", "cond_JJT",
               "tau_ext")

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded signals by name (what the CLI saves); with measurement noise also the
        measurements the controller saw, q_meas and dq_meas."""
        out = {k: getattr(self, k) for k in self.SIGNALS}
        out.update({k: v for k in ("q_meas", "dq_meas") if (v := getattr(self, k)) is not None})
        return out

    def preview(self) -> "Result":
        """This result, or for a stored one its rows kept in memory for figures
        (:meth:`nsctrl.recording.Store.preview`: evenly spaced, at most about
        ``preview_points``, the last one included)."""
        if self.store is None:
            return self
        from dataclasses import replace

        return replace(self, **self.store.preview(), store=None)


def n_records(n_periods: int, record_every: int) -> int:
    """Samples kept: instants k = 0, r, 2r, ... and the final one k = n_periods."""
    return n_periods // record_every + 1 + (n_periods % record_every != 0)


def simulate(scenario: Scenario, *, plant: Robot | None = None, model: Robot | None = None,
             progress: bool | None = None, dq_limit: float = 1e3, store=None,
             chunk_rows: int = CHUNK_ROWS, preview_points: int = PREVIEW_POINTS) -> Result:
    """Run a scenario's selected controller against the robot's dynamics.

    Parameters
    ----------
    scenario : Scenario
        What to run (robot, gains, commands, Ts, duration, recording).
    plant : Robot, optional
        The simulated robot; default the scenario's robot with its ``[plant]`` errors
        (masses, inertias, payload, the joints' armature, damping and friction). A different ``model`` (the controller's) gives a
        model-error study.
    model : Robot, optional
        The controller's model; default the scenario's robot when its ``[plant]`` makes
        the default plant differ, else the plant.
    progress : bool, optional
        Print a progress line to stderr once the run has taken over a second
        (default: when stderr is a terminal).
    dq_limit : float
        A joint speed above this (rad/s) counts as divergence.
    store : path, optional
        A directory: the signals are written there as the run goes, ``chunk_rows`` rows at
        a time (:class:`nsctrl.recording.Store`), so the memory does not grow with the
        duration; the Result's arrays are read-only memory maps of those files (equal to an
        in-memory run's bit for bit) and ``Result.store`` reads them in blocks. The caller
        owns the directory. Default: every row in memory.
    chunk_rows : int
        Rows per chunk of a stored run (>= 1).
    preview_points : int
        Rows of a stored run kept in memory for its figures (:meth:`Result.preview`).

    Raises
    ------
    ConfigError
        If the scenario is infeasible for the arm (:func:`check_feasible`).
    SimulationError
        On divergence (non-finite state or |dq| > dq_limit), naming the time and
        the likely cause; ``.result`` holds the samples up to then.
    """
    if plant is None:
        plant = Robot(perturbed(scenario.robot, scenario.plant), scenario.plant)
        if model is None and scenario.plant is not None:
            model = Robot(scenario.robot)  # the controller's model; the plant is perturbed
    model = plant if model is None else model
    scenario = resolve(scenario, plant)  # relative paths from the start pose
    check_feasible(scenario, plant)
    vec = loop_vectors(scenario, plant, model)  # once: the controller's part is the same
    ctrl = Controller(scenario, model, vectors=vec)
    if progress is None:
        progress = sys.stderr.isatty()
    total = n_records(scenario.n_periods, scenario.record_every)
    if store is not None:
        chunk_rows = check_chunk_rows(chunk_rows)
        store = Store(store, total, check_chunk_rows(preview_points))
    rows = total if store is None else min(total, chunk_rows + 1)
    rec = _records(scenario, ctrl, vec, rows)
    recorder = Recorder(rec, total, lambda r, m: derive(scenario, ctrl, plant, vec, r, m), store,
                        chunk_rows, last=scenario.n_periods)
    q, dq, s = np.array(scenario.q0, float), np.array(scenario.dq0, float), ctrl.s.copy()
    t0 = time.perf_counter()
    status, k = _run_chunks(scenario, plant, ctrl.kind, vec, recorder, (q, dq, s), progress,
                            dq_limit)
    wall = time.perf_counter() - t0 - (0.0 if store is None else store.write_s)  # the loop's
    every = scenario.record_every
    kept = total if status == 0 else min(total, (k - 1) // every + 1)
    signals = recorder.finish(kept)
    result = Result(scenario=scenario, controller=ctrl.kind, tracked=scenario.tracked,
                    wall_time=wall, completed=status == 0, store=store, **signals)
    if status:
        raise _stop_error(scenario, ctrl, plant, (status, k), q, recorder.last_q(kept), dq_limit,
                          result)
    return result


def _records(scenario: Scenario, ctrl: Controller, vec, R: int) -> dict[str, np.ndarray]:
    """The zeroed arrays of R rows the compiled loop records into (``rec_*`` fields)."""
    n = scenario.n
    ns, ny = (ctrl.model.lib.size(ctrl.law, v) for v in ("s", "y"))
    noisy = bool(np.any(vec.q_std > 0) or np.any(vec.dq_std > 0))
    return {"t": np.zeros(R), "q": np.zeros((R, n)), "dq": np.zeros((R, n)),
            "tau": np.zeros((R, n)), "s": np.zeros((R, ns)), "y": np.zeros((R, ny)),
            "q_meas": np.zeros((R if noisy else 0, n)), "dq_meas": np.zeros((R if noisy else 0, n))}


def _run_chunks(scenario: Scenario, plant: Robot, kind: str, vec, recorder: Recorder, state,
                progress: bool, dq_limit: float) -> tuple[int, int]:
    """The compiled loop in calls of at most CHUNK periods (each within the recorder's chunk
    of rows, written when full), with a progress line on stderr after the first second;
    ``state`` = (q, dq, s), updated in place. Returns (status, k)."""
    N, (q, dq, s), rec, every = scenario.n_periods, state, recorder.rec, scenario.record_every
    fields = vec.loop_fields()
    t0 = time.perf_counter()
    k, status, shown = 0, 0, False
    try:
        while k <= N and status == 0:
            k1 = min(k + CHUNK, N + 1, recorder.limit(every))
            status, k = plant.lib.simulate(
                **fields, k0=k, k1=k1, n_periods=N, substeps=scenario.substeps,
                Ts=scenario.Ts, record_every=every, dq_limit=dq_limit, q=q, dq=dq,
                s=s, rec_t=rec["t"], rec_q=rec["q"], rec_dq=rec["dq"], rec_tau=rec["tau"],
                rec_s=rec["s"], rec_y=rec["y"], rec_q_meas=rec["q_meas"],
                rec_dq_meas=rec["dq_meas"], rec_row0=recorder.row0)
            if status == 0:
                recorder.after_call(k, every)
            elapsed = time.perf_counter() - t0
            if progress and elapsed > 1.0:
                shown = True
                print(f"\r  {scenario.name}/{kind}: {min(k, N) / N:6.1%} "
                      f"({min(k, N) * scenario.Ts:.2f} of {scenario.duration:g} s simulated, "
                      f"{elapsed:.1f} s)", end="", file=sys.stderr, flush=True)
    finally:  # end the progress line, also when interrupted
        if shown:
            print(file=sys.stderr)
    return status, k


def _stop_error(scenario, ctrl, plant, stop, q, q_last, dq_limit, result) -> SimulationError:
    """The error of a loop that stopped with ``stop`` = (status, k) at plant state q."""
    status, k = stop
    where = f"{scenario.name}/{ctrl.kind}"
    if status == 4:
        lim = plant.limits
        i = int(np.argmax(np.maximum(lim.lower - q, q - lim.upper)))
        return SimulationError(
            f"{where}: stopped at t = {k * scenario.Ts:.4f} s: joint "
            f"{plant.joint_names[i]} left its position limits [{lim.lower[i]:g}, {lim.upper[i]:g}] "
            f"(q = {q[i]:.4g}) (set limits.action = \"report\" to go on)", result)
    if status == 3:
        cond = cond_estimate(ctrl.model, q, scenario.work.task)  # what the law compared
        return SimulationError(
            f"{where}: stopped at t = {k * scenario.Ts:.4f} s: near-singular configuration, "
            f"cond(J J^T) = {cond:.6g} > singularity.cond_max = {scenario.singularity.cond_max:g} "
            "(set singularity.action = \"damp\" to continue with a damped pseudo-inverse)", result)
    what = "a non-finite state" if status == 1 else f"a joint speed above {dq_limit:g} rad/s"
    return SimulationError(f"{where}: diverged at t = {k * scenario.Ts:.4f} s "
                           f"({what}); {likely_cause(ctrl, q_last)}", result)
