"""Planar arms: the robot file of a planar serial arm with n revolute joints
(Table 1 of the chapter, docs/interpretation.md section 1; ``nsctrl/robots/paper.toml``).

:class:`PlanarRobotSpec` implements the robot-spec interface
(:class:`nsctrl.spec.robot.RobotSpec`). Units: m, kg, kg m^2, m/s^2, N m/A, A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType

from . import ident
from .reader import (AT_LEAST_ONE, MISSING, NONNEGATIVE, POSITIVE, ConfigError, Table, Where,
                     integer, number, text, vector)

__all__ = ["MIN_JOINTS", "MAX_JOINTS", "PlanarRobotSpec", "robot_from_dict"]

MIN_JOINTS, MAX_JOINTS = 2, 7
"""The planar arms nsctrl models and ships generated code for: 2 to 7 links."""

INF = math.inf


@dataclass(frozen=True)
class PlanarRobotSpec:
    """A planar serial arm with n revolute joints (docs/interpretation.md section 1).

    Attributes
    ----------
    name, description : str
    lengths : tuple of float
        Link lengths l_i > 0, m.
    masses : tuple of float
        Link masses m_i > 0, kg.
    inertias : tuple of float
        Link inertias I_i >= 0 about the centre of mass and z, kg m^2.
    com : tuple of float
        Distance lc_i >= 0 of the centre of mass from joint i along the link, m
        (default ``lengths / 2``).
    gravity : float
        g0 >= 0, m/s^2, acting along -y (0 for a horizontal arm).
    ratio : tuple of float or None
        Reduction ratio per joint (joint angle / motor angle), e.g. 0.01.
    ppr : tuple of int or None
        Encoder pulses per motor revolution.
    K_t : tuple of float or None
        Torque constant, N m/A (joint torque per motor current).
    i_max : tuple of float or None
        Current limit, A.
    """

    name: str
    description: str
    lengths: tuple[float, ...]
    masses: tuple[float, ...]
    inertias: tuple[float, ...]
    com: tuple[float, ...]
    gravity: float
    ratio: tuple[float, ...] | None = None
    ppr: tuple[int, ...] | None = None
    K_t: tuple[float, ...] | None = None
    i_max: tuple[float, ...] | None = None

    # -- the robot-spec interface (nsctrl.spec.robot.RobotSpec) ---------------------
    position_dim = 2
    position_key = "x_cmd"
    tasks = MappingProxyType({"position": 2})
    default_task = "position"

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.lengths)

    @property
    def source(self) -> str:
        """What messages name the robot by."""
        return f"robot {self.name!r}"

    @property
    def summary(self) -> str:
        """One line about the kinematics, for progress messages."""
        return f"{self.n} links, planar"

    @property
    def joint_names(self) -> tuple[str, ...]:
        """``joint1`` ... ``jointn``."""
        return tuple(f"joint{i + 1}" for i in range(self.n))

    def joint_labels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Names of the joint angles and torques in metrics: ``q1..qn`` and ``tau1..taun`` (as the
        chapter and the README write them)."""
        return tuple(f"q{j + 1}" for j in range(self.n)), tuple(f"tau{j + 1}" for j in range(self.n))

    def model_id(self) -> str:
        """The id of the generated model of every planar arm of n links."""
        return ident.model_id(ident.planar_structure(self.n))

    def kinematics(self) -> int:
        """What the generator needs (:func:`nsctrl.derive.pipeline.chain_for`): n."""
        return self.n

    def param_values(self) -> dict:
        """The physical parameters by the block names of the manifest's ``params.robot``."""
        return {"l": self.lengths, "lc": self.com, "m": self.masses, "I": self.inertias,
                "g0": (self.gravity,)}

    def perturbed(self, error) -> PlanarRobotSpec:
        """The arm a :class:`~nsctrl.spec.disturbance.PlantError` makes of this one: each
        link's mass and inertia scaled."""
        if error is None:
            return self
        return replace(self, masses=tuple(m * k for m, k in zip(self.masses, error.mass_scale)),
                       inertias=tuple(i * k for i, k in zip(self.inertias, error.inertia_scale)))

    def limits(self) -> tuple[tuple[float, ...], ...]:
        """(lower, upper, velocity, effort) per joint: none but the torque limit K_t i_max,
        when the actuators give one (inf elsewhere)."""
        inf = (INF,) * self.n
        effort = inf if self.i_max is None or self.K_t is None else self.tau_max()
        return (-INF,) * self.n, inf, inf, effort

    def read_payload(self, value: object, where: Where):
        """A planar arm carries no payload: always a :class:`ConfigError`."""
        raise where.error(value, "a payload needs a URDF arm")

    def missing(self, what: str) -> str | None:
        """What the robot lacks for ``what`` (``"quantum"``: encoders, ``"tau_max"``: the torque
        limit), or None."""
        needs = {"quantum": ("ratio", "ppr"), "tau_max": ("K_t", "i_max")}[what]
        gaps = [k for k in needs if getattr(self, k) is None]
        if not gaps:
            return None
        return (f"needs the robot's actuators.{' and actuators.'.join(gaps)}"
                f" (not given for robot {self.name!r})")

    def reach(self) -> tuple[float, float]:
        """Radii (r_min, r_max) of the annulus the tip can reach, m.

        r_max = sum l_i; r_min = max(0, 2 max l_i - sum l_i).
        """
        total = 0.0
        for length in self.lengths:  # in order, as numpy's sum of a short vector
            total += length
        return max(0.0, 2 * max(self.lengths) - total), total

    def reach_problem(self, x_cmd, points) -> str | None:
        """Why the tip cannot reach ``x_cmd`` (outside the annulus of :meth:`reach`), or None;
        ``points`` (of q(0)) are not needed for a planar arm."""
        r_min, r_max = self.reach()
        r = math.hypot(*x_cmd)
        if r_min <= r <= r_max:
            return None
        return (f"outside the reachable annulus {r_min:.4g} m <= |x| <= {r_max:.4g} m "
                f"(|x_cmd| = {r:.4g} m)")

    # -- actuators ------------------------------------------------------------------
    def _need(self, *names: str) -> None:
        for name in names:
            if getattr(self, name) is None:
                raise ConfigError(f"robot {self.name!r}", f"actuators.{name}", MISSING, "not given")

    def quantum(self) -> tuple[float, ...]:
        """Joint angle quantum 2 pi ratio / (4 PPR) per joint, rad.

        Raises
        ------
        ConfigError
            If ``actuators.ratio`` or ``actuators.ppr`` is not given.
        """
        self._need("ratio", "ppr")
        return tuple(2 * math.pi * r / (4 * p) for r, p in zip(self.ratio, self.ppr))

    def tau_max(self) -> tuple[float, ...]:
        """Torque limit K_t i_max per joint, N m.

        Raises
        ------
        ConfigError
            If ``actuators.K_t`` or ``actuators.i_max`` is not given.
        """
        self._need("K_t", "i_max")
        return tuple(k * i for k, i in zip(self.K_t, self.i_max))


