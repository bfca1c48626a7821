"""The chapter's closed loop in plain NumPy, with Pinocchio's ``aba`` as the plant.

This is the baseline (b) of the benchmark suite: the same discrete-time law as
``docs/controller.md`` (steps 1-9, forward-Euler filters, the damped
pseudo-inverse above ``singularity.cond_max``) and the same plant (RK4 of (1),
``substeps`` steps of ``Ts / substeps`` per period, torque held), written the way
a competent NumPy programmer would write a per-period loop:

* every array is allocated once, before the loop; the loop body writes into
  them with ``out=`` and in-place operators, so NumPy allocates nothing per
  period except what it forces (the array ``pinocchio.aba`` returns);
* vector constants (gains, ``Ts * g``, ``h / 2``) are precomputed arrays, so
  no Python float is converted per operation;
* the 2-vectors and the 2 x 2 matrix of the work space are Python floats
  (a 2 x 2 inverse by the adjugate, the condition number of ``J J^T`` from
  its closed-form eigenvalues) instead of ``np.linalg`` calls that cost
  microseconds for a 2 x 2;
* the planar kinematics is closed-form: absolute angles by a product with a
  lower-triangular matrix of ones, ``J`` by products with triangular matrices;
  ``N = I - J^+ J`` is never formed (``N v = v - J^T ((J J^T)^-1 (J v))``);
* the RK4 state (q, dq) is one stacked vector, halving the number of NumPy calls.

It is independent of nsctrl's generated code (it reads only the
:class:`nsctrl.spec.Scenario` numbers), and since it is the same discrete law
and the same plant, it reproduces ``nsctrl.simulate``'s trajectory to rounding:
``tests/test_bench_baseline.py`` checks q, dq and tau over 0.2 s of the paper
scenario, both controllers, to 1e-8 (relative to the signal's scale). The
only differences are the order of floating-point operations (Pinocchio's ABA
instead of nsctrl's Newton-Euler + LDL^T, algebraically rearranged filter
updates), which stay at ~1e-15 per step in this stable loop.
"""

from __future__ import annotations

import math
import time

import numpy as np

NO_LIMIT = 1e300


def pinocchio_arm(spec):
    """The planar arm of a :class:`nsctrl.spec.PlanarRobotSpec` as a ``pinocchio.Model``.

    Revolute-z joints, joint i+1 at (l_i, 0, 0) in the frame of link i, the centre of
    mass at (lc_i, 0, 0), inertia diag(I_i, I_i, I_i) about it (only the z entry acts in
    planar motion), a frame "tip" at (l_n, 0, 0) of the last link, gravity (0, -g0, 0).
    Returns ``(model, data)``.
    """
    import pinocchio as pin

    model, parent, place = pin.Model(), 0, pin.SE3.Identity()
    for i in range(spec.n):
        jid = model.addJoint(parent, pin.JointModelRZ(), place, f"joint{i + 1}")
        inertia = pin.Inertia(float(spec.masses[i]), np.array([spec.com[i], 0.0, 0.0]),
                              np.diag([spec.inertias[i]] * 3))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent, place = jid, pin.SE3(np.eye(3), np.array([spec.lengths[i], 0.0, 0.0]))
    model.addFrame(pin.Frame("tip", parent, place, pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, -spec.gravity, 0.0])
    return model, model.createData()


class BaselineDiverged(RuntimeError):
    """The baseline loop diverged or met the singularity stop."""


