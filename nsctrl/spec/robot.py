"""Robot files and the robot-spec interface every robot kind implements.

A *robot file* (``nsctrl/robots/*.toml``) describes a planar arm
(:class:`~nsctrl.spec.planar.PlanarRobotSpec`, docs/interpretation.md section 1) or,
with ``urdf = ...``, points at a URDF (:class:`~nsctrl.spec.urdf_robot.URDFRobotSpec`,
section 5). Both implement :class:`RobotSpec`, so that nothing outside
:mod:`nsctrl.spec` asks which kind a robot is: the model, the controllers, the
simulation, the plots and the studies use the interface only.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Protocol, runtime_checkable

from .planar import robot_from_dict
from .reader import Where, data_dir, read_toml, shipped_names
from .urdf_robot import urdf_robot_from_dict

__all__ = ["RobotSpec", "load_robot", "preset_robot", "paper_robot", "robot_names", "robot_file",
           "robot_file_from_dict"]


@runtime_checkable
class RobotSpec(Protocol):
    """What nsctrl needs of a robot, whatever its kind (planar arm, URDF chain).

    Attributes
    ----------
    name, description : str
    n : int
        Number of joints.
    gravity : float
        g0 >= 0, m/s^2 (a dataclass field: ``dataclasses.replace`` changes it).
    joint_names : tuple of str
    source : str
        What messages name the robot by (a URDF file, or ``robot 'name'``).
    summary : str
        One line about the kinematics (``7 joints, panda_link0 -> panda_link8``).
    position_dim : int
        Dimension of the tip position in the base frame: 2 (planar) or 3 (spatial).
    position_key : str
        The ``[work]`` key of the commanded position (``x_cmd`` or ``position``).
    tasks : Mapping of str to int
        The tasks the robot's generated code has and their dimension m: planar
        ``position`` (m = 2); spatial ``position`` (3) and ``pose`` (6).
    default_task : str
        The task of a scenario that names none.
    """

    name: str
    description: str
    gravity: float
    position_dim: int
    position_key: str
    tasks: Mapping[str, int]
    default_task: str

    @property
    def n(self) -> int: ...

    @property
    def joint_names(self) -> tuple[str, ...]: ...

    @property
    def source(self) -> str: ...

    @property
    def summary(self) -> str: ...

    def joint_labels(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Names of the joint angles and of the joint torques in the metrics."""

    def model_id(self) -> str:
        """The id of the generated model (a hash of the kinematic structure, nsctrl.spec.ident)."""

    def kinematics(self) -> object:
        """What the generator derives the model from (nsctrl.derive.pipeline.chain_for)."""

    def param_values(self) -> dict:
        """The physical parameters by the block names of the manifest's ``params.robot``."""

    def perturbed(self, error) -> RobotSpec:
        """The robot a PlantError (or None: this one) makes of it."""

    def limits(self) -> tuple[tuple[float, ...], ...]:
        """(lower, upper, velocity, effort) per joint, inf where none is given."""

    def tau_max(self) -> tuple[float, ...]:
        """Torque (effort) limit per joint, N m (N for a prismatic joint)."""

    def quantum(self) -> tuple[float, ...]:
        """Encoder quantum per joint, rad (a ConfigError when the robot gives no encoders)."""

    def missing(self, what: str) -> str | None:
        """What the robot lacks for ``"quantum"`` or ``"tau_max"`` (a message), or None."""

    def read_payload(self, value: object, where: Where) -> object:
        """A ``[plant.payload]`` table (a ConfigError if the robot can carry none)."""

    def reach_problem(self, x_cmd, points) -> str | None:
        """Why the tip cannot reach ``x_cmd`` from q(0) (joint ``points``), or None."""


def robot_file(source, label: str, where: Where | None = None) -> RobotSpec:
    """A robot file: a planar arm or, with ``urdf = ...``, a URDF arm.

    ``source`` is a Path or Traversable, ``label`` names it in messages, ``where`` is
    the field that referred to it (a scenario's ``robot.file``).
    """
    return robot_file_from_dict(read_toml(source, label, where), label, Path(str(source)).parent)


def robot_file_from_dict(d: dict, label: str, base_dir) -> RobotSpec:
    """A parsed robot file: a planar arm or, with ``urdf = ...`` (a path relative to
    ``base_dir``), a URDF arm."""
    if "urdf" in d:
        return urdf_robot_from_dict(d, label, base_dir=Path(str(base_dir)))
    return robot_from_dict(d, label)


def load_robot(path: str | os.PathLike) -> RobotSpec:
    """Read a robot file.

    Parameters
    ----------
    path : str or os.PathLike
        Path of a ``.toml`` robot file.

    Returns
    -------
    RobotSpec

    Raises
    ------
    ConfigError
        For any unreadable or invalid file.
    """
    return robot_file(Path(path), str(path))


def robot_names() -> list[str]:
    """Names of the robots shipped in ``nsctrl/robots/`` (usable as ``preset``)."""
    return shipped_names("robots")


def preset_robot(name: str) -> RobotSpec:
    """A shipped robot file ``nsctrl/robots/<name>.toml`` (planar or URDF)."""
    return robot_file(data_dir("robots") / f"{name}.toml", f"{name}.toml")


def paper_robot() -> RobotSpec:
    """The 4-link arm of Table 1 (``nsctrl/robots/paper.toml``)."""
    return preset_robot("paper")
