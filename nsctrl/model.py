"""The robot model: the chapter's R, S, g, U, f, J evaluated by the generated C.

Every method takes and returns float64 NumPy arrays (a scalar for U) and calls
straight into the CasADi-generated function of the n-link arm with the
physical parameter vector bound, so one call costs well under a microsecond.
Bad arguments raise ValueError naming the argument and the value.

Units: q rad, dq rad/s, tau N m, R kg m^2, S kg m^2/s, g N m, U J, x m, J m/rad.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import build
from .config import RobotSpec, load_robot, paper_robot, robot_from_dict


def param_vector(spec: RobotSpec, layout) -> np.ndarray:
    """Pack a robot into the generated parameter vector p (layout from the manifest)."""
    fields = {"l": spec.lengths, "lc": spec.com, "m": spec.masses, "I": spec.inertias,
              "g0": (spec.gravity,)}
    return np.concatenate([np.asarray(fields[name], float).reshape(size) for name, size in layout])


class Robot:
    """A planar n-link revolute arm (method.md section 1), 2 <= n <= 7.

    Build one with :meth:`planar`, :meth:`paper` or :meth:`from_toml`.

    Attributes
    ----------
    n : int
        Number of joints.
    spec : RobotSpec
        The physical data (lengths, masses, inertias, com, gravity, actuators).
    p : ndarray
        The parameter vector passed to the generated C.
    """

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.n = spec.n
        self.manifest = build.manifest(self.n)
        self.lib = build.load(self.n)
        self.p = param_vector(spec, self.manifest["params"]["robot"])
        self.p.setflags(write=False)
        f = self.lib.function
        self._R, self._S, self._g, self._U = f("R", self.p), f("S", self.p), f("g", self.p), f("U", self.p)
        self._fk, self._J, self._Jdot = f("fk", self.p), f("J", self.p), f("Jdot", self.p)
        self._Rdot, self._h, self._qdd = f("Rdot", self.p), f("h", self.p), f("qdd", self.p)
        self._points, self._rk4 = f("points", self.p), f("rk4", self.p)
        self._energy, self._dgdq = f("energy", self.p), f("dgdq", self.p)

    # -- construction -----------------------------------------------------------
    @classmethod
    def planar(cls, lengths, masses, inertias, com=None, gravity=9.81) -> "Robot":
        """Planar arm from link data: lengths l_i (m), masses m_i (kg), inertias I_i about
        the centre of mass (kg m^2), com = lc_i (m, default lengths/2), gravity g0 (m/s^2)."""
        d = {"lengths": _listed(lengths), "masses": _listed(masses), "inertias": _listed(inertias),
             "gravity": gravity}
        if com is not None:
            d["com"] = _listed(com)
        return cls(robot_from_dict(d, file="Robot.planar"))

    @classmethod
    def paper(cls) -> "Robot":
        """Table 1's 4-link arm in a vertical plane (method.md section 1)."""
        return cls(paper_robot())

    @classmethod
    def from_toml(cls, path: str | Path) -> "Robot":
        """A robot file (format: ``nsctrl/robots/paper.toml``)."""
        return cls(load_robot(path))

    def with_gravity(self, gravity: float) -> "Robot":
        """The same arm with another g0 >= 0, m/s^2 (0: horizontal plane)."""
        if not (isinstance(gravity, (int, float)) and math.isfinite(gravity) and gravity >= 0):
            raise ValueError(f"gravity = {gravity!r}: must be a finite number >= 0 (m/s^2)")
        return Robot(replace(self.spec, gravity=float(gravity)))

    def __repr__(self) -> str:
        return f"Robot(n={self.n}, name={self.spec.name!r})"

    # -- the model ----------------------------------------------------------------
    def R(self, q) -> np.ndarray:
        """Inertia matrix R(q) of (1), symmetric positive definite, kg m^2 (n x n)."""
        return self._R(q)

    def S(self, q, dq) -> np.ndarray:
        """Skew-symmetric S(q, dq) of (1)-(3): S = C - Rdot/2, kg m^2/s (n x n)."""
        return self._S(q, dq)

    def Rdot(self, q, dq) -> np.ndarray:
        """Time derivative of R along dq, kg m^2/s (n x n)."""
        return self._Rdot(q, dq)

    def g(self, q) -> np.ndarray:
        """Gravity torque g(q) = dU/dq of (1), N m (n)."""
        return self._g(q)

    def U(self, q) -> float:
        """Potential energy U(q), J."""
        return self._U(q)

    def h(self, q, dq) -> np.ndarray:
        """Coriolis, centrifugal and gravity torques 1/2 Rdot dq + S dq + g of (1), N m (n)."""
        return self._h(q, dq)

    def fk(self, q) -> np.ndarray:
        """End-effector position x = f(q), m (2)."""
        return self._fk(q)

    def J(self, q) -> np.ndarray:
        """Jacobian J = df/dq of (6), m/rad (2 x n)."""
        return self._J(q)

    def Jdot(self, q, dq) -> np.ndarray:
        """Time derivative of J, for (5), m/(rad s) (2 x n)."""
        return self._Jdot(q, dq)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """Joint acceleration qdd = R^-1 (tau - 1/2 Rdot dq - S dq - g) from (1), rad/s^2 (n)."""
        return self._qdd(q, dq, tau)

    def dgdq(self, q) -> np.ndarray:
        """dg/dq, the Hessian of U, N m/rad (n x n); its norm bounds the Lipschitz constant of g."""
        return self._dgdq(q)

    def points(self, q) -> np.ndarray:
        """Positions of joints 1..n and of the tip, m ((n+1) x 2), for drawing."""
        return self._points(q)

    def points_along(self, Q) -> np.ndarray:
        """:meth:`points` for every row of Q (N x n), in one call into C: N x (n+1) x 2, m."""
        return self._points.map(Q).transpose(0, 2, 1)

    def rk4_step(self, q, dq, tau, dt) -> tuple[np.ndarray, np.ndarray]:
        """One RK4 step of (1) of length dt (s) with tau held: returns (q, dq)."""
        return self._rk4(q, dq, tau, dt)

    def reach(self) -> tuple[float, float]:
        """Radii (r_min, r_max) of the annulus the planar arm's tip can reach, m.

        r_max = sum l_i; r_min = max(0, 2 max l_i - sum l_i).
        """
        l = np.asarray(self.spec.lengths, float)
        return max(0.0, 2 * l.max() - l.sum()), float(l.sum())

    def energy(self, q, dq) -> float:
        """Total energy 1/2 dq^T R dq + U, J: its rate is dq^T tau (passivity of (1))."""
        return self._energy(q, dq)


def _listed(v):
    """Sequences become lists (for the validator); anything else is passed through to be rejected."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return list(v)
    return v
