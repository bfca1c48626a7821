"""A new URDF's first build (issue 19): compiled while its identities are checked, the
torque loop's vector field calling the forward dynamics, the compiler runner's stop.

derive/pipeline.py (``on_code``), nsctrl/build.py (``precompile_model``),
nsctrl/toolchain.py (``run``, ``start_background``), derive/codegen.py (``tpid_f_called``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import numpy as np
import pytest

import nsctrl
from nsctrl import build, derived, toolchain
from nsctrl.build import BuildError
from nsctrl.derive import checks, cparts
from nsctrl.derive.identities import IdentityError
from nsctrl.spec.urdf_robot import urdf_spec
from conftest import unoptimised_build, unoptimised_env
from urdf_gen import random_chain_urdf

PANDA_ID = "urdf7_5abff9f28e5e"  # the shipped Panda: its forward dynamics is called, not inlined


def blocks_and_calls(model_id: str):
    man = build.manifest(model_id)
    code = (build.generated_dir() / f"nsctrl_{model_id}.c").read_text()
    blocks = cparts.split_blocks(code, man["prefix"], list(man["functions"]))[3]
    return man, cparts.calls(blocks)


def test_the_panda_torque_loop_calls_one_forward_dynamics():
    """tpid_f calls the generated qdd (no inlined copy), tpid_rk4 calls tpid_f, and the
    parts keep them together; tpid_out keeps its inlined copy (it shares the kinematics
    with R, h and g there); a planar arm's (small) forward dynamics stays inlined."""
    man, calls = blocks_and_calls(PANDA_ID)
    assert "qdd" in calls["tpid_f"] and "tpid_f" in calls["tpid_rk4"] and calls["tpid_out"] == set()
    (part,) = [p for p in man["parts"] if "tpid_f" in p["functions"]]
    assert {"qdd", "tpid_rk4"} <= set(part["functions"])
    _, planar = blocks_and_calls(build.planar_id(4))
    assert planar["tpid_f"] == planar["tpid_out"] == set()


def test_the_panda_tpid_f_is_the_forward_dynamics_at_tau():
    """xdot = (e, dq, qdd(q, dq, tau)) with tau of (20): tpid_f against the model's qdd and
    tpid_out's tau, at seeded random states; bit for bit (the same generated qdd is called)."""
    robot = nsctrl.Robot.panda()
    lib, n = robot.lib, robot.n
    rng = np.random.default_rng(19)
    qdd = lib.function("qdd", robot.p)
    for _ in range(5):
        z, q, dq = rng.normal(size=n) * 0.1, rng.uniform(-1, 1, n), rng.normal(size=n)
        c = lib.pack("tpid", "c", {"q_cmd": q + rng.normal(size=n) * 0.1, "K_P": np.full(n, 50.0),
                                   "K_I": np.full(n, 5.0), "K_D": np.full(n, 8.0), "alpha": 0.3,
                                   "q_lower": np.full(n, -10.0), "q_upper": np.full(n, 10.0),
                                   "limit_margin": np.full(n, 0.1), "K_L": np.zeros(n)})
        x = np.concatenate([z, q, dq])
        xdot = np.asarray(lib.function("tpid_f", robot.p, c)(x)).ravel()
        y = np.asarray(lib.function("tpid_out", robot.p, c)(x)).ravel()
        tau = lib.unpack("tpid", "y", y[None])["tau"][0]
        np.testing.assert_array_equal(xdot[:n], c[:n] - q)
        np.testing.assert_array_equal(xdot[n:2 * n], dq)
        np.testing.assert_array_equal(xdot[2 * n:], np.asarray(qdd(q, dq, tau)).ravel())


def test_run_stops_and_kills_its_commands(tmp_path):
    """toolchain.run with its stop event set: Cancelled, and the running command killed
    (it would write its file after 1 s; 2 s later there is none)."""
    flag = tmp_path / "written"
    cmd = [sys.executable, "-c", f"import time; time.sleep(1); open({str(flag)!r}, 'w').write('x')"]
    stop = threading.Event()
    threading.Timer(0.2, stop.set).start()
    with pytest.raises(toolchain.Cancelled):
        toolchain.run([cmd, cmd], "test", width=1, stop=stop)
    threading.Event().wait(2.0)
    assert not flag.exists()


def test_run_names_the_failing_command():
    with pytest.raises(toolchain.CompileError, match=r"compiling the test library failed: .*command: "):
        toolchain.run([[sys.executable, "-c", "import sys; print('error: no'); sys.exit(1)"]], "test")


def arm_spec(tmp_path, seed: int, n: int = 2):
    path = tmp_path / f"arm{seed}.urdf"
    path.write_text(random_chain_urdf(np.random.default_rng(seed), n))
    return urdf_spec(path, tip="tip")


@pytest.mark.slow
def test_a_new_urdf_is_compiled_while_its_identities_are_checked(tmp_path, monkeypatch):
    """The model's parts are compiled from the first files (a copy: the folder is renamed
    into place) while the numeric checks run; the build takes those objects (build.log
    says how many) and loads; no temporary folder is left."""
    monkeypatch.setenv("NSCTRL_CACHE_DIR", str(tmp_path / "cache"))
    spec = arm_spec(tmp_path, 2031)
    seen = []
    real = checks.check_numeric
    monkeypatch.setattr(checks, "check_numeric",
                        lambda gen: seen.append(list((tmp_path / "cache").glob("*.pre"))) or real(gen))
    with unoptimised_build():
        mid, new = derived.ensure_generated(spec, progress=False)
        lib = build.load(mid)
    assert new and len(seen) == 1 and len(seen[0]) == 1, seen
    assert hasattr(lib, "simulate")
    (log,) = (tmp_path / "cache").glob(f"{mid}-*/build.log")
    parts = len(build.manifest(mid)["parts"])
    assert f"({parts + 2} objects compiled while the model was checked)" in log.read_text()
    assert not list((tmp_path / "cache").glob("*.pre"))


def test_a_failed_check_stops_the_early_compile(tmp_path, monkeypatch):
    """An identity failing after the C was written: BuildError, the background compile
    stopped and its objects dropped, nothing of the model left in the cache."""
    monkeypatch.setenv("NSCTRL_CACHE_DIR", str(tmp_path / "cache"))
    spec = arm_spec(tmp_path, 2032)

    def fail(gen):
        assert len(list((tmp_path / "cache").glob("*.pre"))) == 1  # it had started
        raise IdentityError("g: identity S + S^T = 0 (skew-symmetry) does not hold")

    monkeypatch.setattr(checks, "check_numeric", fail)
    with unoptimised_build(), pytest.raises(BuildError, match="skew-symmetry"):
        derived.ensure_generated(spec, progress=False)
    cache = tmp_path / "cache"
    assert not list(cache.glob("*.pre"))
    assert not [p for p in (cache / "models").iterdir() if not p.name.endswith(".lock")]


def test_a_process_that_never_builds_leaves_no_objects(tmp_path):
    """Only the model id asked for (derived, never loaded): at exit the background compile
    is stopped and its folder removed."""
    path = tmp_path / "arm.urdf"
    path.write_text(random_chain_urdf(np.random.default_rng(2033), 2))
    code = ("import sys; from nsctrl.construction import model_id_of; "
            "from nsctrl.spec.urdf_robot import urdf_spec; "
            "print(model_id_of(urdf_spec(sys.argv[1], tip='tip')))")
    env = {**os.environ, "NSCTRL_CACHE_DIR": str(tmp_path / "cache"), **unoptimised_env()}
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cache" / "models").is_dir() and not list((tmp_path / "cache").glob("*.pre"))
