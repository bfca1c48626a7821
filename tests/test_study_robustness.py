"""The shipped robustness studies (nsctrl/studies/robustness.toml, panda-robustness.toml):
both files validate in full; shortened versions (2 draws a sweep, runs of 0.6 s with the
disturbances moved inside them) run through nsctrl.study.run with their figures, and the
table has the swept fields, the outcomes and the metrics the figures read. No timing is
asserted."""

from __future__ import annotations

import json
import tomllib
from importlib import resources

import numpy as np
import pytest

from nsctrl.study import run
from nsctrl.study.plan import prepare
from nsctrl.study.runner import OUTCOMES
from nsctrl.study.spec import load_study, study_from_dict

SCENARIOS = str(resources.files("nsctrl") / "scenarios")
SWEEPS = ["nominal", "plant", "tip_force", "joint_torque", "noise", "combined"]
FIGURE_METRICS = ["final_work_error_m", "peak_work_deviation_after_disturbance_m",
                  "final_joint_error_rad", "peak_joint_deviation_after_disturbance_rad"]


@pytest.mark.parametrize("name, n, draws, start", [("robustness", 4, 100, 7.0),
                                                   ("panda-robustness", 7, 50, 6.0)])
def test_shipped_robustness_studies_validate(name, n, draws, start):
    study = load_study(name)
    assert [s.name for s in study.sweeps] == SWEEPS and study.controllers == ("pid", "nso")
    assert [s.draws for s in study.sweeps] == [None] + [draws] * 5
    assert [(f.name, f.kind) for f in study.figures] == [("outcomes", "outcomes"), ("errors", "distributions")]
    p = prepare(study)
    assert p.design.total == 2 * (1 + 5 * draws)
    scenarios = p.scenarios
    nominal, plant = scenarios[0], scenarios[2:2 + 2 * draws]
    assert nominal.plant.mass_scale == (1.0,) * n and not any(nominal.disturbance.tip_force.amplitude)
    assert nominal.noise is None
    for sc in scenarios:  # the disturbances come after the task is reached, the same for every run
        assert sc.disturbance.tip_force.start == start and sc.disturbance.joint_torque.start == start + 0.5
        assert all(0.7 <= k <= 1.3 for k in sc.plant.mass_scale + sc.plant.inertia_scale)
        assert sc.null.blend_time == 1.0
    assert len({sc.plant.mass_scale for sc in plant}) == draws
    assert all(a.plant == b.plant and a.controller == "pid" and b.controller == "nso"
               for a, b in zip(scenarios[0::2], scenarios[1::2]))
    noisy = [sc for sc in scenarios if sc.noise is not None]
    assert len(noisy) == 2 * 2 * draws and len({sc.noise.seed for sc in noisy}) > draws  # a seed per draw
    if name == "panda-robustness":
        masses = [sc.plant.payload.mass for sc in plant]
        assert 0.0 <= min(masses) and max(masses) <= 3.0 and len(set(masses)) == draws


def shortened(name: str):
    """The shipped study with 2 draws a sweep and 0.6 s runs, the disturbances at 0.3-0.5 s."""
    d = tomllib.loads((resources.files("nsctrl") / "studies" / f"{name}.toml").read_text())
    d["set"]["duration"] = 0.6
    d["set"]["disturbance"]["tip_force"].update(start=0.3, stop=0.4)
    d["set"]["disturbance"]["joint_torque"].update(start=0.4, stop=0.5)
    for sweep in d["sweeps"].values():
        if "draws" in sweep:
            sweep["draws"] = 2
    return study_from_dict(d, f"{name}.toml", "", SCENARIOS)


@pytest.mark.parametrize("name", ["robustness", "panda-robustness"])
def test_shortened_robustness_study_runs_with_its_figures(name, tmp_path):
    table = run(shortened(name), out=tmp_path, workers=2, plots=True)
    assert len(table) == 2 * (1 + 5 * 2) and table["run"].tolist() == list(range(22))
    assert table["sweep"].tolist() == [s for s in SWEEPS for _ in range(2 if s == "nominal" else 4)]
    assert table["controller"].tolist() == ["pid", "nso"] * 11
    # parameters: the swept fields, the base value in the other sweeps' rows
    for column in ("plant.mass_scale[0]", "plant.inertia_scale[3]", "disturbance.tip_force.force[1]",
                   "disturbance.joint_torque.torque[0]", "disturbance.joint_torque.frequency",
                   "noise.q_std", "noise.dq_std"):
        assert str(table[column].dtype) == "float64", column
    assert str(table["noise.seed"].dtype) == "Int64"
    by = table.set_index("sweep")
    assert (by.loc["plant", "disturbance.tip_force.force[0]"] == 0.0).all()
    assert (by.loc["tip_force", "plant.mass_scale[0]"] == 1.0).all()
    assert by.loc["plant", "noise.seed"].isna().all() and by.loc["noise", "noise.seed"].notna().all()
    assert by.loc["tip_force", "disturbance.tip_force.force[0]"].nunique() == 2
    # outcomes: every run reaches its end (0.6 s: too short to settle, the reason says what)
    assert set(table["outcome"]) <= set(OUTCOMES) - {"diverged", "stopped"}
    assert table["t_end_s"].tolist() == pytest.approx([0.6] * 22, abs=2e-3)
    late = table[table["outcome"] != "settled"]
    assert late["reason"].str.startswith("outside the band: ").all()
    # the metrics of the figures, from the disturbance start on
    assert (table["disturbance_start_s"] == 0.3).all()
    for metric in FIGURE_METRICS:
        columns = [c for c in table.columns if c == metric or c.startswith(metric + ".")]
        assert columns and np.isfinite(table[columns].to_numpy(float)).all(), metric
    peak, final = table["peak_work_deviation_after_disturbance_m"], table["final_work_error_m"]
    assert (peak >= final).all()
    pushed = by.loc["tip_force"]
    calm = by.loc["nominal"]
    for controller in ("pid", "nso"):  # the force acted (the peaks are still the transient's at 0.3 s)
        p = pushed[pushed["controller"] == controller]["final_work_error_m"]
        c = calm[calm["controller"] == controller]["final_work_error_m"]
        assert (p != c.iloc[0]).all()
    if name == "panda-robustness":
        assert "peak_orientation_deviation_after_disturbance_rad" in table
        assert "peak_joint_deviation_after_disturbance_rad.panda_joint3" in table
        assert str(table["closest_limit_joint"].dtype) == "string"
    for figure in ("outcomes.png", "errors.png"):
        data = (tmp_path / figure).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert json.loads((tmp_path / "study.json").read_text())["figures"] == ["outcomes.png", "errors.png"]
