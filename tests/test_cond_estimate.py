"""The laws' condition estimate of J J^T and the damping switch (docs/controller.md step 6).

For m = 3, 6 the generated law records and compares kappa_F = ||J J^T||_F ||(J J^T)^-1||_F,
an upper bound of the 2-norm condition number: cond_2 <= kappa_F <= m cond_2. Checked here
on the Panda against NumPy (an independent computation: LAPACK's inverse and its 2-norm
condition number), at seeded random configurations and near its singular ones, against the
estimate the laws had before (5 power and 5 inverse iterations, a lower bound of cond_2,
written again here in NumPy), and through the switch itself: the first step's
qdd_ref_work is the damped or the undamped resolution as kappa_F is above or below
cond_max.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from nsctrl import Controller, Robot, load_scenario
from nsctrl.feasibility import cond_estimate

READY = np.array([0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])
#: near the Panda's singular configurations: upright and stretched (all joints near 0;
#: q4 = 0 lies outside its range, which the estimate does not care about), the elbow
#: stretched at its limit q4 = -0.07, that with the shoulder upright as well, and the elbow
#: folded past its range (found by a random ascent of cond_2 of the position task: 9e5
#: there, 2e7 for the pose)
NEAR_SINGULAR = {"upright 1e-3": np.full(7, 1e-3), "upright 1e-2": np.full(7, 1e-2),
                 "elbow": READY + np.array([0, 0, 0, 3 * np.pi / 4 - 0.07, 0, 0, 0]),
                 "elbow, shoulder": np.array([0, 0, 0, -0.07, 0, 1.0, 0]),
                 "folded": np.array([-0.101, -0.712, 0.293, -3.608, -0.232, 2.67, 0.619])}
TASKS = {"pose": 6, "position": 3}


@pytest.fixture(scope="module")
def panda():
    return Robot.panda()


def law_cond(panda, task, q, cond_max=None):
    """(the law's recorded cond_JJT, its qdd_ref_work, e_x) of the first step from rest at q."""
    sc = load_scenario(f"panda-{task}", controller="pid")
    if cond_max is not None:
        sc = dataclasses.replace(sc, singularity=dataclasses.replace(sc.singularity,
                                                                     cond_max=cond_max))
    ctrl = Controller(sc, panda)
    ctrl.reset(q, np.zeros(7))
    ctrl.step(q, np.zeros(7))
    d = ctrl.diagnostics
    return float(d["cond_JJT"][0]), d["qdd_ref_work"], d["e_x"], sc


def old_estimate(A):
    """The laws' estimate before kappa_F: Rayleigh quotients after 5 power and 5 inverse
    iterations from the all-ones vector (a lower bound of cond_2)."""
    tr = np.trace(A)
    inv = np.linalg.inv(A + 1e-15 * tr * np.eye(len(A)))
    x = y = np.ones(len(A))
    for _ in range(5):
        x, y = A @ x / tr, inv @ y * tr
    lam_max = x @ A @ x / (x @ x)
    return lam_max / max(y @ A @ y / (y @ y), 1e-300 * lam_max)


def configurations(panda, count=12, seed=19):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(panda.limits.lower), np.asarray(panda.limits.upper)
    return [rng.uniform(lo, hi) for _ in range(count)]


@pytest.mark.parametrize("task", TASKS)
def test_estimate_is_kappa_F_and_bounds_cond_2(panda, task):
    m = TASKS[task]
    qs = configurations(panda) + list(NEAR_SINGULAR.values())
    for q in qs:
        cond, *_ = law_cond(panda, task, q)
        J = panda.task_jacobian(q, task)
        A = J @ J.T
        kappa_F = np.linalg.norm(A, "fro") * np.linalg.norm(np.linalg.inv(A), "fro")
        cond_2 = np.linalg.cond(A)
        # the LDL^T inverse and LAPACK's agree to about cond_2 * eps relative (cond_2 up
        # to 2e7 here: ~4e-9); 1e-7 leaves a factor 25
        assert cond == pytest.approx(kappa_F, rel=1e-7), (q, cond, kappa_F)
        # the bound itself, with the same relative slack for the rounding of cond_2
        assert cond_2 * (1 - 1e-7) <= cond <= m * cond_2 * (1 + 1e-7), (q, cond, cond_2)
        assert cond == pytest.approx(cond_estimate(panda, q, task), rel=1e-7)


@pytest.mark.parametrize("task", TASKS)
def test_flags_what_the_old_estimate_flagged(panda, task):
    """Every threshold the old estimate crossed at a configuration, kappa_F crosses too
    (kappa_F >= cond_2 >= the old estimate); the thresholds span the near-singular values
    met here (1e2 .. 2e7)."""
    crossed = 0
    for q in configurations(panda) + list(NEAR_SINGULAR.values()):
        cond, *_ = law_cond(panda, task, q)
        J = panda.task_jacobian(q, task)
        old = old_estimate(J @ J.T)
        for cond_max in (1e2, 1e3, 1e4, 1e5, 1e6):
            if old > cond_max:
                crossed += 1
                assert cond > cond_max, (q, cond, old, cond_max)
    assert crossed >= 4  # the set does reach them (the folded arm alone: 1e2 .. 1e5)


def test_exactly_singular_is_infinite_and_damped(panda):
    """At q = 0 the Panda's pose Jacobian is rank deficient (joints 1, 3, 5, 7 on one
    vertical line): the recorded estimate is inf (not NaN, which a stop would miss) and
    the resolution is the damped one, finite."""
    cond, qdd_work, e_x, sc = law_cond(panda, "pose", np.zeros(7))
    assert cond == np.inf
    J = panda.task_jacobian(np.zeros(7), "pose")
    b = np.asarray(sc.work.K_P) * e_x
    damped = J.T @ np.linalg.solve(J @ J.T + sc.singularity.damping ** 2 * np.eye(6), b)
    assert np.all(np.isfinite(qdd_work))
    # a solve at cond(J J^T + lambda^2 I) ~ 1e4: relative rounding ~1e-12; 1e-9 to spare
    assert np.allclose(qdd_work, damped, rtol=1e-9, atol=1e-9 * np.abs(damped).max())


@pytest.mark.parametrize("task", TASKS)
def test_switch_compares_kappa_F_with_cond_max(panda, task):
    """At READY (cond_2 65 / 5.2, kappa_F 110 / 7.0 for pose / position): cond_max between
    cond_2 and kappa_F damps (the bound's earlier switch), cond_max above kappa_F does not.
    From rest, without limit terms there, qdd_ref_work = J^T (J J^T + lambda^2 I)^-1 K_Pw e_x."""
    J = panda.task_jacobian(READY, task)
    A = J @ J.T
    cond_2, kappa_F = np.linalg.cond(A), cond_estimate(panda, READY, task)
    assert cond_2 < kappa_F
    results = {}
    for name, cond_max in (("between", (cond_2 + kappa_F) / 2), ("above", 1.01 * kappa_F),
                           ("below", 0.99 * cond_2)):
        _, qdd_work, e_x, sc = law_cond(panda, task, READY, cond_max)
        b = np.asarray(sc.work.K_P) * e_x
        lam2 = sc.singularity.damping ** 2
        damped = J.T @ np.linalg.solve(A + lam2 * np.eye(len(A)), b)
        undamped = J.T @ np.linalg.solve(A, b)
        assert np.abs(damped - undamped).max() > 1e-6 * np.abs(undamped).max()  # tells apart
        want = undamped if name == "above" else damped
        # well conditioned (cond_2 <= 65): the two solves agree to ~1e-14 relative
        assert np.allclose(qdd_work, want, rtol=1e-10, atol=1e-10 * np.abs(want).max()), name
        results[name] = qdd_work
    assert not np.allclose(results["between"], results["above"])
