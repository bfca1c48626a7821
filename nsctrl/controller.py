"""The chapter's sampled controller (docs/controller.md), as generated C.

:class:`Controller` runs one sampling period per :meth:`Controller.step`:
measurements (q, dq) in, joint torque tau out, so it can drive any plant
(another simulator, hardware). The law itself is the CasADi-generated
``<prefix>_<kind>_<task>_step``: joint disturbance observer, work-space observer with
PD (12), (15), and the null-space PID (31) or the null-space observer (32).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .spec import Scenario
from .library import Library, offset, pack, unpack
from .model import Robot
from .null.potential import limit_values
from .trajectory.command import Command, blend, resolve
from .trajectory.online import OnlineTargets

__all__ = ["Controller", "LoopVectors", "controller_params", "disturbance_vector", "loop_vectors",
           "nominal_inertia", "pack", "unpack"]  # pack, unpack: nsctrl.library's, re-exported

KINDS = ("pid", "nso")
NO_LIMIT = 1e300  # tau_max when the scenario has no torque limit (inputs must be finite)


def nominal_inertia(scenario: Scenario, model: Robot) -> np.ndarray:
    """J_n of the joint observer: dob.J_n, default diag(R(q(0))) (docs/interpretation.md section 3.5), kg m^2."""
    if scenario.dob.J_n is not None:
        return np.asarray(scenario.dob.J_n, float)
    return np.diag(model.R(scenario.q0)).copy()


def controller_params(scenario: Scenario, model: Robot) -> np.ndarray:
    """The parameter vector c of the generated controller for a scenario (docs/controller.md)."""
    kind = scenario.gains.kind
    if kind not in KINDS:
        raise ValueError(f"controller {scenario.controller!r} of kind {kind!r} is not a sampled "
                         f"null-space controller (one of {', '.join(KINDS)})")
    w, gains = scenario.work, scenario.gains
    tau_max = (np.minimum(np.asarray(scenario.robot.tau_max(), float), NO_LIMIT)
               if scenario.actuation.torque_limit else np.full(scenario.n, NO_LIMIT))
    values = {
        "K_Pw": w.K_P, "K_Dw": w.K_D, "g_W": w.g_W,
        "wso_on": float(w.observer), "g_dis": scenario.dob.g_dis,
        "J_n": nominal_inertia(scenario, model), "q_start": scenario.q0,
        "q_final": scenario.null.q_cmd, "T_blend": scenario.null.blend_time,
        "null_ref": float(scenario.null.path is not None),
        "vel_mode": float(scenario.sensing.velocity == "pseudo-diff"), "g_v": scenario.sensing.g_v,
        "tau_max": tau_max, "Ts": scenario.Ts, "cond_max": scenario.singularity.cond_max,
        "damping": scenario.singularity.damping, "K_P": gains.K_P, "K_D": gains.K_D,
    }
    values.update(limit_values(scenario.null, model.limits.lower, model.limits.upper))
    if kind == "pid":
        values["K_I"] = gains.K_I
    else:
        values["g_N"] = gains.g_N
    if not model.lib.has(scenario.law):
        raise ValueError(f"controller {scenario.controller!r}: no generated {scenario.law} law for "
                         f"robot {model.spec.name!r} (model {model.model_id})")
    return model.lib.pack(scenario.law, "c", values)


@dataclass(frozen=True)
class LoopVectors:
    """What a closed loop of a scenario needs, in the form the generated functions take it.

    Attributes
    ----------
    law : str
        ``<kind>_<task>`` (``pid_position``, ``nso_pose``, ...): the generated
        ``<law>_step`` and ``<law>_init``.
    p_plant, p_ctrl : ndarray
        Robot parameter vectors of the simulated plant and of the controller's model.
    c : ndarray
        Controller parameter vector (layout ``layouts["c"]``).
    quantum : ndarray
        Encoder quantum per joint (0: not quantised), rad.
    cond_stop : float
        Stop once cond(J J^T) exceeds it (``singularity.action = "stop"``), else no limit.
    cond_index : int
        Position of cond(J J^T) in the diagnostics y.
    q_lower, q_upper : ndarray
        Joint position limits of the plant (inf where none), rad or m.
    limit_stop : bool
        Stop once a joint leaves its range (``limits.action = "stop"``).
    d : ndarray
        The disturbance vector of the plant's generated ``disturbance`` function (layout
        ``manifest["params"]["disturbance"]["d"]``).
    q_std, dq_std : ndarray
        Measurement noise per joint (0: none), rad and rad/s.
    seed : int
        Seed of the noise.
    layouts : dict
        The manifest's layouts of c, s and y for this controller.
    """

    law: str
    p_plant: np.ndarray
    p_ctrl: np.ndarray
    c: np.ndarray
    quantum: np.ndarray
    cond_stop: float
    cond_index: int
    q_lower: np.ndarray
    q_upper: np.ndarray
    limit_stop: bool
    d: np.ndarray
    q_std: np.ndarray
    dq_std: np.ndarray
    seed: int
    layouts: dict
    command: Command

    #: The fields of :meth:`Library.simulate <nsctrl.library.Library.simulate>` these vectors give.
    LOOP_FIELDS = ("p_plant", "p_ctrl", "c", "quantum", "cond_stop", "cond_index", "q_lower",
                   "q_upper", "limit_stop", "d", "q_std", "dq_std", "seed")

    def loop_fields(self) -> dict:
        """The scenario's part of the compiled loop's named fields: the generated functions
        (controller step, plant, disturbance) and :attr:`LOOP_FIELDS`."""
        return {"step": Library.name(self.law, "step"), "plant": "rk4",
                "disturbance": "disturbance", "r": self.command.r0, "command": self.command.table,
                **{f: getattr(self, f) for f in self.LOOP_FIELDS}}


def disturbance_vector(scenario: Scenario, plant: Robot) -> np.ndarray:
    """The vector d of the generated disturbance function for a scenario's ``[disturbance]``."""
    dist = scenario.disturbance

    def part(load, size):
        if load is None:
            return np.zeros(size), (0.0, 0.0), 0.0
        return load.amplitude, (load.start, load.stop), load.frequency

    F, F_on, F_freq = part(dist.tip_force, len(scenario.work.x_cmd))
    T, T_on, T_freq = part(dist.joint_torque, scenario.n)
    return plant.lib.pack("disturbance", "d", {"F": F, "F_on": F_on, "F_freq": F_freq, "T": T,
                                               "T_on": T_on, "T_freq": T_freq})


