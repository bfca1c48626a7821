"""The shipped studies' committed tables (docs/data, from which docsgen writes every study
claim of the docs) follow from the code as it is: a seeded sample of each study's runs,
re-run here, gives the committed rows.

Running the three studies whole takes minutes (2,082 runs), so the suite re-runs a sample:
two runs of every outcome class a study has, drawn with a fixed seed. A change of the controller, the plant, the metrics, the outcome rules or the
checks that changes any study result changes some of these rows with near certainty,
and then `make docs-studies` has to be run and the docs re-read.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from docsgen import maps, robustness, studies

#: The committed rows re-run per outcome class of a study.
PER_CLASS = 2

#: Rows that ran to their end in a settled or converging loop: every number to 1e-9
#: relative. The runs are deterministic (the same inputs, the same compiled code: the
#: tables repeat bit for bit on either executor); what may differ on another machine is
#: libm's last-bit rounding (1e-16 relative), which a stable loop does not amplify past
#: 1e-12 over its 1e5 periods. Errors below 1e-11 (m, rad: the observer's exact
#: cancellation leaves rounding noise) are compared to that absolute size.
RTOL, ATOL = 1e-9, 1e-11


def _sample(study: str) -> list[int]:
    table = studies.results(study)
    rng = np.random.default_rng(20)
    picked = []
    for outcome, rows in table.groupby("outcome"):
        runs = rows["run"].to_numpy()
        picked += [int(i) for i in rng.choice(runs, size=min(PER_CLASS, len(runs)), replace=False)]
    return sorted(picked)


@pytest.fixture(scope="module", params=list(studies.STUDIES))
def rerun(request):
    """(committed rows, fresh rows, design parameters) of a sample of the study's runs."""
    from nsctrl.study.plan import prepare
    from nsctrl.study.runner import run_one
    from nsctrl.study.spec import load_study

    study = request.param
    prepared = prepare(load_study(study))
    committed = studies.results(study).set_index("run")
    picked = _sample(study)
    fresh = {i: run_one(prepared.base, i, prepared.scenarios[i]) for i in picked}
    params = {i: prepared.design.run(i).params for i in picked}
    return study, committed, fresh, params


def _missing(x) -> bool:
    return x is None or x is pd.NA or (isinstance(x, float) and math.isnan(x))


def _equal(a, b) -> bool:
    """Whether a committed and a fresh cell agree (numbers to RTOL, ATOL; missing alike)."""
    if _missing(a) or _missing(b):
        return _missing(a) and _missing(b)
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(float(a), float(b), rel_tol=RTOL, abs_tol=ATOL)
    return a == b


@pytest.mark.slow
def test_a_sample_of_every_study_repeats_its_committed_rows(rerun):
    study, committed, fresh, params = rerun
    assert len(committed) == len(set(committed.index)) and committed.index.is_monotonic_increasing
    for i, row in fresh.items():
        old = committed.loc[i]
        for field, v in params[i].items():
            assert _equal(old[field], v), (study, i, field, old[field], v)
        assert (row["outcome"], row["rule"]) == (old["outcome"], old["rule"]), (study, i, row["reason"])
        if row["outcome"] not in ("settled", "converging"):
            continue  # an unstable loop amplifies rounding: its class and rule are the result
        bad = {k: (old[k], v) for k, v in row.items()
               if k not in ("run", "reason") and not _equal(old[k], v)}
        assert not bad, (study, i, bad)


def test_the_sample_covers_every_outcome_class():
    for study in studies.STUDIES:
        table = studies.results(study)
        sampled = set(table.set_index("run").loc[_sample(study), "outcome"])
        assert sampled == set(table["outcome"]), study


def test_a_committed_table_per_study_with_its_runs():
    """Each table is a whole study: its runs 0..N-1 once each, every run an outcome."""
    sizes = {"stability-map": 578, "robustness": 1002, "panda-robustness": 502}
    for study, n in sizes.items():
        table = studies.results(study)
        assert list(table["run"]) == list(range(n)), study
        assert set(table["outcome"]) <= {"settled", "converging", "unstable", "diverged", "stopped"}


def test_the_edge_of_a_map_column():
    """A synthetic column: settled, converging, unstable, diverged along K_I; the edge
    functions name the right cells."""
    col = pd.DataFrame({
        maps.KI: [10.0, 20.0, 40.0, 80.0, 160.0],
        "outcome": ["settled", "settled", "converging", "unstable", "diverged"],
        "check.dob_loop_ratio": [0.2, 0.5, 0.9, 1.5, math.inf],
        "check.assumption3": [True, True, False, False, False],
        "check.assumption4": [True, False, False, False, False],
    })
    e = maps.edge(col, maps.KI)
    assert e == {"settled": 20.0, "held": 40.0, "lost": 80.0, "diverged": 160.0,
                 "unstable_loop": 80.0, "holds34": 10.0}
    assert maps.offsets_text([0, 0, -1, 1, 3]) == (
        "to the cell in 2 of the 5 columns with an edge on the grid, one cell early (below the "
        "simulated edge) in 1, one cell late in 1, further off in 1")


def test_robustness_pairs_refuse_draws_that_differ(monkeypatch):
    table = pd.DataFrame({"run": [0, 1], "sweep": ["noise", "noise"], "controller": ["pid", "nso"],
                          "noise.seed": [1, 2], "outcome": ["settled", "settled"]})
    monkeypatch.setattr(studies, "results", lambda study: table)
    monkeypatch.setattr(robustness, "results", lambda study: table)
    with pytest.raises(ValueError, match="the noise draws of the two controllers differ"):
        robustness.pairs("robustness", "noise")


def test_the_comparison_of_a_cell():
    """What the sample's comparison accepts: the tolerance above, missing cells alike."""
    assert _equal(1.0, 1.0 + 1e-10) and not _equal(1.0, 1.0 + 1e-8)
    assert _equal(3e-14, 9e-14) and not _equal(3e-11, 9e-11)  # rounding noise to ATOL only
    assert _equal(None, pd.NA) and _equal(math.nan, None) and not _equal(None, 0.0)
    assert _equal("band", "band") and not _equal("band", "slow") and not _equal(True, False)
