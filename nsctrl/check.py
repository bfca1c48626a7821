"""``python -m nsctrl.check``: check a scenario's PID gains against Assumptions 1-4.

    python -m nsctrl.check [SCENARIO] [--json] [--controller NAME]
                           [--region run|box] [--samples N] [--seed S] [--plot FILE]

SCENARIO is a shipped name or a TOML file (default ``paper``, the chapter's PID
gains). Prints a table (assumption, holds?, margin, worst configuration, a
one-line explanation), the alpha intervals of (25)-(26) for the torque-level loop
(23) and for the acceleration-level controller (31), the joint DOB's sampling
margin, and whether Assumptions 1-4, hence Proposition 1, cover the gains.
``--json`` prints the same as one JSON object (keys ``assumptions``,
``alpha_interval``, ``dob``, ...; non-finite numbers as null).

The region of configurations (see nsctrl.analysis): ``run`` (default) simulates the
scenario's PID controller (or, without one, its selected controller) and takes the
configurations it visits, q(0) first; ``box`` samples the joint space [-pi, pi]^n
uniformly (``--samples``, ``--seed``). Exit codes: 0 whatever the verdict, 2 bad
input or build fault, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import asdict

import numpy as np

from . import analysis as an
from .build import BuildError
from .spec import ConfigError, Scenario, load_scenario
from .model import Robot
from .null.stability import limit_conditions
from .simulation import SimulationError, simulate
from .torque_pid import simulate_torque_pid

PROG = "python -m nsctrl.check"


def run_region(scenario: Scenario, robot: Robot, name: str) -> tuple[np.ndarray, str]:
    """The configurations visited by the run of controller ``name``, and a label."""
    sc = scenario.with_controller(name)
    try:
        if sc.gains.kind == "torque-pid":
            result = simulate_torque_pid(sc, plant=robot)
        else:
            result = simulate(sc, plant=robot, progress=False)
        how = f"the simulated {name!r} run ({sc.duration:g} s)"
    except SimulationError as exc:
        if exc.result is None:
            return np.atleast_2d(np.asarray(sc.q0, float)), f"q(0) only: the {name!r} run diverged ({exc})"
        result = exc.result
        how = f"the {name!r} run up to its divergence ({exc})"
    region = an.region_from_result(result)
    thinned = f" (every {len(result.q) // len(region)}th of {len(result.q)})" if len(region) < len(result.q) else ""
    return region, f"{len(region)} configurations{thinned} visited by {how}, q(0) first"


def short(number, unit: str = "") -> str:
    """A number in 4 significant digits (``-`` for None)."""
    if number is None:
        return "-"
    return f"{number:.4g}{unit}"


def configuration(q) -> str:
    return "-" if q is None else "(" + ", ".join(f"{v:.3f}" for v in q) + ")"


def explanation(key: str, a, interval: an.AlphaInterval, regions: int) -> str:
    """A one-line explanation of an assumption's verdict for the table."""
    if key == "1":
        joints = ", ".join(str(j + 1) for j in a.joints) or "none"
        return "K_P, K_I, K_D > 0 on every joint" if a.holds else \
            f"semidefinite: positive definite only on joints {joints}"
    if key == "2":
        text = f"(24) fails at {a.failures} of {regions} configurations" if a.failures else "(24) holds on the region"
        if a.fail_radius > 0:
            return f"{text}, and near q_cmd (|e| < {a.fail_radius:.3g} rad along g(q_cmd))"
        return text + ("" if a.failures else ", g(q_cmd) = 0")
    if a.alpha is None:
        return a.detail
    if key == "3":
        return f"alpha = {a.alpha:.4g} {'>=' if a.holds else '<'} 8 K_I/(7 K_P) = {interval.lo:.4g}"
    return (f"alpha = {a.alpha:.4g} {'<=' if a.holds else '>'} 3/4 K_D/lambda_max(R) = "
            f"{interval.hi_torque:.4g}")


def _yes(holds) -> str:
    return "n/a" if holds is None else ("yes" if holds else "no")


def _finite(x):
    """JSON-safe: non-finite floats become None, arrays lists."""
    if isinstance(x, np.ndarray):
        return [_finite(v) for v in x.tolist()]
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def proposition1(result: an.Analysis) -> bool | None:
    """Whether Assumptions 1-4 all hold (None when they do not apply)."""
    if result.assumptions is None:
        return None
    return all(a.holds for a in result.assumptions.values())


def report(result: an.Analysis) -> dict:
    """The check as a JSON-ready dict."""
    A = result.assumptions
    if A is None:
        assumptions = {k: {"holds": None, "margin": None, "worst_q": None, "detail": result.note}
                       for k in "1234"}
        interval = {"torque": None, "acceleration": None}
    else:
        assumptions = {k: {"holds": a.holds, "margin": a.margin, "worst_q": a.worst_q, "detail": a.detail}
                       for k, a in A.items()}
        interval = {"torque": result.alpha.torque, "acceleration": result.alpha.acceleration}
    d = result.dob
    out = {
        "scenario": result.scenario, "controller": result.controller, "kind": result.kind,
        "gravity": result.gravity, "note": result.note,
        "region": {"label": result.region_label, "configurations": len(result.region)},
        "assumptions": assumptions, "alpha_interval": interval,
        "alpha": None if A is None else A["3"].alpha,
        "gravity_difference": None if A is None else {
            "k_g": A["2"].k_g, "K_P_needed": A["2"].K_P_needed, "holds": A["2"].difference_holds},
        "radius30": result.radius30,
        "dob": {"margin": d.margin, "stable": d.stable, "worst_q": d.worst_q,
                "max_stable_g_dis": d.max_stable_g_dis, "g_dis": d.g_dis, "Ts": d.Ts, "limit": an.DOB_LIMIT,
                "max_stable_g_dis_loop": result.dob_loop_limit},
        "proposition1": proposition1(result),
    }
    return _finite(out)


