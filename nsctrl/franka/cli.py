"""``python -m nsctrl.franka``: a robot scenario on a Franka in its 1 kHz torque loop.

    python -m nsctrl.franka SCENARIO --host HOST [--controller pid|nso] [--out DIR]
                            [--realtime enforce|ignore] [--no-preflight] [--no-plots]

Connects (pylibfranka), checks (robot Idle, Ts = 1 ms, its model against the scenario's
robot at the measured q, the targets within reach), simulates the exact run first (the
pre-flight; ``--no-preflight`` skips it and is UNSAFE on a real arm), then runs the
controller in the torque loop until the scenario's duration ends or Ctrl-C / SIGTERM.
docs/franka.md explains each step. Exit codes: 0 done; 1 a fault (reflex, network, the
server gone) or a guard ended the motion; 2 a check refused (nothing moved), bad input,
pylibfranka missing; 130 Ctrl-C, 143 SIGTERM (the motion finished cleanly). On every path
the data recorded so far is written in full to DIR (default results/<scenario>).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from ..workers import HeldSignals

PROG = "python -m nsctrl.franka"


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="robot scenario: shipped name (fr3-pose, fr3-null-sweep) or TOML")
    ap.add_argument("--host", required=True, help="the robot's (FCI's) address")
    ap.add_argument("--controller", help="pid or nso (default: the scenario's)")
    ap.add_argument("--out", help="output directory (results/<scenario>)")
    ap.add_argument("--realtime", choices=("enforce", "ignore"), default="enforce",
                    help="libfranka's real-time requirement (default enforce, as libfranka; "
                         "a simulator such as franka-sim needs ignore)")
    ap.add_argument("--no-preflight", action="store_true",
                    help="skip the pre-flight simulation (UNSAFE on a real arm)")
    ap.add_argument("--no-plots", action="store_true", help="skip the figures")
    return ap


class _Interrupt(BaseException):
    """SIGINT or SIGTERM outside the motion: before it (nothing moved) or after it (raised
    once the outputs are written in full); ``cycles`` the cycles recorded (0 before)."""

    def __init__(self, signum: int, cycles: int = 0):
        super().__init__(signum)
        self.signum, self.cycles = signum, cycles


def _interrupt(signum, frame):
    raise _Interrupt(signum)


class _Signals:
    """Ctrl-C / SIGTERM during the motion: finish it at the next cycle (motion_finished)."""

    def __init__(self, stop):
        self.stop = stop

    def __enter__(self):
        self.old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame):
        self.stop.requested, self.stop.signal = True, signum

    def __exit__(self, *exc):
        for s, h in self.old.items():
            signal.signal(s, h)


def prepare(args):
    """Everything before the motion: returns the context of the run (CheckError, ConfigError,
    Refused on a failure)."""
    from ..model import Robot
    from . import checks, commands, loop, preflight, robot
    from .table import load

    scenario, spec = load(args.scenario, controller=args.controller)
    robot.pylibfranka()
    arm = robot.connect(args.host, args.realtime)  # first: a refused host costs no compilation
    state = arm.read_once()
    checks.require_idle(state)
    model = Robot(scenario.robot)
    ctrl_model = model.with_gravity(0.0)  # the Franka adds g(q): the law's torque excludes it
    diffs = checks.compare_model(arm, state, model, spec, scenario.robot.source)
    tg = commands.targets(scenario, spec, ctrl_model, state.q)
    run = commands.check_targets(scenario, spec, ctrl_model, tg)
    C = commands.parameter_table(run, spec, ctrl_model, tg)
    Rt = commands.command_table(run, spec, ctrl_model, tg)
    law = loop.make_law(ctrl_model, run.law, C, Rt, tg.q0, run.Ts)
    ctx = dict(scenario=scenario, spec=spec, model=ctrl_model, run=run, C=C, law=law,
               targets=tg, args=args,
               info={"model_check": diffs, "targets": tg, "host": args.host})
    del arm  # disconnected while the pre-flight runs: no states queue up meanwhile
    if not args.no_preflight:
        plant = preflight.robot_plant(scenario)
        ctx["prediction"] = preflight.preflight(run, spec, ctrl_model, plant, law, tg.q0,
                                                state.dq)
    return ctx


def still(ctx, tolerance: float = 1e-3) -> None:
    """Connect again (``ctx["arm"]``) and check the arm is where the checks and the pre-flight
    started it; CheckError otherwise."""
    import numpy as np

    from . import checks, robot
    from .robot import CheckError

    args = ctx["args"]
    ctx["arm"] = robot.connect(args.host, args.realtime)
    state = ctx["arm"].read_once()
    checks.require_idle(state)
    q = np.asarray(state.q, float)
    moved = np.abs(q - ctx["targets"].q0)
    if moved.max() > tolerance:
        j = int(np.argmax(moved))
        raise CheckError(f"the arm moved since the checks (joint {j + 1} by {moved[j]:.4f} rad)")


def move(ctx, out: Path, plots: bool) -> tuple[int, str]:
    """The motion: the torque loop on the robot; outputs written on every path.

    SIGINT / SIGTERM during the loop finish the motion (:class:`_Signals`); outside it they
    are held (:class:`~nsctrl.workers.HeldSignals`) until every output is written, then
    raised as :class:`_Interrupt`; one held before the loop keeps it from starting."""
    from . import loop, outputs, preflight, robot

    run, spec, model, law = ctx["run"], ctx["spec"], ctx["model"], ctx["law"]
    held = HeldSignals()
    held.hold()
    rec = preflight.recorder_for(run, model, law.C.shape[0])
    stop = loop.Stop()
    code, line, outcome = 1, "", None
    t0 = time.monotonic()
    try:
        with _Signals(stop), loop.realtime_priority() as rt, \
                loop.core_awake(law.lib, spec.keep_core_awake) as awake:
            ctx["info"]["sched_fifo"], ctx["info"]["core_awake"] = rt, awake
            if held.caught:  # interrupted before the motion: it does not start
                outcome = loop.Outcome("stopped", 0)
            else:
                control = ctx["arm"].start_torque_control()
                outcome = loop.run(robot.RobotIO(control), law,
                                   preflight.limiter_for(run, spec, model),
                                   preflight.guards_for(spec, model), rec, stop)
    except Exception as exc:  # noqa: BLE001 - libfranka's faults: one line, exit 1
        if not robot.is_fault(exc):
            raise
        line = f"stopped at t = {_t(rec):.3f} s by {robot.reflex_of(exc)}"
    finally:
        try:
            arrays = rec.arrays()
            info = {**{k: v for k, v in ctx["info"].items() if k != "targets"},
                    "targets": outputs.targets_info(ctx["info"]["targets"]),
                    "outcome": outcome.reason if outcome else "fault", "message": line or
                    (outcome.message if outcome else ""), "wall_s": time.monotonic() - t0}
            outputs.write_run(out, run.gains.kind, run, model, arrays, law.Rt,
                              info, completed=outcome is not None and outcome.reason == "done",
                              plots=plots)
        finally:
            try:  # a signal held since the loop's end (or before it): raised now, unless an
                # error (which already ends the command) is on its way out
                held.release(act=sys.exc_info()[1] is None)
            except _Interrupt as exc:
                exc.cycles = rec.k
                raise
    if outcome is None:
        return 1, line
    if outcome.reason == "guard":
        return 1, f"stopped at t = {_t(rec):.3f} s by a guard: {outcome.message}"
    if outcome.reason == "stopped":
        sig = signal.Signals(stop.signal).name if stop.signal else "a stop"
        return 128 + (stop.signal or 2), (f"{sig}: motion finished at t = "
                                          f"{_t(rec):.3f} s")
    return 0, f"done: {outcome.cycles} cycles ({_t(rec):.3f} s)"


def _t(rec) -> float:
    """The robot time of the last recorded cycle, s."""
    return float(rec.t[rec.k - 1]) if rec.k else 0.0


def _prediction_out(ctx, out: Path, plots: bool) -> None:
    from . import outputs

    pred = ctx.get("prediction")
    if pred is not None:
        with HeldSignals():
            outputs.write_run(out, f"preflight_{ctx['run'].gains.kind}", ctx["run"], ctx["model"],
                              pred.arrays, ctx["law"].Rt, {"outcome": pred.outcome.reason},
                              completed=pred.outcome.reason == "done", plots=False)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    # SIGINT and SIGTERM raise _Interrupt outside the motion (_Signals takes them during it)
    old = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _main(args)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _main(args) -> int:
    from ..build import BuildError
    from ..spec import ConfigError
    from .preflight import Refused
    from .robot import CheckError

    name = Path(args.scenario).stem
    out = Path(args.out or Path("results") / name)
    try:
        ctx = prepare(args)
        still(ctx)
    except (ConfigError, CheckError, BuildError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except Refused as exc:
        print(f"{PROG}: {name}: {exc}", file=sys.stderr)
        return 2
    except _Interrupt as exc:
        print(f"{PROG}: {signal.Signals(exc.signum).name}: interrupted before the motion "
              "(nothing moved)", file=sys.stderr)
        return 128 + exc.signum
    label = f"{ctx['run'].name}/{ctx['run'].gains.kind}"
    try:
        _prediction_out(ctx, out, plots=False)
        code, line = move(ctx, out, plots=not args.no_plots)
    except _Interrupt as exc:
        name = signal.Signals(exc.signum).name
        what = (f"{name}: interrupted before the motion (nothing moved)" if not exc.cycles else
                f"{name} after the motion ({exc.cycles} cycles, written in full)")
        print(f"{PROG}: {label}: {what} -> {out}", file=sys.stderr)
        return 128 + exc.signum
    print(f"{PROG}: {label}: {line} -> {out}", file=sys.stderr if code else sys.stdout)
    return code

