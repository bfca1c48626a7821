"""SIGINT / SIGTERM around the motion (nsctrl.franka.cli.move), deterministically.

During the loop a signal finishes the motion (tests/test_franka.py sends them to a real run
against franka-sim); outside it a signal must neither start a motion nor cut the outputs
short: one that arrives before the loop keeps it from starting, one that arrives while the
outputs are written waits until they are complete, and each is then raised (the command
line turns it into one line and exit 128 + signal). The signals here are sent by the test
itself at exactly those two moments. The robot is a stand-in that holds still (a state
that never changes, every command accepted): what is tested is the command line's
bookkeeping, not a plant.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

pytest.importorskip("pylibfranka", reason="pylibfranka (nsctrl[franka], in the test extra)")

from nsctrl.franka import cli, outputs, preflight  # noqa: E402
from test_franka_cycle import setup  # noqa: E402


class _Duration:
    def to_sec(self) -> float:
        return 1e-3


class _State:
    def __init__(self, q):
        self.q, self.dq = q, [0.0] * 7
        self.tau_J = self.tau_ext_hat_filtered = [0.0] * 7
        self.control_command_success_rate = 1.0


class _Control:
    def __init__(self, q):
        self.state, self.written = _State(list(q)), 0

    def readOnce(self):
        return self.state, _Duration()

    def writeOnce(self, command):
        self.written += 1


class _Arm:
    def __init__(self, q):
        self.q, self.started = q, 0

    def start_torque_control(self):
        self.started += 1
        self.control = _Control(self.q)
        return self.control


@pytest.fixture
def ctx():
    run, spec, model, tg, law = setup("fr3-pose", "pid")  # as tests/test_franka_cycle.py
    return dict(scenario=run, spec=spec, model=model, run=run, C=law.C, law=law, targets=tg,
                args=None, arm=_Arm(tg.q0), info={"model_check": {}, "targets": tg, "host": "-"})


@pytest.fixture
def handlers():
    """SIGINT / SIGTERM as ``python -m nsctrl.franka`` sets them outside the motion."""
    old = {s: signal.signal(s, cli._interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in old.items():
        signal.signal(s, h)


def rows(out) -> int:
    with np.load(out / "pid.npz") as z:
        assert all(len(z[k]) == len(z["t"]) for k in ("q", "dq", "tau", "compute_us"))
        return len(z["t"])


def test_no_signal_runs_to_the_end(ctx, handlers, tmp_path):
    code, line = cli.move(ctx, tmp_path, plots=False)
    assert code == 0 and line.startswith("done: 4001 cycles"), line
    assert ctx["arm"].started == 1 and ctx["arm"].control.written == 4001
    assert rows(tmp_path) == 4001


def test_a_signal_before_the_loop_keeps_the_motion_from_starting(ctx, handlers, tmp_path,
                                                                  monkeypatch):
    real = preflight.recorder_for

    def recorder_then_sigterm(*a, **k):  # move() has started, the loop not yet
        os.kill(os.getpid(), signal.SIGTERM)
        return real(*a, **k)

    monkeypatch.setattr(preflight, "recorder_for", recorder_then_sigterm)
    with pytest.raises(cli._Interrupt) as e:
        cli.move(ctx, tmp_path, plots=False)
    assert e.value.signum == signal.SIGTERM and e.value.cycles == 0
    assert ctx["arm"].started == 0  # no torque control was started
    assert rows(tmp_path) == 0
    info = json.loads((tmp_path / "metrics.json").read_text())["pid"]["robot"]
    assert info["outcome"] == "stopped"


def test_a_signal_while_the_outputs_are_written_waits_for_them(ctx, handlers, tmp_path,
                                                               monkeypatch):
    real, seen = outputs.write_run, {}

    def sigint_then_write(*a, **k):
        os.kill(os.getpid(), signal.SIGINT)
        real(*a, **k)
        seen["written"] = True  # reached: the signal did not cut the writing short

    monkeypatch.setattr(outputs, "write_run", sigint_then_write)
    with pytest.raises(cli._Interrupt) as e:
        cli.move(ctx, tmp_path, plots=False)
    assert seen == {"written": True}
    assert e.value.signum == signal.SIGINT and e.value.cycles == 4001
    assert rows(tmp_path) == 4001
    info = json.loads((tmp_path / "metrics.json").read_text())["pid"]["robot"]
    assert info["outcome"] == "done"


def test_an_error_while_writing_is_not_replaced_by_a_held_signal(ctx, handlers, tmp_path,
                                                                 monkeypatch):
    def sigterm_then_fail(*a, **k):
        os.kill(os.getpid(), signal.SIGTERM)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "write_run", sigterm_then_fail)
    with pytest.raises(OSError, match="No space left on device"):
        cli.move(ctx, tmp_path, plots=False)
    assert signal.getsignal(signal.SIGTERM) is cli._interrupt  # the handlers put back
