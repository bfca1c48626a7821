"""The chapter's closed loop on a URDF arm in plain NumPy, with Pinocchio as model and plant.

The baseline of the spatial benchmark (issue: the controllers on a 7-joint arm): the
same discrete law as ``docs/controller.md`` for the ``position`` (m = 3) and ``pose``
(m = 6) tasks and the same plant (RK4 of (1) with ``pinocchio.aba``, ``substeps``
steps of ``Ts / substeps`` per period, torque held), written as a competent NumPy +
Pinocchio programmer would:

* Pinocchio does the kinematics once per period: ``computeJointJacobians`` (forward
  kinematics and every joint's Jacobian in one pass), ``updateFramePlacement`` of the tip
  frame and ``getFrameJacobian`` (LOCAL_WORLD_ALIGNED), ``log3`` for the orientation
  error (computing the frame Jacobian with ``computeFrameJacobian`` after
  ``framesForwardKinematics`` would repeat the forward kinematics);
* the m x m resolution is one ``np.linalg.inv`` of A = J J^T (the law needs A^-1 u_x and,
  for the null-space observer's N = I - J+ J, A^-1 J: m + 1 + n right-hand sides, so the
  inverse costs what the solve would);
* the damping's condition number is ``cond(A, 'fro') = |A|_F |A^-1|_F`` (what
  ``np.linalg.cond(A, 'fro')`` computes) from that inverse: two dot products, where
  ``eigvalsh`` every period would cost about one more solve. It bounds cond_2 from above
  (cond_2 <= cond_F <= m cond_2), the same estimate nsctrl's generated law compares with
  cond_max (docs/controller.md step 6, from its LDL^T factorisation). Both switch the
  damping on only near a singular configuration (cond_max = 1e4); on the shipped
  scenarios cond_2 < 100, the damping never switches on in either, and the laws are the
  same;
* arrays are allocated once: A, A^-1 J, J+ J, N, the task error and the joint-space
  vectors are written in place (``out=``) every period.

benchmarks/README.md compares the loop line by line with nsctrl's law. It reproduces
``nsctrl.simulate``'s trajectory to rounding (``tests/test_bench_spatial.py``), reads only
the scenario's numbers and the URDF, never nsctrl's generated code.
"""

from __future__ import annotations

import math
import time

import numpy as np

NO_LIMIT = 1e300


