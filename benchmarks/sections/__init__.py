"""The bench's sections, run and reported in the order of :data:`SECTIONS`.

A section is a module with

* ``NAME``: its key (``python -m benchmarks --only NAME``);
* ``run(cfg, ctx, R) -> dict``: measure; ``cfg`` the mode's settings (benchmarks/cli.py:
  ``CONFIG``), ``ctx`` the run's context (``ctx.quick``, ``ctx.args``, ``ctx.harness()``: the
  C harness compiled in the run's work directory), ``R`` the results so far (the earlier
  sections' keys); the dict returned is merged into ``R`` (and the JSON);
* ``report(R) -> None``: print its tables from ``R``.

Adding a section is one new module here and one line in :data:`SECTIONS`.
"""

from benchmarks.sections import (batch, limits, longrun, memory, panda, planar, profile,
                                 scaling, studies, trajectory)

#: The sections in the order they run and report.
SECTIONS = (
    planar,     # (a)-(e): the paper arm against NumPy + Pinocchio, MuJoCo; C and Python calls
    scaling,    # n = 2..7
    profile,    # callgrind: where the time goes
    memory,     # long runs: time and peak memory
    longrun,    # (w): writing long runs (600 s, 3600 s) through the CLI and simulate
    batch,      # simulate_batch against single runs
    studies,    # the study executors against simulate_batch
    panda,      # (f): the Panda (URDF)
    trajectory,  # (t): moving commands, online targets
    limits,     # (l): the joint-limit term's cost
)
