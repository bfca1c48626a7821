"""Robot, scenario and study files: TOML in, frozen, validated dataclasses out.

One module per kind of file, over one reader toolkit:

- :mod:`nsctrl.spec.reader`: the toolkit (``Where``, ``Table``, ``ConfigError``, one reading
  function per kind of value, the ``pi`` expression evaluator), used by every file kind;
- :mod:`nsctrl.spec.robot`: robot files and the robot-spec interface ``RobotSpec``,
  implemented by :mod:`nsctrl.spec.planar` (planar arms) and :mod:`nsctrl.spec.urdf_robot`
  (URDF arms, the chain read by :mod:`nsctrl.spec.urdf`); model ids by :mod:`nsctrl.spec.ident`;
- :mod:`nsctrl.spec.scenario`: scenario files, the parts in :mod:`nsctrl.spec.task`,
  :mod:`nsctrl.spec.parts` and :mod:`nsctrl.spec.disturbance`;
- study files: :mod:`nsctrl.study.spec` (same toolkit);
- :mod:`nsctrl.spec.rotations`: roll-pitch-yaw maths, in one place.

Any problem with a file raises :class:`ConfigError` with a one-line message
``"<file>: <field> = <value!r>: <what is wrong>"``; no other exception type escapes
:func:`load_robot` or :func:`load_scenario`. This package depends on the standard library
(and, for URDF arms, urdf_parser_py and NumPy) only.
"""

from .disturbance import Disturbance, Load, Noise, PlantError
from .parts import (Actuation, Gains, JointDOB, Limits, NSOGains, NullCommand, PIDGains, Sensing,
                    Singularity, TorquePIDGains)
from .planar import MAX_JOINTS, MIN_JOINTS, PlanarRobotSpec, robot_from_dict
from .reader import MISSING, ConfigError, eval_pi
from .robot import RobotSpec, load_robot, paper_robot, preset_robot, robot_names
from .rotations import matrix_rpy, rpy_matrix
from .scenario import Scenario, load_scenario, scenario_from_dict, scenario_names
from .task import WorkSpace
from .urdf_robot import Payload, URDFRobotSpec, urdf_spec

__all__ = ["ConfigError", "MISSING", "eval_pi", "RobotSpec", "PlanarRobotSpec", "URDFRobotSpec",
           "Payload", "MIN_JOINTS", "MAX_JOINTS", "robot_from_dict", "urdf_spec", "load_robot",
           "paper_robot", "preset_robot", "robot_names", "WorkSpace", "JointDOB", "NullCommand",
           "Sensing", "Actuation", "Singularity", "Limits", "Load", "Disturbance", "Noise",
           "PlantError", "PIDGains", "NSOGains", "TorquePIDGains", "Gains", "Scenario",
           "scenario_from_dict", "load_scenario", "scenario_names", "rpy_matrix", "matrix_rpy"]