def pinocchio_chain(spec):
    """``(model, data, tip_frame_id)``: Pinocchio's model of a URDF robot spec, every joint off
    the chain from base to tip locked at zero (its reduced model), gravity (0, 0, -g0)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(spec.urdf))
    keep = set(spec.chain.joint_names)
    lock = [j for j in range(1, full.njoints) if full.names[j] not in keep]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert tuple(model.names[1:]) == tuple(spec.chain.joint_names)
    model.gravity.linear = np.array([0.0, 0.0, -spec.gravity])
    return model, model.createData(), model.getFrameId(spec.tip)


class SpatialBaselineLoop:
    """The closed loop of one scenario on a URDF arm; ``run()`` as
    :meth:`benchmarks.baseline.BaselineLoop.run`."""

    def __init__(self, scenario):
        import pinocchio as pin

        self.pin, self.sc = pin, scenario
        self.kind = scenario.gains.kind
        if self.kind not in ("pid", "nso"):
            raise ValueError(f"controller kind {self.kind!r} is not a sampled null-space controller")
        self.model, self.data, self.fid = pinocchio_chain(scenario.robot)
        self.n = scenario.n
        q0 = np.asarray(scenario.q0, float)
        self.q0, self.dq0 = q0, np.asarray(scenario.dq0, float)
        M = pin.crba(self.model, self.data, q0)
        self.J_n = (np.asarray(scenario.dob.J_n, float) if scenario.dob.J_n is not None
                    else np.diag(M).copy())
        self.g0 = pin.computeGeneralizedGravity(self.model, self.data, q0).copy()
        effort = np.minimum(np.asarray(scenario.robot.tau_max(), float), NO_LIMIT)
        self.tau_max = effort if scenario.actuation.torque_limit else None

    def _task(self, q, J6, e):
        """(e_x, J_t) at q: the task error (written into e) and Jacobian (J6 receives the
        6 x n Jacobian); one forward kinematics."""
        pin = self.pin
        pin.computeJointJacobians(self.model, self.data, q)
        oMf = pin.updateFramePlacement(self.model, self.data, self.fid)
        J6[:] = pin.getFrameJacobian(self.model, self.data, self.fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.subtract(self.x_cmd, oMf.translation, out=e[:3])
        if self.pose:
            e[3:] = pin.log3(self.R_cmd @ oMf.rotation.T)
            return e, J6
        return e, J6[:3]

    def run(self, n_periods: int | None = None, dq_limit: float = 1e3) -> dict:
        """Simulate ``n_periods`` (default the scenario's) periods of the closed loop.

        One function on purpose (longer than the project's 80 lines), as
        :meth:`benchmarks.baseline.BaselineLoop.run`: parameters and work arrays in
        locals, no Python call of its own per period, as a careful user's loop."""
        sc, n, pin = self.sc, self.n, self.pin
        N = sc.n_periods if n_periods is None else int(n_periods)
        every = sc.record_every
        R = N // every + 1 + (N % every != 0)
        rec_t, rec_q, rec_dq, rec_tau = np.zeros(R), np.zeros((R, n)), np.zeros((R, n)), np.zeros((R, n))
        w = sc.work
        self.pose = w.task == "pose"
        self.x_cmd = np.asarray(w.x_cmd, float)
        self.R_cmd = np.array(w.R_cmd()) if self.pose else None
        Ts, m = float(sc.Ts), len(w.K_P)
        KPw, KDw, vc = (np.asarray(v, float) for v in (w.K_P, w.K_D, w.xd_cmd))
        g_W, wso = float(w.g_W), float(w.observer)
        g_dis, J_n = float(sc.dob.g_dis), self.J_n
        gJn = g_dis * J_n
        q_start, dq_fin = self.q0, np.asarray(sc.null.q_cmd, float) - self.q0
        T_blend = float(sc.null.blend_time)
        sing = sc.singularity
        cond_max, lam2_on = float(sing.cond_max), float(sing.damping) ** 2
        G = sc.gains
        KP, KD = np.asarray(G.K_P, float), np.asarray(G.K_D, float)
        pid = self.kind == "pid"
        KI = np.asarray(G.K_I, float) if pid else None
        g_N = None if pid else float(G.g_N)
        tau_max = self.tau_max
        eye_m = np.eye(m)

        J6, e_buf = np.empty((6, n)), np.empty(m)
        A, JpJ, Nm, AinvJ = np.empty((m, m)), np.empty((n, n)), np.empty((n, n)), np.empty((m, n))
        eye_n = np.eye(n)
        y = np.concatenate([self.q0, self.dq0])
        yq, yv = y[:n], y[n:]
        e_x, J = self._task(yq, J6, e_buf)
        eta_W = g_W * (J @ yv)
        xi_d = gJn * yv + self.g0
        if pid:
            null = np.zeros(n)
        else:
            N0 = np.eye(n) - J.T @ np.linalg.solve(J @ J.T, J)
            null = g_N * (N0 @ yv)
        tau, tmp = np.empty(n), np.empty(n)
        h = Ts / sc.substeps
        k1, k2, k3, k4, yt = (np.empty(2 * n) for _ in range(5))
        model, data, aba = self.model, self.data, pin.aba
        inv, vdot, sqrt = np.linalg.inv, np.vdot, math.sqrt

        def deriv(ys, ks):
            ks[:n] = ys[n:]
            ks[n:] = aba(model, data, ys[:n], ys[n:], tau)

        t0 = time.perf_counter()
        for k in range(N + 1):
            t = k * Ts
            dq_u = yv
            e_x, J = self._task(yq, J6, e_buf)                # 2
            xd = J @ dq_u
            u = 1.0 if T_blend <= 0 else min(max(t / T_blend, 0.0), 1.0)
            q_cmd = q_start + dq_fin * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)   # 3
            u_x = KPw * e_x + KDw * (vc - xd) + wso * (eta_W - g_W * xd)          # 4, 5
            eta_W += Ts * g_W * (u_x + g_W * xd - eta_W)
            np.matmul(J, J.T, out=A)                          # 6
            Ainv = inv(A)
            if sqrt(vdot(A, A) * vdot(Ainv, Ainv)) > cond_max:  # cond(A, 'fro')
                Ainv = inv(A + lam2_on * eye_m)
            err = q_cmd - yq
            if pid:                                           # 7, (31)
                qdd_ref = J.T @ (Ainv @ u_x)
                qn = KP * err + KI * null - KD * dq_u
                null += Ts * err
            else:                                             # 7, (32)
                qdd_ref = J.T @ (Ainv @ u_x)
                np.matmul(Ainv, J, out=AinvJ)
                np.matmul(J.T, AinvJ, out=JpJ)
                np.subtract(eye_n, JpJ, out=Nm)
                Ndq = Nm @ dq_u
                qn = KP * err - KD * dq_u + (null - g_N * Ndq)
                null += Ts * g_N * (Nm @ qn + g_N * Ndq - null)
            qdd_ref += qn                                     # 8
            Jn_dq = gJn * dq_u                                # 9
            np.multiply(J_n, qdd_ref, out=tau)
            tau += xi_d - Jn_dq
            if tau_max is not None:
                np.clip(tau, -tau_max, tau_max, out=tau)
            np.add(tau, Jn_dq, out=tmp)
            tmp -= xi_d
            xi_d += Ts * g_dis * tmp
            if k % every == 0 or k == N:
                r = k // every + (k % every != 0)
                rec_t[r], rec_q[r], rec_dq[r], rec_tau[r] = t, yq, yv, tau
                if not np.abs(yv).max() < dq_limit:
                    raise RuntimeError(f"diverged at t = {t:.4f} s")
            if k == N:
                break
            for _ in range(sc.substeps):                      # plant: RK4 of (1), tau held
                deriv(y, k1)
                np.multiply(k1, h / 2, out=yt)
                yt += y
                deriv(yt, k2)
                np.multiply(k2, h / 2, out=yt)
                yt += y
                deriv(yt, k3)
                np.multiply(k3, h, out=yt)
                yt += y
                deriv(yt, k4)
                y += (h / 6) * (k1 + 2 * (k2 + k3) + k4)
        wall = time.perf_counter() - t0
        return {"t": rec_t, "q": rec_q, "dq": rec_dq, "tau": rec_tau, "wall_time": wall,
                "n_periods": N}


def simulate(scenario, n_periods: int | None = None) -> dict:
    """Run the spatial baseline closed loop of a scenario."""
    return SpatialBaselineLoop(scenario).run(n_periods)