class BaselineLoop:
    """The closed loop of one scenario (its selected controller, ``pid`` or ``nso``).

    ``run()`` simulates the scenario's whole duration (or ``n_periods``) from q(0),
    dq(0) and returns the recorded t, q, dq, tau (every ``record_every``-th period and
    the last, as ``nsctrl.simulate``) and ``wall_time`` (the loop alone, as
    ``Result.wall_time``).
    """

    def __init__(self, scenario):
        import pinocchio as pin

        self.pin = pin
        self.sc = sc = scenario
        self.kind = sc.gains.kind
        if self.kind not in ("pid", "nso"):
            raise ValueError(f"controller kind {self.kind!r} is not a sampled null-space controller")
        self.n = n = sc.n
        self.model, self.data = pinocchio_arm(sc.robot)
        spec = sc.robot
        self.l = np.asarray(spec.lengths, float)
        self.T_low = np.tril(np.ones((n, n)))      # absolute angles th = T_low q
        self.U_up = np.triu(np.ones((n, n)))       # J[1] = U_up (l cos th)
        self.U_neg = -self.U_up                    # J[0] = -U_up (l sin th)
        q0 = np.asarray(sc.q0, float)
        self.q0, self.dq0 = q0, np.asarray(sc.dq0, float)
        if sc.dob.J_n is not None:
            self.J_n = np.asarray(sc.dob.J_n, float)
        else:
            M = pin.crba(self.model, self.data, q0)
            self.J_n = np.diag(np.triu(M) + np.triu(M, 1).T).copy()
        self.g0 = pin.computeGeneralizedGravity(self.model, self.data, q0).copy()
        self.quantum = (np.asarray(spec.quantum(), float) if sc.sensing.quantize else None)
        self.tau_max = (np.asarray(spec.tau_max(), float) if sc.actuation.torque_limit else None)

    # -- kinematics ------------------------------------------------------------------
    def _kin(self, q, th, c, s, J):
        """J (2 x n) of the planar arm into ``J``; returns x = f(q) as two floats."""
        np.dot(self.T_low, q, out=th)
        np.cos(th, out=c)
        c *= self.l
        np.sin(th, out=s)
        s *= self.l
        np.dot(self.U_neg, s, out=J[0])
        np.dot(self.U_up, c, out=J[1])
        return float(J[1, 0]), float(-J[0, 0])

    # -- the loop --------------------------------------------------------------------
    def initial_state(self):
        """The rest-consistent controller state (docs/controller.md) as separate arrays."""
        sc, n = self.sc, self.n
        th, c, s, J = np.empty(n), np.empty(n), np.empty(n), np.empty((2, n))
        self._kin(self.q0, th, c, s, J)
        w = self.q0.copy()
        eta_W = sc.work.g_W * (J @ self.dq0)
        xi_d = sc.dob.g_dis * self.J_n * self.dq0 + self.g0
        if self.kind == "pid":
            null = np.zeros(n)
        else:
            A = J @ J.T
            N0 = np.eye(n) - J.T @ np.linalg.inv(A) @ J
            null = sc.gains.g_N * (N0 @ self.dq0)
        return w, eta_W, xi_d, null

    def run(self, n_periods: int | None = None, dq_limit: float = 1e3) -> dict:
        """Simulate ``n_periods`` (default the scenario's) periods; see the class docstring.

        One function on purpose (longer than the project's 80 lines): the competent NumPy
        loop hoists every parameter and work array into locals and makes no Python call of
        its own per period; split into helpers, the baseline would pay call overhead that a
        careful user's loop does not (benchmarks/README.md, the baselines line by line)."""
        sc, n, pin = self.sc, self.n, self.pin
        N = sc.n_periods if n_periods is None else int(n_periods)
        every = sc.record_every
        R = N // every + 1 + (N % every != 0)
        rec_t, rec_q, rec_dq, rec_tau = np.zeros(R), np.zeros((R, n)), np.zeros((R, n)), np.zeros((R, n))

        # -- parameters, as floats (2-D work space) and arrays (joint space) ---------
        Ts = float(sc.Ts)
        w_ = sc.work
        xc0, xc1 = map(float, w_.x_cmd)
        vc0, vc1 = map(float, w_.xd_cmd)
        kpw0, kpw1 = map(float, w_.K_P)
        kdw0, kdw1 = map(float, w_.K_D)
        g_W, wso = float(w_.g_W), float(w_.observer)
        TgW = Ts * g_W
        g_dis = float(sc.dob.g_dis)
        J_n = self.J_n
        gJn = g_dis * J_n                                   # g_dis J_n
        Tgd = np.full(n, Ts * g_dis)
        pseudo = sc.sensing.velocity == "pseudo-diff"
        Tgv = np.full(n, Ts * sc.sensing.g_v)
        gv = np.full(n, float(sc.sensing.g_v))
        q_start = self.q0
        dq_fin = np.asarray(sc.null.q_cmd, float) - q_start
        T_blend = float(sc.null.blend_time)
        sing = sc.singularity
        cond_max, lam2_on = float(sing.cond_max), float(sing.damping) ** 2
        stop_on_sing = sing.action == "stop"
        G = sc.gains
        KP = np.asarray(G.K_P, float)
        KD = np.asarray(G.K_D, float)
        pid = self.kind == "pid"
        if pid:
            KI = np.asarray(G.K_I, float)
            Ts_v = np.full(n, Ts)
        else:
            g_N = float(G.g_N)
            gN_v = np.full(n, g_N)
            TgN = np.full(n, Ts * g_N)
        quantum, tau_max = self.quantum, self.tau_max
        if tau_max is not None:
            tau_min = -tau_max

        # -- state and work arrays (allocated once) ----------------------------------
        w, eta_W, xi_d, null = self.initial_state()
        e0, e1 = map(float, eta_W)
        y = np.concatenate([self.q0, self.dq0])            # plant state (q, dq)
        yq, yv = y[:n], y[n:]
        qm = np.empty(n) if quantum is not None else yq      # measured q
        dq_u = np.empty(n)
        th, cth, sth, J = np.empty(n), np.empty(n), np.empty(n), np.empty((2, n))
        xd, JJT = np.empty(2), np.empty((2, 2))
        v2 = np.empty(2)
        q_cmd, err, qw, qn, tmp, tmp2 = (np.empty(n) for _ in range(6))
        Jn_dq, tau, tdh = np.empty(n), np.empty(n), np.empty(n)
        h = Ts / sc.substeps
        h2, hf, h6 = np.full(2 * n, h / 2), np.full(2 * n, h), np.full(2 * n, h / 6)
        two = np.full(2 * n, 2.0)
        k1, k2, k3, k4, yt = (np.empty(2 * n) for _ in range(5))
        model, data, aba = self.model, self.data, pin.aba
        substeps = sc.substeps

        def split(v):
            return v[:n], v[n:]

        y_s, yt_s = split(y), split(yt)
        k1_s, k2_s, k3_s, k4_s = split(k1), split(k2), split(k3), split(k4)

        def deriv(ys, ks):  # ks = (dq, aba(q, dq, tau)) at ys = (q, dq)
            ks[0][:] = ys[1]
            ks[1][:] = aba(model, data, ys[0], ys[1], tau)

        t0 = time.perf_counter()
        for k in range(N + 1):
            t = k * Ts
            # sensors
            if quantum is not None:
                np.divide(yq, quantum, out=qm)
                np.rint(qm, out=qm)
                qm *= quantum
            # 1. velocity
            if pseudo:
                np.subtract(qm, w, out=tmp)
                np.multiply(gv, tmp, out=dq_u)
                tmp *= Tgv
                w += tmp
            else:
                dq_u[:] = yv
            # 2. kinematics
            x0, x1 = self._kin(qm, th, cth, sth, J)
            np.dot(J, dq_u, out=xd)
            xd0, xd1 = xd.tolist()
            # 3. joint command
            u = 1.0 if T_blend <= 0 else min(max(t / T_blend, 0.0), 1.0)
            sigma = 10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5
            np.multiply(dq_fin, sigma, out=q_cmd)
            q_cmd += q_start
            # 4. work-space PD (15), 5. work-space observer (12)
            r0 = kpw0 * (xc0 - x0) + kdw0 * (vc0 - xd0)
            r1 = kpw1 * (xc1 - x1) + kdw1 * (vc1 - xd1)
            ux0 = r0 + wso * (e0 - g_W * xd0)
            ux1 = r1 + wso * (e1 - g_W * xd1)
            e0 += TgW * (ux0 + g_W * xd0 - e0)
            e1 += TgW * (ux1 + g_W * xd1 - e1)
            # 6. resolution: J^T (J J^T + lambda^2 I)^-1 u_x
            np.dot(J, J.T, out=JJT)
            (a00, a01), (a10, a11) = JJT.tolist()
            tr, det = a00 + a11, a00 * a11 - a01 * a01
            disc = math.sqrt(max(tr * tr / 4 - det, 0.0))
            cond = (tr / 2 + disc) / max(tr / 2 - disc, 1e-300)
            if cond > cond_max:
                if stop_on_sing:
                    raise BaselineDiverged(f"cond(J J^T) = {cond:.3g} at t = {t:.4f} s")
                a00 += lam2_on
                a11 += lam2_on
            det = a00 * a11 - a01 * a10
            i00, i01, i10, i11 = a11 / det, -a01 / det, -a10 / det, a00 / det
            v2[0] = i00 * ux0 + i01 * ux1
            v2[1] = i10 * ux0 + i11 * ux1
            np.dot(v2, J, out=qw)                         # qdd_ref_work = J^T v
            # 7. null space
            np.subtract(q_cmd, qm, out=err)
            if pid:                                       # (31)
                np.multiply(KP, err, out=qn)
                np.multiply(KI, null, out=tmp)
                qn += tmp
                np.multiply(KD, dq_u, out=tmp)
                qn -= tmp
                err *= Ts_v
                null += err
            else:                                         # (32), N v = v - J^T Ainv J v
                p0 = i00 * xd0 + i01 * xd1
                p1 = i10 * xd0 + i11 * xd1
                v2[0], v2[1] = p0, p1
                np.dot(v2, J, out=tmp2)
                np.subtract(dq_u, tmp2, out=tmp2)         # N dq_u
                tmp2 *= gN_v                              # g_N N dq_u
                np.multiply(KP, err, out=qn)
                np.multiply(KD, dq_u, out=tmp)
                qn -= tmp
                qn += null
                qn -= tmp2                                # + qdd_dis_hat
                np.dot(J, qn, out=xd)
                c0, c1 = xd.tolist()
                v2[0] = i00 * c0 + i01 * c1
                v2[1] = i10 * c0 + i11 * c1
                np.dot(v2, J, out=tmp)
                np.subtract(qn, tmp, out=tmp)             # N qdd_ref_null
                tmp += tmp2
                tmp -= null
                tmp *= TgN
                null += tmp
            # 8. (14), 9. joint disturbance observer
            qw += qn
            np.multiply(gJn, dq_u, out=Jn_dq)             # g_dis J_n dq_u
            np.subtract(xi_d, Jn_dq, out=tdh)
            np.multiply(J_n, qw, out=tau)
            tau += tdh
            if tau_max is not None:
                np.clip(tau, tau_min, tau_max, out=tau)
            np.add(tau, Jn_dq, out=tmp)
            tmp -= xi_d
            tmp *= Tgd
            xi_d += tmp
            # record
            if k % every == 0 or k == N:
                r = k // every + (k % every != 0)
                rec_t[r] = t
                rec_q[r] = yq
                rec_dq[r] = yv
                rec_tau[r] = tau
                if not np.abs(yv).max() < dq_limit:
                    raise BaselineDiverged(f"diverged at t = {t:.4f} s")
            if k == N:
                break
            # plant: RK4 of (1) with tau held
            for _ in range(substeps):
                deriv(y_s, k1_s)
                np.multiply(k1, h2, out=yt)
                yt += y
                deriv(yt_s, k2_s)
                np.multiply(k2, h2, out=yt)
                yt += y
                deriv(yt_s, k3_s)
                np.multiply(k3, hf, out=yt)
                yt += y
                deriv(yt_s, k4_s)
                k2 += k3
                k2 *= two
                k1 += k2
                k1 += k4
                k1 *= h6
                y += k1
        wall = time.perf_counter() - t0
        return {"t": rec_t, "q": rec_q, "dq": rec_dq, "tau": rec_tau, "wall_time": wall,
                "n_periods": N}


def simulate(scenario, n_periods: int | None = None) -> dict:
    """Run the baseline closed loop of a scenario (see :class:`BaselineLoop`)."""
    return BaselineLoop(scenario).run(n_periods)
