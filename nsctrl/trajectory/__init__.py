"""Moving commands: waypoints, sampled CSV files and online targets (Ruckig), for the task
and the null-space joints (docs/controller.md, "Trajectories").

Modules: :mod:`.spec` (scenario tables and CSV files), :mod:`.spline`,
:mod:`.waypoints`, :mod:`.sampled` (interpolants), :mod:`.so3` (rotations),
:mod:`.command` (the command vector r of the generated law), :mod:`.online`
(jerk-limited online targets), :mod:`.tracking` (tracking metrics).
"""
