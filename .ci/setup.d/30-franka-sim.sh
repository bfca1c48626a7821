#!/usr/bin/env bash
# The FCI simulator the Franka tests start (tests/test_franka.py): franka-sim in its own cached
# environment (it pins numpy 1.26.4 and mujoco < 3.3; nsctrl/franka/simserver.py::ensure_env),
# created here once so that a failure names this part instead of failing inside a test.
set -euo pipefail
.venv/bin/python -c "from nsctrl.franka.simserver import ensure_env; print('franka-sim environment:', ensure_env())"