def loop_vectors(scenario: Scenario, plant: Robot, model: Robot | None = None) -> LoopVectors:
    """The one translation of a scenario into the vectors of a loop (simulate, Controller,
    export and the analysis all use it); ``model`` is the controller's (default the plant)."""
    model = plant if model is None else model
    scenario = resolve(scenario, model)  # relative paths from the start pose
    c = controller_params(scenario, model)
    layouts = model.lib.layouts(scenario.law)
    quantum = (np.asarray(scenario.robot.quantum(), float) if scenario.sensing.quantize
               else np.zeros(scenario.n))
    sing, lim, noise = scenario.singularity, plant.limits, scenario.noise
    zeros = np.zeros(scenario.n)
    return LoopVectors(law=scenario.law, p_plant=plant.p, p_ctrl=model.p, c=c,
                       quantum=quantum, cond_stop=sing.cond_max if sing.action == "stop" else NO_LIMIT,
                       cond_index=offset(layouts["y"], "cond_JJT"), q_lower=lim.lower,
                       q_upper=lim.upper, limit_stop=scenario.limits.action == "stop",
                       d=disturbance_vector(scenario, plant),
                       q_std=np.asarray(noise.q_std, float) if noise else zeros,
                       dq_std=np.asarray(noise.dq_std, float) if noise else zeros,
                       seed=noise.seed if noise else 0, layouts=layouts,
                       command=Command(scenario, layouts["r"]))


