"""Shared set-up: the repository on sys.path (``benchmarks`` is a top-level package of the
checkout, imported by the bench tests also under a bare ``pytest``), the CI policy
(tests/ci_policy.py), and model fixtures: seeded random planar arms for every n in 2..7."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import nsctrl
from ci_policy import Policy, allowed_skips, in_ci

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

ARM_NS = tuple(range(2, 8))


def pytest_configure(config):
    """In CI a skip, an xfail or a deselection fails the run unless tests/allowed_skips.toml
    lists it with its reason (tests/ci_policy.py)."""
    config.pluginmanager.register(Policy(allowed_skips(), enforce=in_ci()), "nsctrl-ci-policy")


def random_arm_data(n: int, seed: int) -> dict:
    """Seeded random link data of an n-link arm (SI units): lengths 0.1-0.5 m, masses 0.2-3 kg,
    inertias 0.001-0.1 kg m^2, centre of mass at 0.2-0.8 of the length, gravity 9.81 m/s^2."""
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.1, 0.5, n)
    return {
        "lengths": lengths,
        "masses": rng.uniform(0.2, 3.0, n),
        "inertias": rng.uniform(0.001, 0.1, n),
        "com": rng.uniform(0.2, 0.8, n) * lengths,
        "gravity": 9.81,
    }


@pytest.fixture(params=ARM_NS, ids=lambda n: f"n={n}")
def random_arm(request) -> nsctrl.Robot:
    """A Robot.planar arm with seeded random parameters, one per n in 2..7 (seed 1000 + n)."""
    n = request.param
    return nsctrl.Robot.planar(**random_arm_data(n, seed=1000 + n))
