"""The spatial benchmark's NumPy + Pinocchio baseline is the same closed loop as nsctrl's
(so that timing them side by side compares like with like)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from benchmarks.baseline_spatial import simulate as baseline
from nsctrl import load_scenario, simulate


@pytest.mark.parametrize("kind", ["pid", "nso"])
@pytest.mark.parametrize("name", ["panda-pose", "panda-position"])
def test_baseline_reproduces_nsctrl(name, kind):
    sc = dataclasses.replace(load_scenario(name, controller=kind), duration=0.2)
    ours, base = simulate(sc), baseline(sc)
    assert np.array_equal(ours.t, base["t"])
    for key in ("q", "dq", "tau"):
        ref = getattr(ours, key)
        scale = max(1.0, np.abs(ref).max())
        assert np.abs(base[key] - ref).max() <= 1e-8 * scale, key  # measured ~1e-13
