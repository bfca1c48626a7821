"""Checks before the arm moves (docs/franka.md): robot mode, and the robot's own model
(``load_model()``: the mass matrix, gravity and the flange pose at the measured q) against
the scenario's robot. Each failure is a :class:`~nsctrl.franka.robot.CheckError`, one line.
"""

from __future__ import annotations

import numpy as np

from ..model import Robot
from .robot import CheckError, pylibfranka
from .table import FrankaSpec


def require_idle(state) -> None:
    """The robot must be in Idle mode (not Reflex, Guiding, UserStopped, ...)."""
    franka = pylibfranka()
    mode = state.robot_mode
    if mode != franka.RobotMode.Idle:
        name = getattr(mode, "name", str(mode))
        hint = (" (recover the error first: Desk, or Robot.automatic_error_recovery())"
                if name in ("Reflex", "AutomaticErrorRecovery") else
                " (release the user stop / guiding button)" if name in ("UserStopped", "Guiding")
                else "")
        raise CheckError(f"the robot is in {name} mode, not Idle{hint}")


def column_major(values, rows: int, cols: int) -> np.ndarray:
    """libfranka's arrays are column-major."""
    return np.asarray(values, float).reshape(cols, rows).T


def model_differences(robot_model, state, model: Robot) -> dict[str, float]:
    """The robot's model against nsctrl's at the measured q: relative Frobenius differences of
    the mass matrix and of the gravity torque (None when the robot reports no gravity vector
    ``O_ddP_O``, as franka-sim), flange position (m) and rotation (rad)."""
    q = np.asarray(state.q, float)
    M = column_major(robot_model.mass(state), 7, 7)
    R = model.R(q)
    g_r, g = np.asarray(robot_model.gravity(state), float), model.g(q)
    T_r, T = column_major(state.O_T_EE, 4, 4), model.pose(q)
    cos = np.clip((np.trace(T_r[:3, :3] @ T[:3, :3].T) - 1) / 2, -1.0, 1.0)
    known = np.linalg.norm(np.asarray(state.O_ddP_O, float)) > 0
    return {"mass": float(np.linalg.norm(M - R) / np.linalg.norm(R)),
            "gravity": float(np.linalg.norm(g_r - g) / max(np.linalg.norm(g), 1.0)) if known
            else None,
            "position": float(np.linalg.norm(T_r[:3, 3] - T[:3, 3])),
            "rotation": float(np.arccos(cos))}


def compare_model(robot, state, model: Robot, spec: FrankaSpec, robot_file: str) -> dict:
    """CheckError when the robot's model differs from the scenario's robot; else the
    differences (for metrics.json)."""
    d = model_differences(robot.load_model(), state, model)
    why = " (a wrong robot file, or a hand or payload not declared: [payload] and set_load)"
    if d["mass"] > spec.mass_tolerance:
        raise CheckError(f"the robot's mass matrix at the measured q differs from {robot_file}'s "
                         f"by {d['mass']:.2%} (Frobenius; franka.mass_tolerance = "
                         f"{spec.mass_tolerance:g}){why}")
    if d["gravity"] is not None and d["gravity"] > spec.mass_tolerance:
        raise CheckError(f"the robot's gravity torque at the measured q differs from "
                         f"{robot_file}'s by {d['gravity']:.2%}{why}")
    if d["position"] > spec.pose_tolerance or d["rotation"] > spec.pose_tolerance:
        raise CheckError(f"the robot's end-effector frame differs from {robot_file}'s tip by "
                         f"{d['position'] * 1e3:.3g} mm and {d['rotation'] * 1e3:.3g} mrad "
                         f"(franka.pose_tolerance = {spec.pose_tolerance:g}): set the robot's "
                         "end effector (Desk) or the robot file's tip to the flange")
    return d
