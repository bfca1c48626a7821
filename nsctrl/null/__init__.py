"""Joint-limit avoidance in the null space (docs/interpretation.md section 7), one concept
per module:

- :mod:`nsctrl.null.potential`: the potential U_L(q), its gradient and Hessian, the margin
  check and the controller parameters (the generated term itself is derive/limits.py);
- :mod:`nsctrl.null.reach`: the reach check, a task reachable only inside the margins;
- :mod:`nsctrl.null.inside`: the metrics of a run inside its margins;
- :mod:`nsctrl.null.bound`: the task error the term can cause, bounded by the work-space
  observer's rejection.

This package imports nothing at import time so that the scenario reader can use
:mod:`nsctrl.null.potential`.
"""