def format_report(result: an.Analysis) -> str:
    """The readable table and notes."""
    title = f"scenario {result.scenario!r}, g0 = {result.gravity:g} m/s^2"
    if result.controller:
        title += f": gains of controller {result.controller!r} ({result.kind})"
    lines = [title, f"region: {result.region_label}", f"note: {result.note}", ""]
    if result.assumptions is not None:
        rows = [("assumption", "holds?", "margin", "worst configuration q (rad)", "explanation")]
        rows += [(k, _yes(a.holds), short(a.margin), configuration(a.worst_q),
                  explanation(k, a, result.alpha, len(result.region)))
                 for k, a in result.assumptions.items()]
        widths = [max(len(r[c]) for r in rows) for c in range(4)]
        lines += ["  ".join(c.ljust(w) for c, w in zip(r[:4], widths)) + "  " + r[4] for r in rows]
        lines += ["", "details:"] + [f"  {k}: {a.detail}" for k, a in result.assumptions.items()]
        iv = result.alpha

        def fmt(pair):
            return f"[{pair[0]:.4g}, {pair[1]:.4g}] 1/s" if pair else "empty"
        lines += ["", "alpha intervals (Assumptions 3 and 4):",
                  f"  torque-level loop (23), robot R(q):        {fmt(iv.torque)}",
                  f"  acceleration-level (31), J_vn = I for R:   {fmt(iv.acceleration)}"]
        if result.radius30 is not None:
            lines += [f"(29) -> (30) drops alpha e^T(-Rdot/2 + S) dq: the velocity slack of (26) covers it at "
                      f"every velocity wherever |q_cmd - q| <= {result.radius30:.4g} rad (alpha = "
                      f"{result.assumptions['3'].alpha:.4g}, bound over the region; gravity's alpha e^T g aside)"]
    d = result.dob
    lines += ["", f"joint DOB sampling margin (docs/interpretation.md section 3.5): max over the region of Ts g_dis rho(J_n R^-1)"
                  f" = {d.margin:.4g} {'<' if d.stable else '>='} {an.DOB_LIMIT:g}: "
                  f"{'stable' if d.stable else 'UNSTABLE'}",
              f"  worst q = {configuration(d.worst_q)}; g_dis = {d.g_dis:g} rad/s at Ts = {d.Ts:g} s; "
              f"stable for g_dis < {d.max_stable_g_dis:.4g} rad/s"]
    if result.dob_loop_limit is not None:
        whole = ("  the whole sampled loop (the selected controller, arm at rest at the worst q, "
                 "linearised) ")
        lines += [whole + (f"is stable for g_dis < {result.dob_loop_limit:.4g} rad/s: the "
                           "controllers' velocity feedback lowers the limit"
                           if result.dob_loop_limit > d.g_dis else
                           f"is UNSTABLE at g_dis = {d.g_dis:g} rad/s")]
    if result.kind == "torque-pid":
        lines += ["  (the DOB is not part of the torque-level loop (23): this is the scenario's [dob] at its Ts)"]
    verdict = proposition1(result)
    if verdict is not None:
        failed = [k for k, a in result.assumptions.items() if not a.holds]
        lines += ["", "Assumptions 1-4 " + ("all hold: Proposition 1 applies" if verdict else
                  f"do not all hold (fail: {', '.join(failed)}): Proposition 1 does not cover these gains")]
    return "\n".join(lines)


def figure(result: an.Analysis, path: str) -> None:
    from . import plots
    from .io import save_figure

    save_figure(plots.figure_alpha_feasibility(result), path)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # reported by main as one line, exit 2
        raise ValueError(message)


def main(argv=None) -> int:
    ap = _Parser(prog=PROG, description="Check PID gains against Assumptions 1-4 of the chapter.")
    ap.add_argument("scenario", nargs="?", default="paper", help="shipped name or TOML file (paper)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--controller", help="check this controller of the scenario (default: its PID)")
    ap.add_argument("--region", choices=("run", "box"), default="run",
                    help="configurations of the scenario's run (default) or a sampled joint-space box")
    ap.add_argument("--samples", type=int, default=2000, help="box samples (2000)")
    ap.add_argument("--seed", type=int, default=0, help="box seed (0)")
    ap.add_argument("--plot", metavar="FILE", help="write the alpha feasibility figure (.png/.pdf)")
    try:
        args = ap.parse_args(argv)
        scenario = load_scenario(args.scenario, controller=args.controller)
        robot = Robot(scenario.robot, scenario.plant)  # the DOB margin: R + armature
        checked = args.controller or an.pid_controller(scenario)
        if args.region == "box":
            region = an.region_box(robot, samples=args.samples, seed=args.seed)
            label = f"{len(region)} configurations sampled uniformly in [-pi, pi]^{robot.n} (seed {args.seed})"
        else:
            region, label = run_region(scenario, robot, checked or scenario.controller)
        result = an.analyse_scenario(scenario, region, label, robot, checked)
        limits = None if result.controller is None else limit_conditions(
            scenario, robot, dict(scenario.controllers)[result.controller], region)
        if args.json:
            print(json.dumps({**report(result), **({"limit_avoidance": _finite(
                {k: v for k, v in asdict(limits).items() if k != "lines"})} if limits else {})}, indent=2))
        else:
            print(format_report(result) + ("\n\n" + "\n".join(limits.lines) if limits else ""))
        if args.plot:
            figure(result, args.plot)
        return 0
    except (ConfigError, ValueError) as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except BuildError as exc:
        print(f"{PROG}: build error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (e.g. piped into head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