ROBOT_KEYS = ("name", "description", "lengths", "masses", "inertias", "com", "gravity", "actuators")
ACTUATOR_KEYS = ("ratio", "ppr", "K_t", "i_max")


def robot_from_dict(d: dict, file: str = "<robot>", prefix: str = "") -> PlanarRobotSpec:
    """Validate a planar robot table.

    Parameters
    ----------
    d : dict
        The parsed TOML table (keys as in ``nsctrl/robots/paper.toml``).
    file : str
        File name used in error messages.
    prefix : str
        Dotted prefix of the field names in error messages, e.g. ``"robot"`` for a
        robot given inline in a scenario (fields then read ``robot.lengths``).

    Returns
    -------
    PlanarRobotSpec

    Raises
    ------
    ConfigError
    """
    t = Table(d, Where(file, prefix.rstrip(".")), ROBOT_KEYS)
    lengths = t.get("lengths", vector, check=POSITIVE)
    n = len(lengths)
    if not MIN_JOINTS <= n <= MAX_JOINTS:
        raise (t.where / "lengths").error(
            d["lengths"], f"expected {MIN_JOINTS} to {MAX_JOINTS} entries (one per link), got {n}")
    a = t.table("actuators", ACTUATOR_KEYS)
    return PlanarRobotSpec(
        name=t.get("name", text, default=Path(file).stem if not prefix else "inline"),
        description=t.get("description", text, default=""),
        lengths=lengths,
        masses=t.get("masses", vector, n=n, check=POSITIVE),
        inertias=t.get("inertias", vector, n=n, check=NONNEGATIVE),
        com=t.get("com", vector, default=tuple(l / 2 for l in lengths), n=n, check=NONNEGATIVE),
        gravity=t.get("gravity", number, check=NONNEGATIVE),
        ratio=a.get("ratio", vector, default=None, n=n, check=POSITIVE),
        ppr=a.get("ppr", vector, default=None, n=n, check=AT_LEAST_ONE, item=integer),
        K_t=a.get("K_t", vector, default=None, n=n, check=POSITIVE),
        i_max=a.get("i_max", vector, default=None, n=n, check=POSITIVE),
    )
