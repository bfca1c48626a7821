"""The robot model: the chapter's R, S, g, U, f, J evaluated by the generated C.

One class for every robot: a planar arm (:class:`~nsctrl.spec.planar.PlanarRobotSpec`) or a
serial arm from a URDF (:class:`~nsctrl.spec.urdf_robot.URDFRobotSpec`), through the
robot-spec interface (:class:`~nsctrl.spec.robot.RobotSpec`): nothing here asks which kind. A robot is
identified by its model id (a hash of its kinematic structure); its generated
code is found (or, for a new URDF, derived: :mod:`nsctrl.derived`), compiled and
loaded by :mod:`nsctrl.build`, and its physical parameters are packed into the
vector p by the layout its manifest records (:mod:`nsctrl.construction`).

Every method takes and returns float64 NumPy arrays (a scalar for U) and calls
straight into the CasADi-generated function with p bound, so one call costs well
under a microsecond. Bad arguments raise ValueError naming the argument and the value.

Units: q rad (m for a prismatic joint), dq rad/s, tau N m, R kg m^2, S kg m^2/s,
g N m, U J, x m, J m/rad.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from .construction import JointLimits, checked_gravity, joint_limits, load_model, planar_spec
from .spec import load_robot, paper_robot, preset_robot, urdf_spec


class Robot:
    """A serial arm: planar (docs/interpretation.md section 1, 2 to 7 links) or from a URDF (section 5).

    Build one with :meth:`planar`, :meth:`paper`, :meth:`from_urdf`, :meth:`panda` or
    :meth:`from_toml`.

    Attributes
    ----------
    n : int
        Number of joints.
    spec : RobotSpec
        The physical data (planar: lengths, masses, inertias, com, gravity, actuators;
        URDF: the parsed chain, gravity, payload).
    model_id : str
        The id of the generated model (a hash of the kinematic structure).
    lib : Library
        The generated model's interface (layouts, packing, functions, the compiled loops).
    manifest : dict
        ``lib.manifest``: the generated model's layouts and functions.
    p : ndarray
        The parameter vector passed to the generated C.
    joint_dynamics : object or None
        The drive terms of a plant (per-joint ``armature``, ``damping``, ``friction``, e.g. a
        scenario's ``[plant]``) in its forward dynamics and RK4; None: the rigid arm (1).
    """

    def __init__(self, spec, joint_dynamics=None):
        self.spec = spec
        self.joint_dynamics = joint_dynamics
        self.n = spec.n
        model = load_model(spec, joint_dynamics)
        self.model_id, self.lib, self.p = model.model_id, model.lib, model.p
        self.manifest = self.lib.manifest
        for name, function in model.functions.items():
            setattr(self, f"_{name}", function)

    # -- construction -----------------------------------------------------------
    @classmethod
    def planar(cls, lengths, masses, inertias, com=None, gravity=9.81) -> "Robot":
        """Planar arm from link data (docs/interpretation.md section 1).

        Parameters
        ----------
        lengths : sequence of float
            Link lengths l_i, m (2 to 7 links).
        masses : sequence of float
            Link masses m_i, kg.
        inertias : sequence of float
            Link inertias I_i about the centre of mass, kg m^2.
        com : sequence of float, optional
            Distances lc_i of the centres of mass from the joints, m; default lengths / 2.
        gravity : float
            g0, m/s^2 (0: a horizontal plane).
        """
        return cls(planar_spec(lengths, masses, inertias, com, gravity))

    @classmethod
    def paper(cls) -> "Robot":
        """Table 1's 4-link arm in a vertical plane (docs/interpretation.md section 1)."""
        return cls(paper_robot())

    @classmethod
    def from_toml(cls, path: str | Path) -> "Robot":
        """A robot from its file.

        Parameters
        ----------
        path : str or Path
            A robot TOML file (formats: ``nsctrl/robots/paper.toml``, ``nsctrl/robots/panda.toml``).
        """
        return cls(load_robot(path))

    @classmethod
    def from_urdf(cls, path: str | Path, *, base: str | None = None, tip: str | None = None,
                  gravity: float = 9.81, payload=None) -> "Robot":
        """The serial chain of a URDF from ``base`` (default: the root link) to ``tip``
        (default: the only leaf), gravity g0 (m/s^2) along -z of the base frame, and an
        optional payload at the tip: a mass (kg), a dict ``mass, com, inertia`` or a
        :class:`~nsctrl.spec.urdf_robot.Payload` (docs/spatial.md).

        The first use of a URDF whose kinematics nsctrl has not seen derives, checks,
        generates and compiles its model into the cache (a progress line on stderr,
        10-40 s for 7 joints on 2 cores, most of it compiling); later uses load it. Raises
        :class:`nsctrl.spec.urdf.URDFError` (a ValueError) naming the file, the element and
        the problem for a URDF nsctrl cannot model.

        Parameters
        ----------
        path : str or Path
            The URDF file.
        base : str, optional
            The chain's base link; default the root link.
        tip : str, optional
            The chain's tip link (the task frame); default the only leaf.
        gravity : float
            g0, m/s^2, along -z of the base frame.
        payload : float, dict or Payload, optional
            A load carried by the tip: its mass (kg), or ``mass``, ``com`` (m, tip frame) and
            ``inertia`` (kg m^2).
        """
        return cls(urdf_spec(path, base=base, tip=tip, gravity=gravity, payload=payload))

    @classmethod
    def panda(cls) -> "Robot":
        """The Franka Emika Panda (``nsctrl/robots/panda.toml``: flange as the tip, docs/interpretation.md
        section 5)."""
        return cls(preset_robot("panda"))

    @classmethod
    def fr3(cls) -> "Robot":
        """The Franka Research 3 (``nsctrl/robots/fr3.toml``: flange as the tip, docs/franka.md)."""
        return cls(preset_robot("fr3"))

    def with_gravity(self, gravity: float) -> "Robot":
        """The same arm with another gravity.

        Parameters
        ----------
        gravity : float
            g0 >= 0, m/s^2 (0: a horizontal plane).
        """
        return Robot(replace(self.spec, gravity=checked_gravity(gravity)))

    def __repr__(self) -> str:
        return f"Robot(n={self.n}, name={self.spec.name!r}, model={self.model_id!r})"

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names (the URDF's; ``joint1``... for a planar arm)."""
        return self.spec.joint_names

    @property
    def limits(self) -> JointLimits:
        """Position, velocity and effort limits per joint (URDF ``<limit>``; a planar arm has
        only its torque limit K_t i_max, when its actuators give one)."""
        return joint_limits(self.spec)

    # -- the model ----------------------------------------------------------------
    def R(self, q) -> np.ndarray:
        """Inertia matrix R(q) of (1), symmetric positive definite, kg m^2 (n x n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._R(q)

    def S(self, q, dq) -> np.ndarray:
        """Skew-symmetric S(q, dq) of (1)-(3): S = C - Rdot/2, kg m^2/s (n x n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        """
        return self._S(q, dq)

    def Rdot(self, q, dq) -> np.ndarray:
        """Time derivative of R along dq, kg m^2/s (n x n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        """
        return self._Rdot(q, dq)

    def g(self, q) -> np.ndarray:
        """Gravity torque g(q) = dU/dq of (1), N m (n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._g(q)

    def U(self, q) -> float:
        """Potential energy U(q), J.

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._U(q)

    def h(self, q, dq) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques 1/2 Rdot dq + S dq + g of (1), N m (n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        """
        return self._h(q, dq)

    def fk(self, q) -> np.ndarray:
        """End-effector (tip) position x = f(q) in the base frame, m (2 planar, 3 spatial).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._fk(q)

    def pose(self, q) -> np.ndarray:
        """4 x 4 homogeneous transform of the tip frame in the base frame (URDF arms).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        if not hasattr(self, "_pose"):
            raise ValueError(f"pose(): {self.spec.name!r} is a planar arm (use fk)")
        return self._pose(q)

    def J(self, q) -> np.ndarray:
        """Jacobian of (6): planar df/dq (2 x n, m/rad); spatial the geometric Jacobian at the
        tip origin in the base frame, linear rows first (6 x n; Pinocchio's LOCAL_WORLD_ALIGNED).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._J(q)

    def task_jacobian(self, q, task: str = "position") -> np.ndarray:
        """The Jacobian of a task: ``position`` the rows of the tip position (2 planar, 3
        spatial), ``pose`` all six rows of a spatial arm.

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        task : {"position", "pose"}
            The task (default ``position``).
        """
        J = self._J(q)
        return J if task == "pose" else J[: self.manifest["task_dim"]]

    def Jdot(self, q, dq) -> np.ndarray:
        """Time derivative of J (Jdot dq is the velocity-product term of (5)), same shape as J.

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        """
        return self._Jdot(q, dq)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """Joint acceleration qdd = R^-1 (tau - 1/2 Rdot dq - S dq - g) from (1), rad/s^2 (n).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        tau : array_like
            Joint torques, N m, shape (n,).
        """
        return self._qdd(q, dq, tau)

    def dgdq(self, q) -> np.ndarray:
        """dg/dq, the Hessian of U, N m/rad (n x n); its norm bounds the Lipschitz constant of g.

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._dgdq(q)

    def points(self, q) -> np.ndarray:
        """Positions of joints 1..n and of the tip, m ((n+1) x 2 planar, x 3 spatial), for drawing.

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        """
        return self._points(q)

    def points_along(self, Q) -> np.ndarray:
        """:meth:`points` for every row of Q (N x n), in one call into C: N x (n+1) x d, m.

        Parameters
        ----------
        Q : array_like
            Joint positions, one configuration per row, shape (N, n).
        """
        return self._points.map(Q).transpose(0, 2, 1)

    def rk4_step(self, q, dq, tau, dt) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step of (1) of length dt (s) with tau held: returns (q, dq).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        tau : array_like
            Joint torques, N m, shape (n,).
        dt : float
            Step length, s.
        """
        return self._rk4(q, dq, tau, dt)

    def reach(self) -> tuple[float, float]:
        """Radii (r_min, r_max) of the annulus the planar arm's tip can reach, m.

        r_max = sum l_i; r_min = max(0, 2 max l_i - sum l_i).
        """
        return self.spec.reach()

    def energy(self, q, dq) -> float:
        """Total energy 1/2 dq^T R dq + U, J: its rate is dq^T tau (passivity of (1)).

        Parameters
        ----------
        q : array_like
            Joint positions, rad (m for a prismatic joint), shape (n,).
        dq : array_like
            Joint velocities, rad/s, shape (n,).
        """
        return self._energy(q, dq)

