"""Tests of nsctrl.model (the Robot API) for every n in 2..7.

Equation numbers (n) are the chapter's (../shared/paper, sections 2 and 3.2).
Every arm is a seeded random one (fixture ``random_arm`` in conftest.py) and every
state comes from ``numpy.random.default_rng`` with a fixed seed, so a failure is
reproducible. Tolerances are relative to a stated scale and are chosen from the
error of the method, not from the observed error:

* rounding of the generated C: 1e-12 (symmetry, skew-symmetry, identities that
  hold term by term);
* central finite differences with h = 1e-6: truncation ~h^2, cancellation
  ~eps/h = 2e-10, tolerance 1e-6;
* Pinocchio (an independent implementation of the same rigid-body model): 1e-10;
* (22) and (28) with finite-difference partials (steps chosen so that neither
  truncation nor cancellation exceeds ~1e-10): 1e-8;
* the energy balance of an RK4 simulation: 1e-6 of the energy scale for the
  trapezoidal work integral (O(dt^2) = 1e-8), 1e-9 for the exact work of the held
  torque (only the RK4 error, O(dt^4)).
"""

from __future__ import annotations

import hashlib
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import nsctrl
from nsctrl import build
from nsctrl.build import BuildError

from conftest import random_arm_data
from ci_policy import require

REPO = Path(__file__).resolve().parents[1]
ARM_NS = tuple(range(2, 8))
N_STATES = 8  # random states per arm and test
H = 1e-6  # finite-difference step (rad, rad/s)
TOL_ROUND = 1e-12
TOL_FD = 1e-6
TOL_PIN = 1e-10

WORST: dict[str, float] = {}  # worst relative error seen per check, for reporting


def check(name: str, err: float, tol: float) -> None:
    """Assert err <= tol (both relative to a stated scale) and remember the worst error."""
    WORST[name] = max(WORST.get(name, 0.0), float(err))
    assert err <= tol, f"{name}: relative error {err:.3e} > tolerance {tol:.0e}"


