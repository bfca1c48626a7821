"""Figures of simulation results, like the chapter's Figs. 5-8.

The functions work on any object with the attributes of a simulation result
(``controller``, ``t``, ``q``, ``q_cmd``, ``x``, ``x_cmd``, ``tau``, ``points``,
``tracked``) and do not depend on the rest of nsctrl. They use the object-oriented
matplotlib API only: figures are :class:`matplotlib.figure.Figure` instances made
directly (not through pyplot), so they work headless and in threads and leave no
global state behind. Nothing is shown or saved here; call ``fig.savefig``.

The ``plot_*`` functions draw on a given :class:`matplotlib.axes.Axes` and return
it; the ``figure_*`` functions build complete figures. Units: time s, positions m,
angles rad, torques N m.

Modules, by concept: :mod:`.planar` (the arm in the plane, Figs. 5-8),
:mod:`.joints` (joint angles, null-space errors, torques of any arm),
:mod:`.analysis` (the Lyapunov function and alpha of Section 3.2). Every function is
importable as ``nsctrl.plots.<name>``.
"""

from .analysis import (figure_alpha_feasibility, figure_lyapunov, plot_alpha_feasibility,
                       plot_convergence, plot_lyapunov, plot_lyapunov_rate)
from .common import CONTROLLER_TITLES, controller_title
from .joints import plot_joint_angles, plot_null_error, plot_torques
from .planar import (figure_arm, figure_comparison, figure_responses, plot_arm, plot_work_error,
                     plot_work_position)

__all__ = [
    "CONTROLLER_TITLES", "controller_title",
    "plot_work_position", "plot_arm", "plot_work_error", "figure_responses", "figure_arm",
    "figure_comparison",
    "plot_joint_angles", "plot_null_error", "plot_torques",
    "plot_lyapunov", "plot_lyapunov_rate", "plot_convergence", "plot_alpha_feasibility",
    "figure_lyapunov", "figure_alpha_feasibility",
]
