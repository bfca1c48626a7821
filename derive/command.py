"""The moving command of the sampled controllers (docs/controller.md, "The command r").

The generated ``<kind>_<task>_step`` takes the command at the sampling instant as an
input vector ``r`` (not a parameter): the task position ``x_cmd`` with its velocity and
acceleration, for the pose task the orientation as a rotation vector ``phi_cmd`` about
an anchor rotation ``R_a`` (``R_cmd = Exp(phi_cmd) R_a``, base frame) with the rates of
``phi_cmd``, and the null-space joint command ``q_cmd`` with its velocity and
acceleration. A constant command is ``r`` with zero rates (``phi_cmd = 0``,
``R_a = R_cmd``), and the law then reduces to the chapter's step command exactly
(docs/interpretation.md section 7).
"""

from __future__ import annotations

import casadi as ca

from .sx import reciprocal

SERIES_BELOW = 1e-2  # |phi| (rad) below which Exp and J_l use their Taylor series


def r_layout(n: int, p: int, m: int) -> list[tuple[str, int]]:
    """Layout of the command r for n joints, p position and m task coordinates.

    ``phi_cmd`` follows ``x_cmd`` and the orientation rows of ``xd_cmd``/``xdd_cmd`` are
    the first and second time derivatives of ``phi_cmd`` (rad/s, rad/s^2), so that the
    position and the rotation vector of a pose command are contiguous in r.
    """
    rot = m > p
    return ([("x_cmd", p)] + ([("phi_cmd", 3)] if rot else []) + [("xd_cmd", m), ("xdd_cmd", m),
            ("q_cmd", n), ("qd_cmd", n), ("qdd_cmd", n)] + ([("R_a", 9)] if rot else []))


def skew(v):
    """[v]_x, the 3 x 3 cross-product matrix of an SX 3-vector."""
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def _coefficients(phi):
    """(sin th / th, (1 - cos th) / th^2, (th - sin th) / th^3) of th = |phi|, by their
    series in th^2 below SERIES_BELOW (no square root there, so derivatives stay finite)."""
    t2 = ca.dot(phi, phi)
    th = ca.sqrt(ca.fmax(t2, SERIES_BELOW**2 / 4))
    r = reciprocal(th)  # 1/th once, the rest products
    small = t2 < SERIES_BELOW**2
    a = ca.if_else(small, 1 - t2 * (1 / 6) * (1 - t2 * (1 / 20) * (1 - t2 * (1 / 42))),
                   ca.sin(th) * r)
    b = ca.if_else(small, (1 - t2 * (1 / 12) * (1 - t2 * (1 / 30) * (1 - t2 * (1 / 56)))) * 0.5,
                   (1 - ca.cos(th)) * (r * r))
    c = ca.if_else(small, (1 - t2 * (1 / 20) * (1 - t2 * (1 / 42) * (1 - t2 * (1 / 72)))) * (1 / 6),
                   (th - ca.sin(th)) * (r * r * r))
    return a, b, c


def so3_exp(phi):
    """Exp(phi) = I + (sin th/th) K + ((1 - cos th)/th^2) K^2, K = [phi]_x (Rodrigues)."""
    a, b, _ = _coefficients(phi)
    K = skew(phi)
    return ca.SX.eye(3) + a * K + b * ca.mtimes(K, K)


def left_jacobian(phi):
    """J_l(phi) = I + ((1 - cos th)/th^2) K + ((th - sin th)/th^3) K^2: the angular
    velocity (base frame) of Exp(phi(t)) R_a is J_l(phi) dphi/dt."""
    _, b, c = _coefficients(phi)
    K = skew(phi)
    return ca.SX.eye(3) + b * K + c * ca.mtimes(K, K)


def _rates(phi):
    """(beta, gamma) with d/dt b = beta (phi . dphi) and d/dt c = gamma (phi . dphi), b and
    c of :func:`_coefficients`: beta = 2 db/dth^2 = (a - 2 b) / th^2 and gamma = 2 dc/dth^2
    = (b - 3 c) / th^2 (1/rad^2), by their series in th^2 below SERIES_BELOW."""
    a, b, c = _coefficients(phi)
    t2 = ca.dot(phi, phi)
    r = reciprocal(ca.sqrt(ca.fmax(t2, SERIES_BELOW**2 / 4)))
    small = t2 < SERIES_BELOW**2
    beta = ca.if_else(small, -(1 / 12) + t2 * ((1 / 180) - t2 * (1 / 6720)), (a - 2 * b) * (r * r))
    gamma = ca.if_else(small, -(1 / 60) + t2 * ((1 / 1260) - t2 * (1 / 60480)),
                       (b - 3 * c) * (r * r))
    return beta, gamma


def task_command(Rv: dict, p: int, m: int):
    """(x_cmd, R_cmd or None, xd_cmd, xdd_cmd) of the task from the blocks of r.

    Position rows: as given. Orientation rows (pose): R_cmd = Exp(phi) R_a, the angular
    velocity w_cmd = J_l(phi) dphi and acceleration dw_cmd = J_l(phi) ddphi +
    (d/dt J_l(phi)) dphi, rad/s and rad/s^2 in the base frame. With J_l v = v + b phi x v
    + c phi x (phi x v) and dphi x dphi = 0, (d/dt J_l(phi)) dphi = db/dt u + dc/dt phi x u
    + c dphi x u, u = phi x dphi (:func:`_rates`): cross products, not a derivative of
    the 3 x 3 J_l.
    """
    if m == p:
        return Rv["x_cmd"], None, Rv["xd_cmd"], Rv["xdd_cmd"]
    phi, dphi, ddphi = Rv["phi_cmd"], Rv["xd_cmd"][p:], Rv["xdd_cmd"][p:]
    R_cmd = ca.mtimes(so3_exp(phi), ca.reshape(Rv["R_a"], 3, 3))  # R_a column-major
    _, b, c = _coefficients(phi)
    beta, gamma = _rates(phi)
    u, s = ca.cross(phi, dphi), ca.dot(phi, dphi)
    omega = dphi + b * u + c * ca.cross(phi, u)
    uu = ca.cross(phi, ddphi)
    domega = (ddphi + b * uu + c * ca.cross(phi, uu)
              + (s * beta) * u + (s * gamma) * ca.cross(phi, u) + c * ca.cross(dphi, u))
    return (Rv["x_cmd"], R_cmd, ca.vertcat(Rv["xd_cmd"][:p], omega),
            ca.vertcat(Rv["xdd_cmd"][:p], domega))


def null_command(Rv: dict, C: dict, t):
    """(q_cmd, qd_cmd, qdd_cmd) of the null-space controller.

    ``null_ref = 0``: the chapter's quintic blend from q_start to q_final over T_blend,
    ``u = clip(t / T_blend, 0, 1)``, ``q_cmd = q_start + (q_final - q_start)(10u^3 - 15u^4
    + 6u^5)``, with the feedforward of r (zero for the blend, as in the chapter).
    ``null_ref = 1``: q_cmd from r (a trajectory or an online target).
    """
    u = ca.if_else(C["T_blend"] > 0, t / ca.fmax(C["T_blend"], 1e-300), 1)
    u = ca.fmin(ca.fmax(u, 0), 1)
    sigma = 10 * u**3 - 15 * u**4 + 6 * u**5
    blend = C["q_start"] + (C["q_final"] - C["q_start"]) * sigma
    q_cmd = ca.if_else(C["null_ref"] > 0.5, Rv["q_cmd"], blend)
    return q_cmd, Rv["qd_cmd"], Rv["qdd_cmd"]
