"""The blocks of docs/results.md about moving commands (``paper-circle``, ``panda-circle``)
and joint limits kept in the null space (``panda-limits``), from fresh runs.

Tracking metrics are nsctrl.trajectory.tracking's over the path's time span; the limit
table's entries are nsctrl.metrics' (closest approach, time inside the margin) and the
largest |x - x_cmd| from t = 1.5 s on, with avoidance (the shipped file) and without it
(the file without its ``limit_`` keys).
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from functools import cache
from importlib.resources import files

import numpy as np

import nsctrl
from nsctrl.metrics import compute_metrics
from nsctrl.spec import scenario_from_dict
from nsctrl.trajectory.tracking import tracking_metrics

from .tables import KINDS, joint_names, runs, sci, sig, table


@cache
def run(name: str, kind: str, variant: str = "shipped"):
    """(Result, metrics) of a shipped scenario with controller ``kind``; ``variant``:
    ``"shipped"``, ``"no-limits"`` (without its ``limit_`` keys) or ``"no-null"`` (the
    null-space controller's gains K_P, K_I, K_D zero)."""
    if variant == "no-limits":
        d = tomllib.loads((files("nsctrl") / "scenarios" / f"{name}.toml").read_text())
        d["null"] = {k: v for k, v in d["null"].items() if not k.startswith("limit_")}
        sc = scenario_from_dict(d, f"{name}.toml", controller=kind)
    else:
        sc = nsctrl.load_scenario(name, controller=kind)
    if variant == "no-null":
        def zero(g):
            return replace(g, **{k: (0.0,) * sc.n for k in ("K_P", "K_I", "K_D") if hasattr(g, k)})
        sc = replace(sc, controllers=tuple((k, zero(g)) for k, g in sc.controllers))
    r = nsctrl.simulate(sc, progress=False)
    return r, compute_metrics(r)


def _tracking(name: str, kind: str, variant: str = "shipped") -> dict:
    r, _ = run(name, kind, variant)
    return tracking_metrics(r, nsctrl.Robot(r.scenario.robot))


def _joint_label(r, joint: str) -> str:
    """``joint 3`` (1-based) for a joint of the run's robot."""
    return f"joint {joint_names(r).index(joint) + 1}"


def tracking_table() -> str:
    """results.md: the shipped circles' tracking metrics, both controllers."""
    rows = []
    for name in ("paper-circle", "panda-circle"):
        for kind in KINDS:
            m, r = _tracking(name, kind), run(name, kind)[0]
            orient = (f"{sig(1e3 * m['rms_orientation_error_rad'])} mrad "
                      f"({sig(1e3 * m['peak_orientation_error_rad'])})" if "rms_orientation_error_rad" in m else "-")
            joints = ", ".join(f"{_joint_label(r, j)} {sig(v['rms_rad'], 2)} rad ({sig(v['peak_rad'], 3)})"
                               for j, v in m["null_joints"].items())
            rows.append([f"`{name}` / {kind}", f"{sig(1e3 * m['rms_position_error_m'])} mm",
                         f"{sig(1e3 * m['peak_position_error_m'])} mm", f"{sig(1e3 * m['lag_s'])} ms",
                         orient, joints])
    return table(["scenario / controller", "position RMS", "position peak", "lag", "orientation RMS (peak)",
                  "commanded joints, RMS (peak)"], rows)


def tracking_without_null() -> str:
    """results.md, inline: paper-circle/nso with the null-space gains zero."""
    m = _tracking("paper-circle", "nso", "no-null")
    return (f"{sig(1e6 * m['rms_position_error_m'], 2)} um RMS, {sig(1e6 * m['peak_position_error_m'], 2)} um "
            f"peak, lag {sig(1e6 * abs(m['lag_s']), 2)} us")


def _error_after(r, t0: float) -> float:
    """The largest |x - x_cmd| (m) from t0 on."""
    keep = r.t >= t0
    return float(np.linalg.norm((r.x - r.x_cmd)[keep], axis=1).max())


def _limit_column(r, m: dict, variant: str) -> list[str]:
    closest = m["closest_limit_joint"]
    margin = m["closest_limit_margin_rad"]
    crossed = " (crossed)" if m["left_limits"] else ""
    inside = {j: t for j, t in m.get("time_inside_margin_s", {}).items() if t > 0}
    labels = [_joint_label(r, j).removeprefix("joint ") for j in inside]
    times = ", ".join(sig(t, 2) for t in inside.values())
    inside_text = "" if variant == "no-limits" or not inside else (
        f"joint {labels[0]}: {times} s" if len(labels) == 1 else f"joints {', '.join(labels)}: {times} s")
    return [f"{_joint_label(r, closest)}, {sig(margin, 2)} rad{crossed}", inside_text,
            f"{sig(1e3 * _error_after(r, 1.5), 2)} mm", f"{sci(m['final_work_error_m'])} m"]


def limits_table() -> str:
    """results.md: panda-limits with and without avoidance, both controllers."""
    columns, header = [], ["(6 s of `panda-limits`, nsctrl's plant)"]
    for kind, label in zip(KINDS, ("PID", "observer")):
        for variant, words in (("no-limits", "without"), ("shipped", "with")):
            r, m = run("panda-limits", kind, variant)
            columns.append(_limit_column(r, m, variant))
            header.append(f"{label}, {words}")
    margin = sig(run("panda-limits", "pid")[0].scenario.null.limit_margin[0], 1)
    labels = ["closest approach to a limit", f"time inside the {margin} rad margin",
              "largest position error from t = 1.5 s", "final position error"]
    return table(header, [[label, *(c[i] for c in columns)] for i, label in enumerate(labels)])


def _ki(sc, value: float):
    """The scenario with the PID's K_I set to ``value`` where it is non-zero."""
    def change(k, g):
        return replace(g, K_I=tuple(value if x > 0 else 0.0 for x in g.K_I)) if k == "pid" else g
    return replace(sc, controllers=tuple((k, change(k, g)) for k, g in sc.controllers))


@cache
def _long(kind: str, duration: float, K_I: float | None = None):
    sc = nsctrl.load_scenario("panda-position", controller=kind)
    sc = replace(sc if K_I is None else _ki(sc, K_I), duration=duration)
    r = nsctrl.simulate(sc, progress=False)
    return r, compute_metrics(r)


def _null_error(r) -> np.ndarray:
    """|q_j - q_cmd_j| over the commanded null-space joints (rad), per sample."""
    j = list(r.tracked)
    return np.linalg.norm(r.q[:, j] - r.q_cmd[:, j], axis=1)


def selfmotion() -> str:
    """results.md, inline: the task errors of the Panda scenarios during the self-motion (m)."""
    def err(name, kind, t0, orientation=False):
        r = runs(name)[kind][0]
        e = r.e_x[r.t >= t0]
        part = e[:, 3:6] if orientation else e[:, :3]
        return float(np.linalg.norm(part, axis=1).max())

    return (f"the position error stays below {sig(1e3 * err('panda-pose', 'pid', 1.0), 2)} mm (PID) and "
            f"{sig(1e3 * err('panda-pose', 'nso', 1.0), 2)} mm (observer) in `panda-pose`, the orientation "
            f"error below {sig(1e3 * err('panda-pose', 'pid', 1.0, True), 2)} and "
            f"{sig(1e3 * err('panda-pose', 'nso', 1.0, True), 2)} mrad; in `panda-position` below "
            f"{sig(1e3 * err('panda-position', 'pid', 1.0), 2)} and {sig(1e3 * err('panda-position', 'nso', 1.0), 2)} mm, "
            f"from 5 s on below {sig(1e3 * err('panda-position', 'pid', 5.0), 2)} and "
            f"{sig(1e3 * err('panda-position', 'nso', 5.0), 2)} mm")


def saturation() -> str:
    """results.md, inline: how long the step command of panda-pose holds a joint at its limit."""
    r = runs("panda-pose")["pid"][0]
    effort = np.asarray(nsctrl.Robot(r.scenario.robot).limits.effort)
    at = np.abs(r.tau) >= effort * (1 - 1e-9)
    joints = sorted({int(j) for j in np.nonzero(at.any(axis=0))[0]})
    samples = int(at.any(axis=1).sum())
    dt = float(r.t[1] - r.t[0])
    names = ", ".join(f"joint {j + 1} at its {sig(effort[j], 3)} N m" for j in joints)
    return f"saturates {names} in {samples} recorded sample{'s' if samples != 1 else ''} ({sig(1e3 * samples * dt, 2)} ms)"


def slow_mode() -> str:
    """results.md, inline: panda-position's slow null-space mode: the conditioning of
    joints 2, 4, 6 at the equilibrium, the observer's convergence along it and the PID with
    K_I = 400 (60 s runs)."""
    r60, _ = _long("nso", 60.0)
    robot = nsctrl.Robot(r60.scenario.robot)
    sv = np.linalg.svd(robot.J(r60.q[-1])[:3][:, [1, 3, 5]], compute_uv=False)
    e = _null_error(r60)
    e30, e60 = float(e[np.searchsorted(r60.t, 30.0)]), float(e[-1])
    tau = 30.0 / np.log(e30 / e60)
    r400, m400 = _long("pid", 60.0, K_I=400.0)
    late = r400.t >= 20.0
    swing = np.ptp(r400.q[late], axis=0)
    j = int(np.argmax(swing))
    return (f"the smallest singular value of the position Jacobian's columns 2, 4, 6 is "
            f"{sig(sv[-1], 2)} m/rad there, against {sig(sv[0], 2)} its largest), so the commands of "
            f"joints 1, 3, 5, 7 hold one direction of the self-motion only weakly. The observer converges "
            f"along it with a time constant of about {sig(tau, 2)} s (null-space error {sci(e30)} rad at "
            f"30 s, {sci(e60)} rad at 60 s). With the integral gain of `panda-pose` (K_I = 400) the PID's "
            f"integral drives this mode into a sustained oscillation (still at 60 s: joint {j + 1} "
            f"swinging over {sig(swing[j], 2)} rad from 20 s on, joint "
            f"{m400['closest_limit_joint'].removeprefix('panda_joint')} coming to "
            f"{sig(m400['closest_limit_margin_rad'], 2)} rad from its limit")
