"""The reach check of limit avoidance: can the task be done with every joint outside its
margin? (docs/interpretation.md section 7)

Before a run with ``[null] limit_margin`` the command is sought inside the *shrunk box*
``q_lower + delta <= q <= q_upper - delta`` by a box-projected damped Gauss-Newton
search from q(0) and from seeded random starts. If no configuration of that box reaches
the command within the tolerances, the limit term and the task will fight: the run is
still made (the task has priority: the term acts in the null space only), but it is
reported before it starts, and the metrics then say which joint went inside its margin,
how near and for how long (:mod:`nsctrl.null.inside`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .potential import spec_position_limits

#: A command counts as reached from the shrunk box within these (m, rad).
POSITION_TOL, ORIENTATION_TOL = 1e-3, 1e-2
#: Largest joint step of one Gauss-Newton iteration, rad.
MAX_STEP = 0.2


@dataclass(frozen=True)
class ReachReport:
    """Outcome of the reach check.

    Attributes
    ----------
    reachable : bool
        Some configuration of the shrunk box reaches the command within POSITION_TOL
        (m) and ORIENTATION_TOL (rad).
    q_best : ndarray, rad
        The best configuration found in the box.
    position_error : float, m
    orientation_error : float or None, rad (pose task)
    bound_joints : tuple of int
        0-based joints that sit on the shrunk box's boundary at q_best (where the
        search wanted to go further into the margin).
    detail : str
        One line for the user.
    """

    reachable: bool
    q_best: np.ndarray
    position_error: float
    orientation_error: float | None
    bound_joints: tuple
    detail: str


def _rotation_vector(Re: np.ndarray) -> np.ndarray:
    """log(Re) as a rotation vector (accurate away from pi; enough to measure an error)."""
    c = np.clip((np.trace(Re) - 1) / 2, -1.0, 1.0)
    v = np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]]) / 2
    s = np.linalg.norm(v)
    th = np.arctan2(s, c)
    return v * (th / s if s > 1e-12 else 1.0)


def _task_error(robot, q, x_cmd, R_cmd) -> np.ndarray:
    e = np.asarray(x_cmd, float) - robot.fk(q)
    if R_cmd is None:
        return e
    return np.concatenate([e, _rotation_vector(R_cmd @ robot.pose(q)[:3, :3].T)])


def _search(robot, q, lo, hi, x_cmd, R_cmd, task, iters: int) -> np.ndarray:
    """Box-projected damped Gauss-Newton on the task error from q."""
    lam = 1e-4
    e = _task_error(robot, q, x_cmd, R_cmd)
    for _ in range(iters):
        J = robot.task_jacobian(q, task)
        free = ~(((q <= lo) & (J.T @ e < 0)) | ((q >= hi) & (J.T @ e > 0)))  # not pushing on a bound
        Jf = J * free
        step = Jf.T @ np.linalg.solve(Jf @ Jf.T + lam * np.eye(len(e)), e)
        step *= min(1.0, MAX_STEP / max(np.abs(step).max(), 1e-300))
        q_new = np.clip(q + step, lo, hi)
        e_new = _task_error(robot, q_new, x_cmd, R_cmd)
        if e_new @ e_new < e @ e:  # accept, trust more
            q, e, lam = q_new, e_new, max(lam / 3, 1e-9)
        else:  # reject, damp more
            lam *= 4
    return q


def reach_check(scenario, robot, starts: int = 12, iters: int = 100, seed: int = 0) -> ReachReport | None:
    """Search the shrunk box for the scenario's command (None without ``limit_margin``).

    Parameters
    ----------
    scenario : Scenario
    robot : Robot
        Its fk, pose and task Jacobian.
    starts : int
        Seeded random starts in the shrunk box besides q(0) clipped into it.
    iters : int
        Gauss-Newton iterations per start.
    seed : int
    """
    margin = scenario.null.limit_margin
    if margin is None:
        return None
    lower, upper = spec_position_limits(scenario.robot)
    lo, hi = lower + np.asarray(margin), upper - np.asarray(margin)
    w = scenario.work
    R_cmd = np.array(w.R_cmd()) if w.rpy is not None else None
    rng = np.random.default_rng(seed)
    box_lo, box_hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    q_starts = [np.clip(np.asarray(scenario.q0, float), lo, hi)]
    q_starts += list(rng.uniform(box_lo, box_hi, size=(starts, scenario.n)))
    best, best_err = None, np.inf
    for q in q_starts:
        q = _search(robot, q, lo, hi, w.x_cmd, R_cmd, w.task, iters)
        e = _task_error(robot, q, w.x_cmd, R_cmd)
        err = max(np.linalg.norm(e[:3]) / POSITION_TOL,
                  np.linalg.norm(e[3:]) / ORIENTATION_TOL if len(e) > 3 else 0.0)
        if err < best_err:
            best, best_err = q, err
        if err <= 1.0:
            break
    e = _task_error(robot, best, w.x_cmd, R_cmd)
    pos = float(np.linalg.norm(e[:len(w.x_cmd)]))
    ori = float(np.linalg.norm(e[3:])) if R_cmd is not None else None
    on_bound = tuple(int(j) for j in np.flatnonzero(np.isclose(best, lo, atol=1e-9) |
                                                    np.isclose(best, hi, atol=1e-9)))
    ok = bool(best_err <= 1.0)
    names = robot.joint_names
    if ok:
        detail = "the command is reachable with every joint outside its limit margin"
    else:
        where = ", ".join(names[j] for j in on_bound) or "none found"
        detail = (f"the command is reachable only with a joint inside its limit margin: the best "
                  f"configuration with every joint outside misses it by {pos * 1e3:.3g} mm"
                  + (f" and {ori * 1e3:.3g} mrad" if ori is not None else "")
                  + f" (joints held at their margin: {where}); limit avoidance and the task "
                  "will conflict, the metrics say which joint, how near and how long")
    return ReachReport(ok, best, pos, ori, on_bound, detail)
