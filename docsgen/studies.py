"""The shipped studies' claims, generated from their committed tables.

Running the three shipped studies takes minutes (2,082 runs), so the docs' study blocks
are written from the studies' result tables kept in :data:`DATA`
(``docs/data/<study>.parquet``, each the ``results.parquet`` of ``python -m nsctrl.study
<study>``), not from a run per check. ``python -m docsgen --studies`` runs the studies
anew, replaces those tables and the studies' figures in docs/img, then writes the
blocks; tests/test_docs_studies.py re-runs a sample of every study's rows with the code
as it is and compares them with the committed tables, so a table that no longer follows
from the code fails the suite.

The words each block uses (outcome classes, the edge of a map, medians and worst runs)
are defined in docs/studies.md.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from functools import cache
from pathlib import Path

import pandas as pd

from nsctrl.study.outcome import OUTCOMES

ROOT = Path(__file__).resolve().parents[1]

#: Where the shipped studies' result tables are kept.
DATA = ROOT / "docs" / "data"

#: The shipped studies whose claims the docs make, and their figures: the study's
#: ``<out>/<name>.png`` -> docs/img/<file>.
STUDIES = {
    "stability-map": {"gains-map": "stability-map-gains.png", "observer-map": "stability-map-observer.png"},
    "robustness": {"outcomes": "robustness-outcomes.png", "errors": "robustness-errors.png"},
    "panda-robustness": {"outcomes": "robustness-panda-outcomes.png", "errors": "robustness-panda-errors.png"},
}



@cache
def results(study: str) -> pd.DataFrame:
    """The committed result table of ``study`` (a row per run, in run order)."""
    path = DATA / f"{study}.parquet"
    if not path.is_file():
        raise FileNotFoundError(f"{path.relative_to(ROOT)}: missing; python -m docsgen --studies writes it")
    return pd.read_parquet(path)


def value(v: float) -> str:
    """A grid value to three significant digits (``56.2``, ``178``, ``17800``)."""
    return f"{float(f'{v:.3g}'):g}"


def counts(rows: pd.DataFrame) -> str:
    """``282 settled, 72 converging, 58 unstable, 166 diverged`` (classes with no run left out)."""
    n = rows["outcome"].value_counts()
    return ", ".join(f"{n[k]} {k}" for k in OUTCOMES if n.get(k, 0))


def refresh(studies=tuple(STUDIES), log=sys.stderr) -> list[Path]:
    """Run ``studies`` anew (``python -m nsctrl.study NAME``, all cores) and replace their
    committed tables in :data:`DATA` and their figures in docs/img; the files written.
    A study that fails leaves every committed file as it was."""
    written = []
    with tempfile.TemporaryDirectory(prefix="docsgen-studies-") as tmp:
        for study in studies:
            out = Path(tmp) / study
            print(f"docsgen: running the study {study} (minutes)", file=log, flush=True)
            subprocess.run([sys.executable, "-m", "nsctrl.study", study, "--out", str(out)], check=True)
        DATA.mkdir(parents=True, exist_ok=True)
        for study in studies:
            out = Path(tmp) / study
            pairs = [(out / "results.parquet", DATA / f"{study}.parquet")]
            pairs += [(out / f"{name}.png", ROOT / "docs" / "img" / file)
                      for name, file in STUDIES[study].items()]
            for src, dst in pairs:
                shutil.copyfile(src, dst)
                written.append(dst)
    results.cache_clear()
    return written
