"""The exported header and the C example (examples/): the C loop reproduces the Python simulation."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ci_policy import require_program
from nsctrl.spec import load_scenario
from nsctrl.controller import controller_params
from nsctrl.export import c_header, main
from nsctrl.model import Robot
from nsctrl.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _c_array(header: str, name: str) -> np.ndarray:
    body = re.search(rf"{name}\[\d+\] = \{{(.*?)\}};", header, re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    return np.array([float(v) for v in body.replace("\n", " ").split(",") if v.strip()])


@pytest.mark.parametrize("kind", ["pid", "nso"])
def test_header_numbers_round_trip(kind):
    sc = load_scenario("paper", controller=kind)
    header = c_header(sc)
    model = Robot(sc.robot)
    assert np.array_equal(_c_array(header, "nsctrl_c"), controller_params(sc, model))
    assert np.array_equal(_c_array(header, "nsctrl_p"), model.p)
    assert np.array_equal(_c_array(header, "nsctrl_q0"), np.array(sc.q0))
    assert re.search(rf"^#define NSCTRL_STEP +nsctrl_{model.model_id}_{kind}_position_step$", header, re.M)
    assert re.search(r"#define NSCTRL_N_PERIODS\s+100000\b", header)
    assert "scenario 'paper'" in header.splitlines()[1]


def test_out_is_written_atomically(tmp_path):
    out = tmp_path / "h.h"
    assert main(["paper", "--out", str(out)]) == 0
    assert out.read_text() == c_header(load_scenario("paper"),
                                       f"python -m nsctrl.export paper --out {out}")
    assert [p.name for p in tmp_path.iterdir()] == ["h.h"]  # no temporary file left


def test_bad_scenario_exits_2_with_one_line():
    r = subprocess.run([sys.executable, "-m", "nsctrl.export", "nosuch"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 2
    assert r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1
    assert "nosuch" in r.stderr and "Traceback" not in r.stderr


def _value(text: str, key: str) -> np.ndarray:
    """The numbers of a ``key = v1, v2 unit (note)`` line of the C program's summary."""
    line = re.search(rf"^{key} = (.*)$", text, re.M).group(1)
    return np.array([float(v) for v in re.sub(r"\s+[a-z(].*$", "", line).split(",")])


def examples_copy(tmp_path: Path) -> Path:
    """examples/ copied into tmp_path beside links to generated/ and nsctrl/ (the Makefile's
    relative paths), so that building writes bin/ there, not into the checkout."""
    for name in ("generated", "nsctrl"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    return Path(shutil.copytree(EXAMPLES, tmp_path / "examples", ignore=shutil.ignore_patterns("bin")))


def test_c_example_matches_python_simulation(tmp_path):
    require_program("cc", "apt-get install gcc")
    require_program("make", "apt-get install make")
    examples = examples_copy(tmp_path)
    r = subprocess.run(["make", "-C", str(examples), "run", f"PYTHON={sys.executable}"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    out = r.stderr

    res = simulate(load_scenario("paper", controller="pid"))
    assert _value(out, "final_t") == pytest.approx(res.t[-1], abs=1e-12)
    np.testing.assert_allclose(_value(out, "final_q"), res.q[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(_value(out, "final_x"), res.x[-1], rtol=0, atol=1e-9)
    x_err = np.linalg.norm(res.x[-1] - res.x_cmd[-1])
    assert _value(out, "final_x_error")[0] == pytest.approx(x_err, abs=1e-9)
    for i in res.tracked:  # q1 and q4
        e = res.q_cmd[-1, i] - res.q[-1, i]
        assert _value(out, f"final_q{i + 1}_error")[0] == pytest.approx(e, abs=1e-9)
    assert re.search(r"^time_per_period = [\d.]+ us controller, [\d.]+ us controller \+ plant",
                     out, re.M)

    csv = (examples / "bin" / "control_loop.csv").read_text().splitlines()
    assert csv[0] == "t,x1,x2,q1,q2,q3,q4"
    assert len(csv) == 1 + 101  # t = 0, 0.1, ..., 10 s
    last = np.array([float(v) for v in csv[-1].split(",")])
    np.testing.assert_allclose(last[3:], res.q[-1], atol=1e-9)
