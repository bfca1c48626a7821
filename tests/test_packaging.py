"""Packaging: the wheel installs the generator as nsctrl.derive (no top-level ``derive`` in
site-packages), ships the JSON Schemas, and, installed with its dependencies from the
package index into a fresh virtual environment, derives a URDF it has not seen
(docs/configuration.md, issue 18). The wheel is the session's (tests/conftest.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import numpy as np
import pytest

import nsctrl
from conftest import unoptimised_build, unoptimised_env
from urdf_gen import random_chain_urdf

REPO = Path(__file__).resolve().parents[1]
CHILD = r"""
import json, sys
import numpy as np
import nsctrl
robot = nsctrl.Robot.from_urdf(sys.argv[1], tip="tip")
q = np.linspace(0.1, 0.4, robot.n)
print(json.dumps({"model_id": robot.model_id, "fk": robot.fk(q).tolist(),
                  "g": robot.g(q).tolist(), "nsctrl": nsctrl.__file__}))
"""


def test_the_runtime_does_not_import_the_generator_or_sympy():
    """Loading a shipped robot (and reading the Panda's URDF) imports neither nsctrl.derive nor
    SymPy (a fresh interpreter; the generator is reached only for a URDF's first use,
    nsctrl/derived.py)."""
    code = ("import sys, nsctrl, nsctrl.build, nsctrl.model, nsctrl.simulation, nsctrl.spec\n"
            "nsctrl.Robot.paper(); nsctrl.spec.preset_robot('panda').model_id()\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('derive', 'sympy')"
            " or m == 'nsctrl.derive' or m.startswith('nsctrl.derive.')))")
    r = subprocess.run([sys.executable, "-c", code], cwd=REPO / "tests", capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]", r.stdout


@pytest.mark.slow
def test_wheel_has_no_top_level_derive_and_ships_the_generator_and_schemas(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert top == {"nsctrl", f"{wheel.name.split('-')[0]}-{wheel.name.split('-')[1]}.dist-info"}, top
    for needed in ("nsctrl/derive/pipeline.py", "nsctrl/derive/codegen.py", "nsctrl/spec/ident.py",
                   "nsctrl/spec/urdf.py", "nsctrl/schema/scenario.json", "nsctrl/schema/robot.json",
                   "nsctrl/schema/study.json", "nsctrl/generated/__init__.py"):
        assert needed in names, needed
    # every package of the source tree is in the wheel (pyproject.toml lists them by hand)
    source = {str(p.parent.relative_to(REPO)) for p in (REPO / "nsctrl").rglob("__init__.py")}
    shipped = {n.rsplit("/", 1)[0] for n in names if n.endswith("/__init__.py")}
    assert source <= shipped, sorted(source - shipped)
    for scenario in (REPO / "nsctrl" / "scenarios").iterdir():  # the trajectory CSVs too
        if scenario.suffix in (".toml", ".csv"):
            assert f"nsctrl/scenarios/{scenario.name}" in names, scenario.name
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "Requires-Dist: sympy==1.14.0" in meta.splitlines(), "SymPy must be a dependency"


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_derives_a_new_urdf(wheel, tmp_path):
    """pip install of the wheel (dependencies from the index) into an empty venv, then
    Robot.from_urdf of a URDF no cache has seen, from a directory without the sources: it
    derives, compiles and gives the model the development install gives.

    The venv is created without pip of its own and this pip installs into it
    (``pip --python``: the same resolver and index, the venv's own site-packages), with
    ``--no-compile``: no .pyc written ahead for the thousands of modules of SymPy,
    matplotlib and NumPy (Python compiles what it imports, as it does after any
    ``--no-compile`` install); what is installed, and from where, is the same."""
    env_dir, work, cache = tmp_path / "venv", tmp_path / "work", tmp_path / "cache"
    venv.EnvBuilder(with_pip=False, system_site_packages=False).create(env_dir)
    py = env_dir / "bin" / "python"
    r = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet",
                        "--no-compile", "--disable-pip-version-check", str(wheel)],
                       capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, r.stdout + r.stderr
    work.mkdir()
    urdf = work / "arm3.urdf"
    urdf.write_text(random_chain_urdf(np.random.default_rng(20261217), 3, prismatic=False,
                                      hand=False, fingers=False))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env.update(NSCTRL_CACHE_DIR=str(cache), PYTHONHASHSEED="0", **unoptimised_env())  # -O0: what
    # is tested is the wheel's derive and build, not the optimiser (which the rest of the suite has)
    r = subprocess.run([str(py), "-c", CHILD, str(urdf)], cwd=work, env=env, capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert "new model" in r.stderr and "deriving" in r.stderr, r.stderr  # derived there, now
    got = json.loads(r.stdout)
    assert Path(got["nsctrl"]).resolve().is_relative_to(env_dir.resolve()), got["nsctrl"]
    no_derive = subprocess.run([str(py), "-c", "import derive"], cwd=work, env=env,
                               capture_output=True, text=True)
    assert no_derive.returncode != 0 and "No module named 'derive'" in no_derive.stderr

    with unoptimised_build():  # the development install (its own cache; a test-only library)
        ours = nsctrl.Robot.from_urdf(urdf, tip="tip")
    q = np.linspace(0.1, 0.4, ours.n)
    assert got["model_id"] == ours.model_id
    # the same generated C from the same pinned SymPy/CasADi, compiled by the same compiler
    # (both at -O0: conftest.unoptimised_env):
    # equal to rounding (1e-12 relative, far below any physical meaning)
    np.testing.assert_allclose(got["fk"], ours.fk(q), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got["g"], ours.g(q), rtol=1e-12, atol=1e-12)
