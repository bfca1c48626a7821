"""nsctrl.simulate_batch: the same results as single runs, in order, with failures in place.

Short runs (0.05-0.1 s of the paper scenario) keep the test fast; no timing is asserted.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

import nsctrl
from nsctrl.batch import simulate_batch
from nsctrl.spec import ConfigError, load_scenario
from nsctrl.simulation import Result, SimulationError, simulate

FIELDS = Result.SIGNALS + ("state", "points")


def short(controller: str, duration: float = 0.1, **work) -> "nsctrl.Scenario":
    sc = load_scenario("paper", controller=controller)
    sc = dataclasses.replace(sc, duration=duration, record_every=5)
    return dataclasses.replace(sc, work=dataclasses.replace(sc.work, **work)) if work else sc


def diverging() -> "nsctrl.Scenario":
    """g_dis = 1000 rad/s at Ts = 0.1 ms: the joint observer's sampling margin is exceeded
    (docs/interpretation.md section 3.5) and the run diverges within milliseconds."""
    sc = short("pid", duration=0.2)
    return dataclasses.replace(sc, dob=dataclasses.replace(sc.dob, g_dis=1000.0))


def sweep() -> list:
    return [short("pid", K_D=(40.0, 40.0)), short("nso"), short("pid", K_P=(300.0, 500.0)),
            short("nso", K_D=(80.0, 70.0)), short("pid")]


def assert_same(a: Result, b: Result) -> None:
    assert a.scenario == b.scenario and a.controller == b.controller
    assert a.completed == b.completed
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), f"{name} differs"


def test_exported_lazily():
    assert nsctrl.simulate_batch is simulate_batch
    assert "simulate_batch" in nsctrl.__all__


def test_batch_equals_single_runs_bitwise_and_in_order():
    scenarios = sweep()
    singles = [simulate(sc, progress=False) for sc in scenarios]
    batch = simulate_batch(scenarios, workers=2, progress=False)
    assert len(batch) == len(scenarios)
    for sc, single, got in zip(scenarios, singles, batch):
        assert isinstance(got, Result)
        assert got.scenario == sc
        assert_same(got, single)


def test_one_worker_runs_in_process_with_the_same_results():
    scenarios = sweep()[:2]
    a = simulate_batch(scenarios, workers=1, progress=False)
    b = simulate_batch(scenarios, workers=2, progress=False)
    for x, y in zip(a, b):
        assert_same(x, y)


@pytest.mark.parametrize("workers", [1, 2])
def test_diverging_scenario_gives_its_error_in_place(workers):
    scenarios = sweep()[:3]
    scenarios.insert(1, diverging())
    with pytest.raises(SimulationError) as single:
        simulate(scenarios[1], progress=False)
    out = simulate_batch(scenarios, workers=workers, progress=False)
    assert [type(r) for r in out] == [Result, SimulationError, Result, Result]
    err = out[1]
    assert str(err) == str(single.value)
    assert "diverged" in str(err)
    assert err.result is not None and not err.result.completed
    assert_same(err.result, single.value.result)
    for i in (0, 2, 3):
        assert_same(out[i], simulate(scenarios[i], progress=False))


def test_other_errors_are_raised():
    bad = short("pid")
    bad = dataclasses.replace(bad, work=dataclasses.replace(bad.work, x_cmd=(5.0, 5.0)))  # unreachable
    with pytest.raises(ConfigError):
        simulate_batch([short("pid"), bad, short("nso")], workers=2, progress=False)


def test_progress_bar_on_stderr(capsys):
    simulate_batch(sweep()[:3], workers=2, progress=True)
    err = capsys.readouterr().err
    assert "batch [" in err and "3/3 scenarios" in err


def test_no_progress_is_silent(capsys):
    simulate_batch(sweep()[:2], workers=2, progress=False)
    assert capsys.readouterr().err == ""


def test_empty_batch_and_bad_workers():
    assert simulate_batch([], progress=False) == []
    with pytest.raises(ValueError):
        simulate_batch(sweep()[:1], workers=0, progress=False)


def test_importing_nsctrl_does_not_import_batch():
    import subprocess

    code = ("import sys, nsctrl; assert 'nsctrl.batch' not in sys.modules; "
            "assert 'nsctrl.build' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_other_start_methods_give_the_same_results(method, monkeypatch):
    import multiprocessing

    if method not in multiprocessing.get_all_start_methods():
        pytest.skip(f"{method} is not available here")
    monkeypatch.setenv("NSCTRL_BATCH_START", method)
    scenarios = [short("pid", duration=0.05), diverging(), short("nso", duration=0.05)]
    out = simulate_batch(scenarios, workers=2, progress=False)
    assert isinstance(out[1], SimulationError)
    assert_same(out[0], simulate(scenarios[0], progress=False))
    assert_same(out[2], simulate(scenarios[2], progress=False))


# A Ctrl-C inside the pool's wait() (tests/pool_race.py) ends the batch with the interrupt.
BATCH = """
import dataclasses, sys
from nsctrl.batch import simulate_batch
from nsctrl.spec import load_scenario

calls = [0]

def ready():
    calls[0] += 1
    return calls[0] == 2

sc = dataclasses.replace(load_scenario("paper"), duration=0.5, record_every=5)
try:
    simulate_batch([sc] * 8, workers=2, progress=False)
except KeyboardInterrupt:
    sys.exit(130)
"""


def test_a_sigint_inside_the_pools_wait_ends_the_batch(tmp_path):
    from pool_race import run_interrupted

    code, err = run_interrupted(BATCH, cwd=tmp_path, what="simulate_batch")
    assert code == 130, err
