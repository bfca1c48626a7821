"""Figures of simulation results, like the chapter's Figs. 5-8, planar and spatial.

The functions work on any object with the attributes of a simulation result
(``controller``, ``t``, ``q``, ``q_cmd``, ``x``, ``x_cmd``, ``tau``, ``points``,
``tracked``; spatial results also ``e_x``, and ``scenario`` for the limits, the
joint names and the target orientation). They use the object-oriented
matplotlib API only: figures are :class:`matplotlib.figure.Figure` instances made
directly (not through pyplot), so they work headless and in threads and leave no
global state behind. Nothing is shown or saved here; call ``fig.savefig``.

The ``plot_*`` functions draw on a given :class:`matplotlib.axes.Axes` and return
it; the ``figure_*`` functions build complete figures. :func:`figure_responses`,
:func:`figure_arm` and :func:`figure_comparison` choose the planar or the spatial
figure by the dimension of the result's tip position (2 or 3). Units: time s,
positions m, angles rad, torques N m.

Modules, by concept: :mod:`.planar` (the arm in the plane, Figs. 5-8),
:mod:`.spatial` (the arm in 3-D, position and orientation errors), :mod:`.joints`
(joint angles and their limits, null-space errors, torques and their limits, of any
arm), :mod:`.limits` (distances to the limits with limit avoidance), :mod:`.analysis`
(the Lyapunov function and alpha of Section 3.2). Every
function is importable as ``nsctrl.plots.<name>``.
"""

from . import planar, spatial
from .analysis import (figure_alpha_feasibility, figure_lyapunov, plot_alpha_feasibility,
                       plot_convergence, plot_lyapunov, plot_lyapunov_rate)
from .common import CONTROLLER_TITLES, controller_title
from .joints import (plot_joint_angles, plot_joint_range, plot_null_error, plot_null_error_norm,
                     plot_torque_limits, plot_torques)
from .limits import figure_limit_comparison, plot_limit_distance
from .planar import plot_arm, plot_work_error, plot_work_position
from .spatial import (plot_arm_3d, plot_error_norm, plot_frame, plot_orientation_error,
                      plot_position_error, plot_tip_projection)


def dimension(result) -> int:
    """Dimension of the result's tip position: 2 (planar arm) or 3 (spatial arm), as its
    robot's spec declares it (:attr:`nsctrl.spec.robot.RobotSpec.position_dim`)."""
    return result.scenario.robot.position_dim


def figure_responses(result, robot=None):
    """Responses of one run: planar x, y and the joint angles (Figs. 5 and 7,
    :func:`.planar.figure_responses`); spatial the position and orientation errors, the
    joint angles within their limits and the torques against theirs
    (:func:`.spatial.figure_responses`; ``robot`` default the result's)."""
    if dimension(result) == 2:
        return planar.figure_responses(result)
    return spatial.figure_responses(result, robot)


def figure_arm(result, instants: int = 6, robot=None):
    """The arm's motion at ``instants`` instants: in the plane (Figs. 6 and 8) or in 3-D
    with the tip path, the target and the tip frames."""
    if dimension(result) == 2:
        return planar.figure_arm(result, instants=instants)
    return spatial.figure_arm(result, robot, instants=instants)


def figure_comparison(results: dict, robot=None):
    """Comparison of controllers (label to result): planar the work-space error, the
    tracked-joint errors and the torques; spatial the position and orientation errors and
    the null-space errors."""
    if dimension(next(iter(results.values()))) == 2:
        return planar.figure_comparison(results)
    return spatial.figure_comparison(results, robot)


__all__ = [
    "CONTROLLER_TITLES", "controller_title", "dimension",
    "figure_responses", "figure_arm", "figure_comparison",
    "plot_work_position", "plot_arm", "plot_work_error",
    "plot_arm_3d", "plot_tip_projection", "plot_frame", "plot_position_error",
    "plot_orientation_error", "plot_error_norm",
    "plot_joint_angles", "plot_joint_range", "plot_null_error", "plot_null_error_norm",
    "plot_torques", "plot_torque_limits", "plot_limit_distance", "figure_limit_comparison",
    "plot_lyapunov", "plot_lyapunov_rate", "plot_convergence", "plot_alpha_feasibility",
    "figure_lyapunov", "figure_alpha_feasibility",
]


def animate(result, path, **options):
    """An animation of one run (GIF, or MP4 with ffmpeg): :func:`nsctrl.animate.animate`,
    importable here too."""
    from ..animate import animate as _animate

    return _animate(result, path, **options)
