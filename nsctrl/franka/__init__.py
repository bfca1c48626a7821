"""The chapter's controllers on a Franka (FR3, Panda) in its 1 kHz torque loop (docs/franka.md).

Modules, in the order a run uses them:

* :mod:`~nsctrl.franka.table`: the ``[franka]`` table of a robot scenario;
* :mod:`~nsctrl.franka.robot`: pylibfranka (connection, the loop's robot I/O, faults);
* :mod:`~nsctrl.franka.checks`: robot mode and the robot's model against the scenario's;
* :mod:`~nsctrl.franka.commands`: targets relative to the measured start, smooth blends, the
  controller's parameter vector for every cycle;
* :mod:`~nsctrl.franka.safety`: torque rate and effort limits (the observer fed the torque
  sent), guards on joint limits and speed;
* :mod:`~nsctrl.franka.loop`: the torque loop, for the robot and for nsctrl's simulation of it;
* :mod:`~nsctrl.franka.preflight`: the run simulated first, refused when it breaks a limit;
* :mod:`~nsctrl.franka.outputs`: npz/csv, metrics.json, figures, the timing figure;
* :mod:`~nsctrl.franka.cli`: ``python -m nsctrl.franka``;
* :mod:`~nsctrl.franka.simserver`: franka-sim, the FCI simulator the tests run against.

pylibfranka is the optional extra ``nsctrl[franka]``; nothing here imports it at module level.
"""