class Controller:
    """The sampled controller of a scenario, one period per :meth:`step`.

    Parameters
    ----------
    scenario : Scenario
        Gains, commands, observers and Ts; its selected controller (``pid`` or ``nso``).
    model : Robot, optional
        The controller's model of the robot (kinematics, g(q0) for the initial
        observer state, diag R(q0) for J_n). Default: the scenario's robot.
    vectors : LoopVectors, optional
        The scenario's loop vectors with ``model`` as the controller's model, when the
        caller has them (:func:`nsctrl.simulate` builds them once for its loop);
        default :func:`loop_vectors` of the scenario and ``model``.

    Attributes
    ----------
    kind : str
        ``"pid"`` or ``"nso"``.
    c : ndarray
        Parameter vector of the generated function.
    k : int
        Sampling instants taken since :meth:`reset`; the time is ``t = k Ts``.
    s : ndarray
        Controller state (layout ``layouts["s"]``).
    y : ndarray or None
        Diagnostics of the last step (x, xd, q_cmd, observer estimates, ...).
    """

    def __init__(self, scenario: Scenario, model: Robot | None = None, *,
                 vectors: LoopVectors | None = None):
        self.model = model if model is not None else Robot(scenario.robot)
        self.scenario = scenario = resolve(scenario, self.model)
        self.vectors = loop_vectors(scenario, self.model) if vectors is None else vectors
        self.kind = scenario.gains.kind
        self.law = self.vectors.law
        self.c = self.vectors.c
        self.c.setflags(write=False)
        self.layouts = self.vectors.layouts
        self.command = self.vectors.command
        self.online = None  # a jerk-limited online target (set_target), nsctrl/trajectory/online.py
        lib = self.model.lib
        self._step = lib.function(lib.name(self.law, "step"), self.model.p, self.c)
        self._init = lib.function(lib.name(self.law, "init"), self.model.p, self.c)
        self.Ts = scenario.Ts
        # the moving command's table, copied and checked once (nsctrl/csrc/command.c)
        self._table = None if self.command.constant else lib.command_table(self.command.table,
                                                                           self.command.size)
        self.reset()

    def reset(self, q=None, dq=None) -> None:
        """Start at t = 0 with the rest-consistent state for (q, dq).

        Parameters
        ----------
        q : array_like, optional
            Joint positions, rad, shape (n,); default the scenario's q(0).
        dq : array_like, optional
            Joint velocities, rad/s, shape (n,); default the scenario's dq(0).
        """
        q = self.scenario.q0 if q is None else q
        dq = self.scenario.dq0 if dq is None else dq
        self.s = self._init(q, dq)
        self.k = 0
        self.y = None
        self.r = self.command.r0.copy()
        self.online = None
        if self.c is not self.vectors.c:  # set_null_target switched to r's joint command
            self.c = self.vectors.c
            self._step = self.model.lib.function(self.model.lib.name(self.law, "step"), self.model.p,
                                                 self.c)

    @property
    def t(self) -> float:
        """Time of the next sampling instant, s."""
        return self.k * self.Ts

    def period(self, q, dq, s, t: float = 0.0, r=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One sampling period of the law as a pure map: (q, dq, s) at time t -> (tau, s_next, y).

        The generated ``<kind>_<task>_step`` (docs/controller.md, "Steps" 1-9): the
        velocity (pseudo-differentiation), the kinematics (6) and task error, the
        blended joint command, the work-space PD (15) and observer (12), the
        resolution (8), (12), (14), the null-space PID (31) with (19) or the
        null-space observer (32), and the joint disturbance observer with the torque
        limit. Neither the controller's own state nor its clock is touched
        (:meth:`step` is this map on them).

        Parameters
        ----------
        q : array of n floats
            Measured joint positions, rad (m for a prismatic joint).
        dq : array of n floats
            Measured joint velocities, rad/s.
        s : ndarray
            Controller state at t (layout ``layouts["s"]``: w, eta_W, xi_d and z or xi_N).
        t : float
            Time of the sampling instant, s (it drives the command blend).
        r : ndarray, optional
            The command at t (layout ``layouts["r"]``, docs/controller.md "The command r");
            default the scenario's command at t.

        Returns
        -------
        tau : ndarray (n,)
            Joint torque, N m, to hold over the period.
        s_next : ndarray
            The state at t + Ts.
        y : ndarray
            Diagnostics (layout ``layouts["y"]``).
        """
        if r is None:
            r = self.command.r0 if self.command.constant else self._command_at(t, self.command.r0.copy())
        return self._step(t, q, dq, s, r)

    def _command_at(self, t: float, r: np.ndarray) -> np.ndarray:
        """r (holding the constant parts) with the moving command's parts at t written in, by
        the compiled loop's evaluation of the command table (nsctrl/csrc/command.c), read
        once in __init__: the same cost per call whatever the path's number of segments."""
        self._table(t, r)
        return r

    def step(self, q, dq) -> np.ndarray:
        """One sampling period: measurements q (rad), dq (rad/s) -> joint torque tau (N m).

        The command r is the scenario's at t (constant or a path), or the online target's
        motion once :meth:`set_target` or :meth:`set_null_target` was called.

        Parameters
        ----------
        q : array_like
            Measured joint positions, rad, shape (n,).
        dq : array_like
            Measured joint velocities, rad/s, shape (n,).

        Returns
        -------
        ndarray
            The joint torque tau to apply until the next period, N m, shape (n,).
        """
        t = self.k * self.Ts
        if self.online is not None:
            self.online.advance(self.r)
        elif not self.command.constant:
            self._command_at(t, self.r)
        tau, self.s, self.y = self._step(t, q, dq, self.s, self.r)
        self.k += 1
        return tau

    def set_target(self, position, rpy=None) -> None:
        """A new task target, reached by a jerk-limited motion of the command from its current
        state under ``[work.motion_limits]`` (Ruckig; nsctrl/trajectory/online.py).

        Takes effect from the next :meth:`step`.

        Parameters
        ----------
        position : array_like
            The tip's target position, m, base frame (2 planar, 3 spatial).
        rpy : array_like, optional
            The target orientation as roll, pitch, yaw, rad (pose task); None keeps the
            orientation target.
        """
        self._online().set_task(self.r, position, rpy)

    def set_null_target(self, q) -> None:
        """A new null-space joint target, reached as :meth:`set_target` under
        ``[null.motion_limits]``, from the current joint command (the blend's state).

        Parameters
        ----------
        q : array_like
            The joint target, rad, shape (n,) (the null-space joints' entries are used).
        """
        cv = unpack(np.asarray(self.c), self.layouts["c"])
        if cv["null_ref"][0] == 0:  # from the chapter's blend to r's command
            o = self.command.offsets
            self.r[o["q_cmd"]], self.r[o["qd_cmd"]], self.r[o["qdd_cmd"]] = blend(
                cv["q_start"], cv["q_final"], float(cv["T_blend"][0]), self.t)
            c = np.array(self.c)
            c[offset(self.layouts["c"], "null_ref")] = 1.0
            c.setflags(write=False)
            self.c = c
            lib = self.model.lib
            self._step = lib.function(lib.name(self.law, "step"), self.model.p, self.c)
        self._online().set_null(self.r, q)

    def _online(self) -> OnlineTargets:
        if self.online is None:
            sc = self.scenario
            self.online = OnlineTargets(self.command.offsets, self.Ts, sc.work.motion_limits,
                                        sc.null.motion_limits)
        return self.online

    @property
    def state(self) -> dict[str, np.ndarray]:
        """The state by name: w, eta_W, xi_d and z (PID) or xi_N (observer)."""
        return unpack(self.s, self.layouts["s"])

    @property
    def diagnostics(self) -> dict[str, np.ndarray]:
        """The last step's diagnostics by name (empty before the first step)."""
        return {} if self.y is None else unpack(self.y, self.layouts["y"])