def rel(a, b, scale=None) -> float:
    """max |a - b| / scale, scale = max |b| by default."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.max(np.abs(b)) if scale is None else scale
    assert s > 0, "zero scale: the comparison would be meaningless"
    return float(np.max(np.abs(a - b)) / s)


def states(robot, seed: int, k: int = N_STATES):
    """k seeded random states (q, dq): q in [-pi, pi], dq in [-3, 3] rad/s."""
    rng = np.random.default_rng([seed, robot.n])
    return [(rng.uniform(-np.pi, np.pi, robot.n), rng.uniform(-3.0, 3.0, robot.n)) for _ in range(k)]


def ddir(f, x, v, h=H):
    """Central difference of f at x along v: (f(x + h v) - f(x - h v)) / (2 h)."""
    return (np.asarray(f(x + h * v)) - np.asarray(f(x - h * v))) / (2 * h)


def jac(f, x, h=H):
    """Central-difference Jacobian of f at x; for a scalar f, its gradient."""
    cols = [ddir(f, x, e, h) for e in np.eye(len(x))]
    return np.stack(cols, axis=-1)


# --------------------------------------------------------------------------
# 1-3. R, S, Rdot and (2), (3)
# --------------------------------------------------------------------------


def test_R_symmetric_positive_definite(random_arm):
    for q, _ in states(random_arm, 1):
        R = random_arm.R(q)
        assert R.shape == (random_arm.n, random_arm.n)
        check("R symmetric", rel(R, R.T), TOL_ROUND)
        eig = np.linalg.eigvalsh((R + R.T) / 2)
        assert eig[0] > 0, f"R not positive definite at q={q}: eigenvalues {eig}"
        assert eig[0] > 1e-9 * eig[-1], f"R numerically singular at q={q}: eigenvalues {eig}"


def test_S_skew_symmetric_and_eq3(random_arm):
    """S + S^T = 0 as a matrix, hence (3) dq^T S dq = 0."""
    for q, dq in states(random_arm, 2):
        S, Rdot = random_arm.S(q, dq), random_arm.Rdot(q, dq)
        scale = np.max(np.abs(S)) + np.max(np.abs(Rdot))
        check("S + S^T", rel(S + S.T, 0, scale), TOL_ROUND)
        check("(3) dq^T S dq", abs(dq @ S @ dq) / (scale * dq @ dq), TOL_ROUND)


def test_Rdot_is_dR_dt(random_arm):
    for q, dq in states(random_arm, 3):
        check("Rdot vs FD", rel(random_arm.Rdot(q, dq), ddir(random_arm.R, q, dq)), TOL_FD)


def test_eq2_against_finite_differences(random_arm):
    """(2): S dq = 1/2 [Rdot dq - d/dq(dq^T R dq)^T], the gradient by central differences."""
    for q, dq in states(random_arm, 4):
        grad = jac(lambda x: dq @ random_arm.R(x) @ dq, q)
        rdq = random_arm.Rdot(q, dq) @ dq
        scale = np.max(np.abs(rdq)) + np.max(np.abs(grad))
        check("(2) S dq", rel(random_arm.S(q, dq) @ dq, (rdq - grad) / 2, scale), TOL_FD)


def test_S_is_christoffel_minus_half_Rdot(random_arm):
    """The whole matrix S = C - Rdot/2 with the Christoffel C (docs/interpretation.md section 2):
    C_kj = 1/2 sum_i (dR_kj/dq_i + dR_ki/dq_j - dR_ij/dq_k) dq_i, dR/dq by differences."""
    for q, dq in states(random_arm, 5):
        dR = jac(random_arm.R, q)  # dR[k, j, i] = dR_kj / dq_i
        C = 0.5 * (np.einsum("kji,i->kj", dR, dq) + np.einsum("kij,i->kj", dR, dq)
                   - np.einsum("ijk,i->kj", dR, dq))
        S, Rdot = random_arm.S(q, dq), random_arm.Rdot(q, dq)
        scale = np.max(np.abs(S)) + np.max(np.abs(Rdot))
        check("S = C - Rdot/2 (Christoffel)", rel(S, C - Rdot / 2, scale), TOL_FD)


def test_h_and_forward_dynamics_consistent(random_arm):
    """h = 1/2 Rdot dq + S dq + g, and R qdd + h = tau for qdd = forward_dynamics."""
    rng = np.random.default_rng([6, random_arm.n])
    for q, dq in states(random_arm, 6):
        R, h = random_arm.R(q), random_arm.h(q, dq)
        parts = [random_arm.Rdot(q, dq) @ dq / 2, random_arm.S(q, dq) @ dq, random_arm.g(q)]
        check("h = Rdot dq/2 + S dq + g", rel(h, sum(parts), sum(np.max(np.abs(p)) for p in parts)),
              TOL_ROUND)
        tau = rng.uniform(-5.0, 5.0, random_arm.n)
        qdd = random_arm.forward_dynamics(q, dq, tau)
        check("R qdd + h = tau", rel(R @ qdd + h, tau, np.max(np.abs(tau)) + np.max(np.abs(h))),
              TOL_PIN)


# --------------------------------------------------------------------------
# 4. Kinematics and gravity against finite differences
# --------------------------------------------------------------------------


def test_J_Jdot_g_against_finite_differences(random_arm):
    for q, dq in states(random_arm, 7):
        J = random_arm.J(q)
        assert J.shape == (2, random_arm.n)
        check("J vs FD of fk", rel(J, jac(random_arm.fk, q)), TOL_FD)
        check("Jdot vs FD of J", rel(random_arm.Jdot(q, dq), ddir(random_arm.J, q, dq)), TOL_FD)
        check("g vs FD of U", rel(random_arm.g(q), jac(random_arm.U, q)), TOL_FD)


def test_points_fk_and_kinematics_closed_form(random_arm):
    """points: joint 1 at the origin, links of the given lengths at the absolute angles
    theta_i = q_1 + ... + q_i, the tip = fk (docs/interpretation.md section 1)."""
    lengths = np.array(random_arm.spec.lengths)
    for q, _ in states(random_arm, 8):
        theta = np.cumsum(q)
        expect = np.vstack([[0.0, 0.0], np.cumsum(lengths[:, None] * np.c_[np.cos(theta),
                                                                          np.sin(theta)], axis=0)])
        pts = random_arm.points(q)
        assert pts.shape == (random_arm.n + 1, 2)
        check("points closed form", rel(pts, expect, lengths.sum()), TOL_ROUND)
        check("fk = last point", rel(random_arm.fk(q), pts[-1], lengths.sum()), TOL_ROUND)


# --------------------------------------------------------------------------
# 5. Passivity of the robot along an RK4 simulation
# --------------------------------------------------------------------------


def test_passivity_energy_balance(random_arm):
    """E(T) - E(0) = int_0^T dq^T tau dt along (1): 2000 RK4 steps of 1e-4 s, the smooth
    torque tau(t) = a sin(w t + phi) held over each step at its midpoint value tau_k.

    Scale: E_scale = max_t (kinetic energy) + max_t |U - U(0)| + sum_k |work of step k|.
    * trapezoid on the step values, W = sum_k tau_k . (dq_k + dq_k+1) dt / 2: error
      O(dt^2) (~1e-8 E_scale here); tolerance 1e-6 E_scale;
    * exact work of the held torque, W = sum_k tau_k . (q_k+1 - q_k): only the RK4
      error, O(dt^4); tolerance 1e-9 E_scale.
    """
    robot, n = random_arm, random_arm.n
    rng = np.random.default_rng([9, n])
    a, w, phi = rng.uniform(0.5, 2.0, n), rng.uniform(5.0, 30.0, n), rng.uniform(0, 2 * np.pi, n)
    dt, steps = 1e-4, 2000
    q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.0, 1.0, n)
    E0, U0 = robot.energy(q, dq), robot.U(q)
    w_trap = w_exact = w_abs = ke_max = du_max = 0.0
    for k in range(steps):
        tau = a * np.sin(w * (k + 0.5) * dt + phi)
        q1, dq1 = robot.rk4_step(q, dq, tau, dt)
        w_trap += tau @ (dq + dq1) * dt / 2
        step = tau @ (q1 - q)
        w_exact += step
        w_abs += abs(step)
        q, dq = q1, dq1
        ke_max = max(ke_max, 0.5 * dq @ robot.R(q) @ dq)
        du_max = max(du_max, abs(robot.U(q) - U0))
    dE = robot.energy(q, dq) - E0
    scale = ke_max + du_max + w_abs
    assert np.max(np.abs(dq)) > 0.5, "the arm hardly moved: the test would be vacuous"
    check("passivity, trapezoid work", abs(dE - w_trap) / scale, 1e-6)
    check("passivity, exact held-torque work", abs(dE - w_exact) / scale, 1e-9)


# --------------------------------------------------------------------------
# 6. Pinocchio as an independent oracle
# --------------------------------------------------------------------------


def pinocchio_arm(pin, spec, rng):
    """The same planar arm as a pinocchio.Model: revolute-z joints, joint i+1 at (l_i, 0, 0)
    in the frame of link i, centre of mass at (lc_i, 0, 0), inertia diag(Ixx, Iyy, I_i) about
    it (Ixx, Iyy random: they do not act in planar z-motion), a frame "tip" at (l_n, 0, 0) of
    the last link, gravity (0, -g0, 0). Returns (model, tip frame id)."""
    model, parent, place = pin.Model(), 0, pin.SE3.Identity()
    for i in range(spec.n):
        jid = model.addJoint(parent, pin.JointModelRZ(), place, f"joint{i + 1}")
        Ixx, Iyy = rng.uniform(1e-4, 1e-2, 2)
        inertia = pin.Inertia(spec.masses[i], np.array([spec.com[i], 0.0, 0.0]),
                              np.diag([Ixx, Iyy, spec.inertias[i]]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent, place = jid, pin.SE3(np.eye(3), np.array([spec.lengths[i], 0.0, 0.0]))
    tip = model.addFrame(pin.Frame("tip", parent, place, pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, -spec.gravity, 0.0])
    return model, tip


def test_against_pinocchio(random_arm):
    pin = require("pinocchio", part="Pinocchio (pip package `pin`), the independent oracle")
    robot, n = random_arm, random_arm.n
    rng = np.random.default_rng([10, n])
    model, tip = pinocchio_arm(pin, robot.spec, rng)
    data = model.createData()
    for q, dq in states(robot, 10):
        tau = rng.uniform(-5.0, 5.0, n)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        check("pin: R = crba", rel(robot.R(q), M), TOL_PIN)
        check("pin: h = nonLinearEffects", rel(robot.h(q, dq), pin.nonLinearEffects(model, data, q, dq)),
              TOL_PIN)
        check("pin: g = computeGeneralizedGravity",
              rel(robot.g(q), pin.computeGeneralizedGravity(model, data, q)), TOL_PIN)
        check("pin: forward_dynamics = aba",
              rel(robot.forward_dynamics(q, dq, tau), pin.aba(model, data, q, dq, tau)), TOL_PIN)
        check("pin: U = computePotentialEnergy",
              rel(robot.U(q), pin.computePotentialEnergy(model, data, q), scale=robot.spec.gravity
                  * np.dot(robot.spec.masses, np.cumsum(robot.spec.lengths))), TOL_PIN)
        # C with C + C^T = dM/dt and C dq = Coriolis/centrifugal torques
        C = pin.computeCoriolisMatrix(model, data, q, dq)
        check("pin: Rdot = C + C^T", rel(robot.Rdot(q, dq), C + C.T), TOL_PIN)
        check("pin: S dq = (C - Mdot/2) dq", rel(robot.S(q, dq) @ dq, (C - C.T) @ dq / 2,
                                                 np.max(np.abs(C @ dq))), TOL_PIN)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        x = data.oMf[tip].translation[:2]
        check("pin: fk = tip frame", rel(robot.fk(q), x, sum(robot.spec.lengths)), TOL_PIN)
        joints = [data.oMi[j].translation[:2] for j in range(1, n + 1)]
        check("pin: points = joint placements + tip", rel(robot.points(q), np.array(joints + [x]),
                                                           sum(robot.spec.lengths)), TOL_PIN)
        J = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)[:2]
        check("pin: J = tip frame Jacobian", rel(robot.J(q), J), TOL_PIN)
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        Jd = pin.getFrameJacobianTimeVariation(model, data, tip, pin.LOCAL_WORLD_ALIGNED)[:2]
        check("pin: Jdot = frame Jacobian time variation", rel(robot.Jdot(q, dq), Jd), TOL_PIN)


# --------------------------------------------------------------------------
# 7. (22) and (28) at random states
# --------------------------------------------------------------------------


def pid_case(robot, seed):
    """Random positive diagonal gains, alpha, q_cmd, z and a state (q, dq)."""
    rng = np.random.default_rng([seed, robot.n])
    n = robot.n
    K_P, K_I, K_D = (np.diag(rng.uniform(lo, hi, n)) for lo, hi in ((100, 1000), (100, 2500), (5, 60)))
    alpha = rng.uniform(0.01, 1.0)
    q_cmd, q = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    z, dq = rng.uniform(-0.5, 0.5, n), rng.uniform(-3.0, 3.0, n)
    return K_P, K_I, K_D, alpha, q_cmd, z, q, dq


def test_eq22_storage_function_of_the_pid(random_arm):
    """(22): dS_c/dt = e^T tau - e^T K_P e for (20), (21), with zd = e (19), qd = dq.
    dS_c/dt by the chain rule with central-difference partials (exact for a quadratic up
    to rounding). Scale: the sum of |terms| of both sides; tolerance 1e-8."""
    for k in range(N_STATES):
        K_P, K_I, K_D, _, q_cmd, z, q, dq = pid_case(random_arm, 100 + k)
        e = q_cmd - q
        tau = K_P @ e + K_I @ z - K_D @ dq  # (20)

        def Sc(z_, q_):  # (21)
            e_ = q_cmd - q_
            return 0.5 * z_ @ K_I @ z_ + 0.5 * e_ @ K_D @ e_

        dSc = ddir(lambda v: Sc(v, q), z, e) + ddir(lambda v: Sc(z, v), q, dq)
        rhs = e @ tau - e @ K_P @ e
        scale = abs(e @ K_P @ e) + abs(e @ K_I @ z) + abs(e @ K_D @ dq)
        check("(22) dS_c/dt", abs(dSc - rhs) / scale, 1e-8)


def lyapunov_27(robot, K_P, K_I, K_D, alpha, q_cmd):
    """The Lyapunov candidate S(z, q, dq) of (27)."""
    def S(z, q, dq):
        e = q_cmd - q
        R = robot.R(q)
        return (0.5 * alpha * z @ K_I @ z + 0.5 * alpha * e @ K_D @ e + z @ K_I @ e
                + 0.5 * dq @ R @ dq + robot.U(q) + 0.5 * e @ K_P @ e - alpha * e @ R @ dq)
    return S


def test_eq28_lyapunov_derivative_along_closed_loop(random_arm):
    """(28): dS/dt of (27) along the closed loop (23) of the robot under the PID (20).

    The vector field is exact: zd = e, qd = dq, qdd = forward_dynamics(q, dq, tau(20)).
    dS/dt = dS/dz . e + dS/dq . dq + dS/ddq . qdd, each partial a central difference along
    the unit vector of its direction. S is quadratic in z and in dq, so there the central
    difference is exact for any step: step 1 (no cancellation; with qdd ~ 1e5 rad/s^2 from
    the high gains, a step of 1e-5 would lose ~1e-6 to rounding). In q (trigonometric) the
    step is 1e-4: truncation ~1e-8 relative. The right-hand side of (28) is evaluated from
    robot.R, Rdot, S, g. Scale: the sum of |terms| of (28); tolerance 1e-8.
    """
    robot = random_arm
    for k in range(N_STATES):
        K_P, K_I, K_D, alpha, q_cmd, z, q, dq = pid_case(robot, 200 + k)
        S = lyapunov_27(robot, K_P, K_I, K_D, alpha, q_cmd)
        e = q_cmd - q
        tau = K_P @ e + K_I @ z - K_D @ dq  # (20)
        qdd = robot.forward_dynamics(q, dq, tau)  # (23)

        def along(f, x, v, h):
            nv = np.linalg.norm(v)
            return nv * ddir(f, x, v / nv, h)

        dS = (along(lambda v: S(v, q, dq), z, e, 1.0) + along(lambda v: S(z, v, dq), q, dq, 1e-4)
              + along(lambda v: S(z, q, v), dq, qdd, 1.0))
        R, Rdot, Sk, g = robot.R(q), robot.Rdot(q, dq), robot.S(q, dq), robot.g(q)
        terms = [-e @ (alpha * K_P - K_I) @ e, -dq @ (K_D - alpha * R) @ dq,
                 alpha * e @ (-Rdot / 2 + Sk) @ dq, alpha * e @ g]
        check("(28) dS/dt", abs(dS - sum(terms)) / sum(abs(t) for t in terms), 1e-8)


def test_closed_loop_equilibrium(random_arm):
    """(z, q, dq) = (K_I^-1 g(q_cmd), q_cmd, 0) is an equilibrium of (23): qdd = 0 there."""
    robot = random_arm
    for k in range(N_STATES):
        K_P, K_I, K_D, _, q_cmd, _, _, _ = pid_case(robot, 300 + k)
        g = robot.g(q_cmd)
        z_star = np.linalg.solve(K_I, g)
        tau = K_I @ z_star  # (20) with e = 0, dq = 0
        qdd = robot.forward_dynamics(q_cmd, np.zeros(robot.n), tau)
        scale = np.max(np.abs(np.linalg.solve(robot.R(q_cmd), g)))
        check("equilibrium of (23)", rel(qdd, 0, scale), TOL_ROUND * 100)


# --------------------------------------------------------------------------
# 8. Errors
# --------------------------------------------------------------------------

# method -> its array arguments, in order; scalar "dt" last for rk4_step
SIGNATURES = {
    "R": ("q",), "S": ("q", "dq"), "Rdot": ("q", "dq"), "g": ("q",), "U": ("q",),
    "h": ("q", "dq"), "fk": ("q",), "J": ("q",), "Jdot": ("q", "dq"),
    "forward_dynamics": ("q", "dq", "tau"), "points": ("q",),
    "rk4_step": ("q", "dq", "tau", "dt"), "energy": ("q", "dq"), "dgdq": ("q",),
}
ARG_CASES = [pytest.param(m, a, id=f"{m}-{a}") for m, args in SIGNATURES.items() for a in args]


def valid_args(robot, method):
    n = robot.n
    values = {"q": np.linspace(0.1, 0.7, n), "dq": np.linspace(-1.0, 1.0, n),
              "tau": np.linspace(-2.0, 2.0, n), "dt": 1e-3}
    return {a: values[a] for a in SIGNATURES[method]}


def call(robot, method, args):
    return getattr(robot, method)(*args.values())


@pytest.mark.parametrize("method, arg", ARG_CASES)
def test_bad_arguments_raise_value_error_naming_them(random_arm, method, arg):
    robot, n = random_arm, random_arm.n
    ok = valid_args(robot, method)
    call(robot, method, ok)  # the valid call works
    if arg == "dt":
        bad_shapes = [np.array([1e-3, 1e-3]), np.zeros((1, 2))]
        shape_msg = rf"\b{arg} must be a scalar"
    else:
        bad_shapes = [np.zeros(n - 1), np.zeros(n + 1), np.zeros((n, n)), np.zeros((n, 1)), 0.5]
        shape_msg = rf"\b{arg} must have shape \({n},\)"
    for bad in bad_shapes:
        with pytest.raises(ValueError, match=shape_msg):
            call(robot, method, {**ok, arg: bad})
    with pytest.raises(ValueError, match=rf"\b{arg} must be an array of"):
        call(robot, method, {**ok, arg: "not a number"})
    for value in (np.nan, np.inf, -np.inf):
        bad = np.array(ok[arg], dtype=float, copy=True).reshape(-1)
        k = len(bad) - 1
        bad[k] = value
        if arg == "dt":
            bad = bad[0]
        with pytest.raises(ValueError, match=rf"\b{arg}\[{k}\] = {value!r} is not finite"):
            call(robot, method, {**ok, arg: bad})


def _planar(n, **change):
    """Valid Robot.planar data of an n-link arm with some fields changed."""
    d = {"lengths": [0.3] * n, "masses": [1.0] * n, "inertias": [0.01] * n, "com": [0.1] * n,
         "gravity": 9.81}
    d.update(change)
    return d


PLANAR_CASES = [
    (_planar(3, masses=[1.0, 0.0, 1.0]), "masses[1]"),
    (_planar(4, masses=[-1.0, 1.0, 1.0, 1.0]), "masses[0]"),
    (_planar(3, masses=[1.0, float("nan"), 1.0]), "masses[1]"),
    (_planar(3, lengths=[0.3, 0.3, 0.0], com=None), "lengths[2]"),
    (_planar(2, lengths=[-0.3, 0.3], com=None), "lengths[0]"),
    (_planar(3, inertias=[0.01, -0.01, 0.01]), "inertias[1]"),
    (_planar(3, com=[0.1, -0.1, 0.1]), "com[1]"),
    (_planar(3, gravity=-9.81), "gravity"),
    (_planar(1), "lengths"),
    (_planar(8), "lengths"),
    (_planar(4, masses=[1.0, 1.0, 1.0]), "masses"),
    (_planar(4, inertias=[0.01] * 5), "inertias"),
    (_planar(4, com=[0.1] * 3), "com"),
]


@pytest.mark.parametrize("data, field", PLANAR_CASES,
                         ids=[f"{f}-n={len(d['lengths'])}" for d, f in PLANAR_CASES])
def test_planar_rejects_invalid_data(data, field):
    with pytest.raises(ValueError) as info:
        nsctrl.Robot.planar(**data)
    msg = str(info.value)
    assert re.search(rf"(^|\W){re.escape(field)} = ", msg), f"message does not name {field}: {msg}"


def test_planar_accepts_valid_data():
    """Zero inertia (a point mass on the link axis) and g0 = 0 are valid."""
    robot = nsctrl.Robot.planar([0.3, 0.2], [1.0, 0.5], [0.0, 0.0], gravity=0.0)
    assert robot.n == 2
    check("planar defaults com = l/2", rel(robot.spec.com, [0.15, 0.1]), TOL_ROUND)
    assert np.all(robot.g(np.array([0.3, -0.2])) == 0.0)


# --------------------------------------------------------------------------
# 9. Generated code up to date
# --------------------------------------------------------------------------


@pytest.mark.parametrize("n", ARM_NS, ids=lambda n: f"n={n}")
def test_generated_code_up_to_date(n, monkeypatch):
    man = build.check_generated(build.planar_id(n))
    assert man["n"] == n and man["model_id"] == build.planar_id(n)
    from nsctrl.spec import ident  # the generator's sources ship with nsctrl (nsctrl.derive)

    assert man["derive_sha256"] == ident.source_hash(), (
        f"generated/nsctrl_{build.planar_id(n)}.json was generated from other derive/ sources: "
        "run `make derive`")


def test_tampered_generated_code_is_detected(tmp_path, monkeypatch):
    copy = tmp_path / "generated"
    shutil.copytree(build.generated_dir(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(build, "generated_dir", lambda: copy)
    ids = {n: build.planar_id(n) for n in ARM_NS}
    for mid in build.shipped_models():
        build.check_generated(mid)  # the untouched copy passes
    n = ids[4]
    c_file = copy / f"nsctrl_{n}.c"
    original = c_file.read_bytes()
    data = bytearray(original)
    data[len(data) // 2] ^= 0x01  # one byte
    c_file.write_bytes(bytes(data))
    assert hashlib.sha256(data).hexdigest() != build.manifest(n)["files_sha256"][c_file.name]
    with pytest.raises(BuildError, match=rf"nsctrl_{n}\.c does not match its manifest.*make derive"):
        build.check_generated(n)
    with pytest.raises(BuildError, match="make derive"):
        build.load.__wrapped__(n)  # the loader itself (bypassing its in-process cache)
    for other in build.shipped_models():
        if other != n:
            build.check_generated(other)  # the tamper is attributed to n only
    c_file.write_bytes(original)
    build.check_generated(n)
    (copy / f"nsctrl_{n}.h").unlink()
    with pytest.raises(BuildError, match=r"is missing; reinstall nsctrl \(pip install --force-reinstall nsctrl\), or run `make derive`"):
        build.check_generated(n)
    (copy / f"nsctrl_{ids[5]}.json").write_text("{ not json")
    with pytest.raises(BuildError, match=r"corrupt.*make derive"):
        build.check_generated(ids[5])


def test_with_gravity_changes_only_g0():
    robot = nsctrl.Robot.paper()
    flat = robot.with_gravity(0.0)
    q = np.array([0.3, -0.2, 0.5, 0.1])
    assert np.array_equal(flat.R(q), robot.R(q))
    assert np.all(flat.g(q) == 0.0)
    assert np.allclose(robot.with_gravity(2 * 9.81).g(q), 2 * robot.g(q), rtol=1e-14)
    for bad in (-1.0, float("nan"), "9.81"):
        with pytest.raises(ValueError, match="gravity"):
            robot.with_gravity(bad)


def test_rk4_step_equals_rk4_of_forward_dynamics(random_arm):
    """The generated RK4 step evaluates sin/cos once and takes the stages from the
    angle-sum identity: it must equal four direct forward-dynamics evaluations to
    rounding, up to |dq| = 1000 rad/s (|dt dq| = 0.1 rad per step)."""
    robot = random_arm
    rng = np.random.default_rng(77 + robot.n)
    dt = 1e-4
    worst = 0.0
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        dq = rng.uniform(-1, 1, robot.n) * 10 ** rng.uniform(-2, 3)
        tau = rng.normal(size=robot.n) * 5
        f = lambda q_, v_: (v_, robot.forward_dynamics(q_, v_, tau))  # noqa: E731
        k1 = f(q, dq)
        k2 = f(q + dt / 2 * k1[0], dq + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], dq + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], dq + dt * k3[1])
        ref = (q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
               dq + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
        got = robot.rk4_step(q, dq, tau, dt)
        for a, b in zip(got, ref):
            worst = max(worst, np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))
    assert worst < 1e-12


@pytest.mark.parametrize("which", ["planar4", "panda"])
@pytest.mark.parametrize("friction_on", [(), (0,), (0, 1, 2, 3)])
def test_rk4_step_with_drive_terms_equals_rk4_of_forward_dynamics(which, friction_on):
    """The RK4 step takes a form without the friction term (no tanh) when every friction
    coefficient is 0 and one with it otherwise; the Panda's computes the forward dynamics'
    terms of p alone once a step. Each must equal four forward-dynamics evaluations (which
    always carry the friction term) to rounding, with armature and damping on every joint
    and friction on none, one or four joints. 1e-12: rounding of the two evaluation orders
    over a step (as test_rk4_step_equals_rk4_of_forward_dynamics)."""
    from types import SimpleNamespace

    base = nsctrl.Robot.panda() if which == "panda" else nsctrl.Robot.planar(**random_arm_data(4, seed=1004))
    n = base.n
    rng = np.random.default_rng(4242 + n + len(friction_on))
    friction = np.zeros(n)
    friction[list(friction_on)] = rng.uniform(0.5, 2.0, len(friction_on))
    drive = SimpleNamespace(armature=rng.uniform(0.01, 0.1, n), damping=rng.uniform(0.1, 1.0, n),
                            friction=friction)
    robot = nsctrl.Robot(base.spec, joint_dynamics=drive)
    dt, worst = 1e-4, 0.0
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-1, 1, n) * 10 ** rng.uniform(-3, 1)  # through tanh's knee at 0.01 rad/s
        tau = rng.normal(size=n) * 5
        f = lambda q_, v_: (v_, robot.forward_dynamics(q_, v_, tau))  # noqa: E731
        k1 = f(q, dq)
        k2 = f(q + dt / 2 * k1[0], dq + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], dq + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], dq + dt * k3[1])
        ref = (q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
               dq + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
        for a, b in zip(robot.rk4_step(q, dq, tau, dt), ref):
            worst = max(worst, np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))
    assert worst < 1e-12
    if friction_on:  # the friction term acts: the step differs from the frictionless plant's
        rigid = nsctrl.Robot(base.spec, joint_dynamics=SimpleNamespace(
            armature=drive.armature, damping=drive.damping, friction=np.zeros(n)))
        assert np.max(np.abs(robot.rk4_step(q, dq, tau, dt)[1] - rigid.rk4_step(q, dq, tau, dt)[1])) > 1e-8
