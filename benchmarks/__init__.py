"""nsctrl's benchmark suite: ``python -m benchmarks`` (or ``make bench``).

Measures, in one run and as medians of repeated trials, nsctrl's closed loop
against a plain NumPy + Pinocchio implementation of the same loop
(:mod:`benchmarks.baseline`) and MuJoCo's rollout of the same arm
(:mod:`benchmarks.mujoco_arm`), the generated controller alone in C
(``benchmarks/harness.c``) and from Python, model calls next to Pinocchio's,
the scaling with the number of links, the memory of a long run and the
throughput of :func:`nsctrl.simulate_batch`; prints a table, checks the
issue's targets and writes JSON. ``benchmarks/README.md`` explains each row.
"""
