"""A plain NumPy implementation of docs/controller.md (docs/interpretation.md sections 3, 5).

The test oracle for the generated controller: written from the document, not
from the generator, and using only the robot's kinematics and g(q). The
orientation error of the pose task is Pinocchio's ``log3`` (an implementation of
the rotation logarithm independent of nsctrl's).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def task(robot, w, q):
    """(task error e (m), task Jacobian (m x n)) of docs/controller.md step 2."""
    x, J = robot.fk(q), robot.task_jacobian(q, w.task)
    e = np.asarray(w.x_cmd) - x
    if w.task == "pose":
        R = robot.pose(q)[:3, :3]
        e = np.concatenate([e, pin.log3(np.array(w.R_cmd()) @ R.T)])
    return e, J


def cond_estimate(JJT):
    """Step 6's estimate: cond(J J^T) for m = 2, else ||J J^T||_F ||(J J^T)^-1||_F."""
    if len(JJT) == 2:
        return np.linalg.cond(JJT)
    return np.linalg.norm(JJT, "fro") * np.linalg.norm(np.linalg.inv(JJT), "fro")


def pinv(J, sc):
    """J^T (J J^T + lambda^2 I)^-1, damped once the estimate of cond(J J^T) > cond_max
    (step 6)."""
    JJT = J @ J.T
    lam2 = sc.singularity.damping ** 2 if not cond_estimate(JJT) <= sc.singularity.cond_max else 0.0
    return J.T @ np.linalg.inv(JJT + lam2 * np.eye(len(JJT)))


def quintic(t: float, T: float) -> float:
    u = 1.0 if T <= 0 else min(max(t / T, 0.0), 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


class ReferenceController:
    """Step 1-9 of docs/controller.md for one scenario; forward-Euler filters."""

    def __init__(self, scenario, robot, J_n, kind):
        self.sc, self.robot, self.J_n, self.kind = scenario, robot, np.asarray(J_n, float), kind
        self.gains = scenario.gains
        q0, dq0 = np.asarray(scenario.q0, float), np.asarray(scenario.dq0, float)
        w = scenario.work
        J0 = robot.task_jacobian(q0, w.task)
        self.w = q0.copy()
        self.eta_W = w.g_W * J0 @ dq0
        self.xi_d = scenario.dob.g_dis * self.J_n * dq0 + robot.g(q0)
        self.z = np.zeros(scenario.n)
        N0 = np.eye(scenario.n) - np.linalg.pinv(J0) @ J0
        self.xi_N = (self.gains.g_N * N0 @ dq0) if kind == "nso" else np.zeros(scenario.n)
        self.k = 0

    def step(self, q, dq):
        sc, w, r, G = self.sc, self.sc.work, self.robot, self.gains
        Ts, t = sc.Ts, self.k * sc.Ts
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        # 1
        g_v = sc.sensing.g_v
        dq_u = g_v * (q - self.w) if sc.sensing.velocity == "pseudo-diff" else dq
        self.w = self.w + Ts * g_v * (q - self.w)
        # 2
        e_x, J = task(r, w, q)
        xd = J @ dq_u
        # 3
        q0, qf = np.asarray(sc.q0), np.asarray(sc.null.q_cmd)
        q_cmd = q0 + (qf - q0) * quintic(t, sc.null.blend_time)
        # 4 (15)
        xdd_ref = np.asarray(w.K_P) * e_x + np.asarray(w.K_D) * (np.asarray(w.xd_cmd) - xd)
        # 5 (12)
        xdd_dis_hat = (self.eta_W - w.g_W * xd) * float(w.observer)
        u_x = xdd_ref + xdd_dis_hat
        self.eta_W = self.eta_W + Ts * w.g_W * (u_x + w.g_W * xd - self.eta_W)
        # 6
        Jp = pinv(J, sc)
        qdd_work = Jp @ u_x
        # 7
        e = q_cmd - q
        KP, KD = np.asarray(G.K_P), np.asarray(G.K_D)
        if self.kind == "pid":
            qdd_null = KP * e + np.asarray(G.K_I) * self.z - KD * dq_u
            self.z = self.z + Ts * e
        else:
            N = np.eye(sc.n) - Jp @ J
            qdd_dis_hat = self.xi_N - G.g_N * N @ dq_u
            qdd_null = KP * e - KD * dq_u + qdd_dis_hat
            self.xi_N = self.xi_N + Ts * G.g_N * (N @ qdd_null + G.g_N * N @ dq_u - self.xi_N)
        # 8, 9
        qdd_ref = qdd_work + qdd_null
        g_dis = sc.dob.g_dis
        tau_dis_hat = self.xi_d - g_dis * self.J_n * dq_u
        tau = self.J_n * qdd_ref + tau_dis_hat
        if sc.actuation.torque_limit:
            lim = np.minimum(np.asarray(sc.robot.tau_max(), float), 1e300)
            tau = np.clip(tau, -lim, lim)
        self.xi_d = self.xi_d + Ts * g_dis * (tau + g_dis * self.J_n * dq_u - self.xi_d)
        self.k += 1
        return tau
