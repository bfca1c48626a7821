"""The bench's command line and section registry (benchmarks/cli.py, benchmarks/sections):
every section has a name, ``run`` and ``report``; ``--only`` takes their names and refuses
others with exit 2. (The bench itself runs in CI as ``make bench-quick``; no timing here.)"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from benchmarks import cli
from benchmarks.sections import SECTIONS

REPO = Path(__file__).resolve().parents[1]


def test_every_section_has_a_name_run_and_report():
    names = [s.NAME for s in SECTIONS]
    assert len(set(names)) == len(names) and "planar" in names and "panda" in names
    for s in SECTIONS:
        assert callable(s.run) and callable(s.report), s.NAME


def test_every_setting_has_a_quick_and_a_full_value():
    assert all(isinstance(v, tuple) and len(v) == 2 for v in cli.CONFIG.values())


def test_only_and_panda_only():
    assert cli.parse(["--only", "planar,panda"]).only == ["planar", "panda"]
    assert cli.parse(["--panda-only"]).only == ["panda"]
    with pytest.raises(SystemExit) as exc:
        cli.parse(["--only", "nosuch"])
    assert exc.value.code == 2


def test_python_m_benchmarks_help():
    r = subprocess.run([sys.executable, "-m", "benchmarks", "--help"], cwd=REPO, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and "--quick" in r.stdout and "--only" in r.stdout, r.stderr


def test_the_franka_benchs_moving_bare_loop_sends_what_the_fci_accepts():
    """benchmarks/franka.py's swing: zero at the first cycle (the FCI's first command starts
    from zero), on joint 3 only, within the torque-rate limit 1000 N m/s x 1 ms per cycle."""
    from benchmarks.franka import swing

    tau = swing(60_000)
    assert tau.shape == (60_000, 7) and tau[0, 2] == 0.0
    assert np.all(tau[:, [0, 1, 3, 4, 5, 6]] == 0.0)
    assert np.abs(np.diff(tau, axis=0)).max() <= 2 * np.pi * 0.5 * 3.0 * 1e-3 * (1 + 1e-12)
    assert np.abs(tau).max() == pytest.approx(3.0, rel=1e-6)  # the full swing is reached
