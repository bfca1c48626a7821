"""A study's results on disk: parts while it runs, one table when it is done.

While a study runs, every finished task is written at once, atomically (a
temporary name renamed into place: nsctrl.io), as ``<out>/parts/runs-<first>-<last>.parquet``,
so memory holds only the tasks in flight and an interrupted or killed study loses at
most the tasks that were running. ``<out>/parts/manifest.json`` names the study
(its fingerprint and size). ``--resume`` reads the run indices of the parts and
runs only the others; a part is either whole or absent, so no run is lost or kept twice.

When every run is in, the parts become ``<out>/results.parquet`` and
``<out>/results.csv`` (one row per run, sorted by run index; same columns), and the
parts are removed.

Columns: ``run``, ``sweep``, ``controller``, the parameters (named by their scenario
field; :mod:`nsctrl.study.design`), ``outcome``, ``rule``, ``reason``, ``t_end_s``, the
numbers behind the outcome (``outcome.envelope_ratio``, ...), the metrics
of metrics.json flattened (``final_joint_error_rad.q1``, ... in order of first
appearance; floats, empty where a run has none) and the ``check.*`` columns
(:data:`nsctrl.study.runner.CHECK_COLUMNS`). Timings are not part of the table
(study.json has them): the same study gives the same table, bit for bit, on any
executor and with any number of workers.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd

from ..spec import ConfigError
from ..io import atomic_path
from .design import DTYPES
from .outcome import OUTCOME_COLUMNS
from .runner import CHECK_COLUMNS, metric_dtype

__all__ = ["PartStore", "FIXED"]

#: Columns of the row around the parameters (dtypes).
FIXED = {"run": "int64", "sweep": "string", "controller": "string"}
OUTCOME = OUTCOME_COLUMNS


class PartStore:
    """The parts of one study in ``<out>/parts``.

    Parameters
    ----------
    out : Path
    prepared : Prepared
    """

    def __init__(self, out: Path, prepared):
        self.out = Path(out)
        self.dir = self.out / "parts"
        self.prepared = prepared
        self.design = prepared.design

    # ---------------------------------------------------------------- opening
    def complete(self) -> bool:
        """Whether ``out`` already holds this study's finished table (and no parts)."""
        try:
            summary = json.loads((self.out / "study.json").read_text())
        except (OSError, ValueError):
            return False
        return (not self.dir.exists() and (self.out / "results.parquet").is_file()
                and summary.get("fingerprint") == self.prepared.fingerprint)

    def results(self) -> pd.DataFrame:
        """The finished table, ``results.parquet``."""
        return pd.read_parquet(self.out / "results.parquet")

    def done(self, resume: bool) -> set[int]:
        """The runs already in the parts; checks, before anything is written, that the
        parts (if any) belong to this study and that ``resume`` is asked for them.

        Raises
        ------
        ConfigError
            The parts are another study's, or they exist and ``resume`` is false.
        """
        manifest = self.dir / "manifest.json"
        if not self.dir.exists():
            return set()
        try:
            fingerprint = json.loads(manifest.read_text())["fingerprint"]
        except (OSError, ValueError, KeyError, TypeError):
            fingerprint = None
        if fingerprint != self.prepared.fingerprint:
            raise ConfigError(str(self.dir), "manifest.json", fingerprint,
                              "these parts are not of this study (or of this nsctrl version): "
                              "remove the folder, or give another --out")
        done = set()
        for part in sorted(self.dir.glob("runs-*.parquet")):
            done.update(pd.read_parquet(part, columns=["run"])["run"].tolist())
        if done and not resume:
            raise ConfigError(str(self.dir), "parts", f"{len(done)} runs",
                              f"an unfinished study of {self.design.total} runs is here: --resume "
                              "finishes it; or remove the folder")
        return done

    def begin(self) -> None:
        """Create the part folder and its manifest (the first thing written)."""
        self.dir.mkdir(parents=True, exist_ok=True)
        manifest = self.dir / "manifest.json"
        if not manifest.exists():
            with atomic_path(manifest) as tmp:
                tmp.write_text(json.dumps({"study": self.prepared.study.name, "runs": self.design.total,
                                           "fingerprint": self.prepared.fingerprint}, indent=1) + "\n")

    # ---------------------------------------------------------------- parts
    def frame(self, task, rows: list[dict]) -> pd.DataFrame:
        """A task's rows as a table: the design's parameters and the workers' results."""
        runs = task.runs
        head = pd.DataFrame({
            "run": pd.array([r.index for r in runs], dtype="int64"),
            "sweep": pd.array([r.sweep for r in runs], dtype="string"),
            "controller": pd.array([r.controller for r in runs], dtype="string"),
            **{c: pd.array([r.params[c] for r in runs], dtype=DTYPES[self.design.kinds[c]])
               for c in self.design.columns},
        })
        body = pd.DataFrame(rows)
        if body["run"].tolist() != head["run"].tolist():
            raise RuntimeError(f"task {task.start}-{task.stop - 1} came back with other runs")
        body = body.drop(columns="run")
        for column in body.columns:
            body[column] = body[column].astype(OUTCOME.get(column) or CHECK_COLUMNS.get(column)
                                               or metric_dtype(column))
        return pd.concat([head, body], axis=1)

    def write(self, task, rows: list[dict]) -> None:
        """Write a finished task's part (atomically)."""
        path = self.dir / f"runs-{task.start:09d}-{task.stop - 1:09d}.parquet"
        with atomic_path(path) as tmp:
            self.frame(task, rows).to_parquet(tmp, index=False)

    # ---------------------------------------------------------------- the table
    def table(self) -> pd.DataFrame:
        """All parts as one table, sorted by run; every run exactly once.

        Raises
        ------
        RuntimeError
            If a run is missing or appears twice.
        """
        parts = sorted(self.dir.glob("runs-*.parquet"))
        frames = [pd.read_parquet(p) for p in parts]
        df = pd.concat(frames, ignore_index=True, sort=False) if frames else pd.DataFrame()
        runs = df["run"].tolist() if len(df) else []
        if sorted(runs) != list(range(self.design.total)):
            missing = self.design.total - len(set(runs))
            raise RuntimeError(f"the parts hold {len(runs)} rows for {self.design.total} runs "
                               f"({missing} missing, {len(runs) - len(set(runs))} twice)")
        df = df.sort_values("run", kind="stable", ignore_index=True)
        head = [*FIXED, *self.design.columns, *OUTCOME]
        metrics = [c for c in df.columns if c not in head and c not in CHECK_COLUMNS]
        checks = [c for c in CHECK_COLUMNS if c in df.columns]
        return df[head + metrics + checks]

    def finish(self, df: pd.DataFrame) -> None:
        """``results.parquet`` and ``results.csv`` (atomically), then remove the parts."""
        with atomic_path(self.out / "results.parquet") as tmp:
            df.to_parquet(tmp, index=False)
        with atomic_path(self.out / "results.csv") as tmp:
            df.to_csv(tmp, index=False)
        shutil.rmtree(self.dir, ignore_errors=True)
