"""Shared set-up: the repository on sys.path (``benchmarks`` is a top-level package of the
checkout, imported by the bench tests also under a bare ``pytest``), the CI policy
(tests/ci_policy.py), model fixtures (seeded random planar arms for every n in 2..7), the
wheel of the checkout, built once a session for the packaging tests, and the flags of the
libraries only the tests use.

:func:`unoptimised_build` and :func:`unoptimised_env` compile the libraries that exist
only for the tests (random URDF arms, throw-away caches) at ``-O0`` (:data:`TEST_CFLAGS`):
about 2.5 times faster to compile than the shipped per-part levels (-O3 / -O1 / -O2),
with the same results. ``NSCTRL_CFLAGS`` comes after each translation unit's own ``-O``
(nsctrl/build.py, docs/troubleshooting.md), so its ``-O0`` is the one that counts. On x86-64 (SSE2 arithmetic, no contraction to FMA under
``-std=c99``, no reassociation without ``-ffast-math``) the optimisation level changes no
floating-point result: a 7-joint random arm gave bit-identical R, S, g, h, U, J, Jdot,
pose, points, forward dynamics, RK4 step, energy and Rdot at 50 random states with
``-O0`` and with the shipped levels.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

import nsctrl
import xdist_machine
from ci_policy import Policy, allowed_skips, in_ci

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

ARM_NS = tuple(range(2, 8))

TEST_CFLAGS = "-O0"


def unoptimised_env() -> dict[str, str]:
    """``NSCTRL_CFLAGS`` with :data:`TEST_CFLAGS` appended, for a subprocess's environment."""
    return {"NSCTRL_CFLAGS": f"{os.environ.get('NSCTRL_CFLAGS', '')} {TEST_CFLAGS}".strip()}


@contextmanager
def unoptimised_build():
    """:func:`unoptimised_env` in this process while the block runs: the subprocesses
    started in it inherit it, and a library loaded in it (cached per model id for the rest
    of the process) is the ``-O0`` build."""
    old = os.environ.get("NSCTRL_CFLAGS")
    os.environ.update(unoptimised_env())
    try:
        yield
    finally:
        if old is None:
            del os.environ["NSCTRL_CFLAGS"]
        else:
            os.environ["NSCTRL_CFLAGS"] = old


def pytest_configure(config):
    """In CI a skip, an xfail or a deselection fails the run unless tests/allowed_skips.toml
    lists it with its reason (tests/ci_policy.py)."""
    config.pluginmanager.register(Policy(allowed_skips(), enforce=in_ci()), "nsctrl-ci-policy")
    xdist_machine.register(config)  # on every core: one BLAS thread, exclusive real-time tests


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


COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "results",
                                     ".hypothesis", ".pytest_cache", "__pycache__", "bin",
                                     "bench-results", "*.so", "*.o")


@pytest.fixture(scope="session")
def wheel(tmp_path_factory) -> Path:
    """The wheel, built from a copy of the checkout (pip builds in the tree: not in the
    checkout) without build isolation; shared by tests/test_packaging.py (its contents, a
    fresh venv) and tests/test_robustness.py (a non-editable install)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src, dist = tmp / "src", tmp / "dist"
    shutil.copytree(REPO, src, ignore=COPY_IGNORE)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                        "--no-build-isolation", "--disable-pip-version-check", "-w", str(dist),
                        str(src)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    shutil.rmtree(src)
    (found,) = dist.glob("nsctrl-*.whl")
    return found
