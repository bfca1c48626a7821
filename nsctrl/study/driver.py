"""Running a study: prepare and validate, run the missing tasks on an executor,
write their parts as they arrive, and assemble the table, study.json and the figures."""

from __future__ import annotations

import json
import platform
import shutil
import sys
import tempfile
import time
from collections import Counter
from importlib import metadata
from pathlib import Path

from ..io import write_json
from .executors import DaskExecutor, LocalExecutor, tasks
from .plan import prepare
from .spec import Study, load_study
from .store import PartStore

__all__ = ["run", "executor_for"]


def executor_for(client=None, scheduler: str | None = None, workers: int | None = None):
    """The executor of a ``client``, a ``scheduler`` address (``tcp://HOST:PORT`` or
    ``local``) or, without either, all local cores (``workers`` of them)."""
    if client is not None or scheduler is not None:
        return DaskExecutor(scheduler, workers, client)
    return LocalExecutor(workers)


def _versions() -> dict:
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for name in ("nsctrl", "numpy", "casadi", "pandas", "pyarrow", "matplotlib", "dask", "distributed"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def run(study, client=None, *, out=None, scheduler: str | None = None, workers: int | None = None,
        resume: bool = False, progress: bool = False, plots: bool = False, fmt: str = "png"):
    """Run a study; return its table (one row per run, sorted by run index).

    Parameters
    ----------
    study : str, os.PathLike or Study
        A shipped study's name (``"stability-map"``), a study file, or a loaded Study.
    client : distributed.Client, optional
        Run the tasks on this Dask cluster (the client is left open).
    out : path, optional
        Write ``results.parquet``, ``results.csv``, ``study.json`` (and with ``plots``
        the figures) there; the parts of an unfinished study are kept there too. Default:
        a temporary folder, removed afterwards (only the returned table remains).
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` (a running Dask scheduler) or ``"local"`` (a LocalCluster
        of ``workers`` processes, started and closed here); ignored with ``client``.
    workers : int, optional
        Worker processes of the local executor or of ``scheduler="local"`` (default:
        the cores).
    resume : bool
        Finish the study whose parts are in ``out`` (only the missing runs).
    progress : bool
        A progress bar on stderr.
    plots : bool
        Write the study's figures (format ``fmt``: png or pdf) into ``out``.

    Returns
    -------
    pandas.DataFrame
        Its ``attrs["study"]`` holds what study.json holds (counts, executor, timings).

    Raises
    ------
    ConfigError
        A bad study file, a value a scenario rejects, or parts in ``out`` that are not
        this study's (or not asked to be resumed): nothing is written.
    ValueError
        A bad executor choice, or a Dask scheduler that cannot be reached.
    StudyFailed
        Tasks that kept losing their workers, or an error in a worker.
    """
    t0 = time.perf_counter()
    study = study if isinstance(study, Study) else load_study(study)
    prepared = prepare(study)
    t_prepared = time.perf_counter()
    scratch = None if out is not None else tempfile.mkdtemp(prefix="nsctrl-study-")
    store = PartStore(Path(out if out is not None else scratch), prepared)
    try:
        if resume and store.complete():  # nothing to run
            table = store.results()
            summary = read_summary(store.out)
            summary["this_session"] = {"runs": 0, "already_done": len(table), "tasks": 0}
            table.attrs["study"] = summary
            return table
        done = store.done(resume)
        executor = executor_for(client, scheduler, workers)
        t_started = time.perf_counter()
        try:
            stats = _execute(prepared, store, executor, done, progress)
        except BaseException:
            executor.close(now=True)
            raise
        executor.close()
        t_ran = time.perf_counter()
        table = store.table()
        store.finish(table)
        figures = []
        if plots:
            from .figures import save_figures

            figures = [p.name for p in save_figures(prepared, table, store.out, fmt)]
        t_end = time.perf_counter()
        run_s = t_ran - t_started
        stats["timings"] = {
            "prepare_s": t_prepared - t0, "executor_start_s": t_started - t_prepared, "run_s": run_s,
            "assemble_s": t_end - t_ran, "total_s": t_end - t0, "worker_busy_s": stats.pop("busy"),
            "runs_per_s": stats["this_session"]["runs"] / run_s if run_s > 0 else None,
            "periods_per_s": stats.pop("periods") / run_s if run_s > 0 else None}
        summary = {
            "study": study.name, "description": study.description, "file": study.path,
            "scenario": prepared.scenario, "fingerprint": prepared.fingerprint,
            "runs": prepared.design.total, "periods": int(prepared.periods.sum()),
            "outcomes": dict(Counter(table["outcome"].tolist())), "columns": list(table.columns),
            **stats, "versions": _versions(), "argv": sys.argv, "figures": figures,
            "study_file": study.text}
        write_json(store.out / "study.json", summary)
        table.attrs["study"] = summary  # after the files: pandas would write attrs into parquet
        return table
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _execute(prepared, store: PartStore, executor, done: set, progress: bool) -> dict:
    """Run the missing runs, writing each task's part as it arrives; counts and times."""
    from ..progress import ProgressBar

    missing = [i for i in range(prepared.design.total) if i not in done]
    store.begin()
    bar = (ProgressBar(len(missing), int(prepared.periods[missing].sum()), label="study", unit="runs",
                     failed="diverged", item_rate=True) if progress else None)
    count = periods = failed = n_tasks = 0
    busy = 0.0
    if bar:
        bar.update(0, 0, 0)
    try:
        batches = tasks(prepared, missing, executor.slots)
        for task, (rows, seconds) in executor.run(prepared.base, batches, prepared.robots):
            store.write(task, rows)
            n_tasks += 1
            count += len(rows)
            periods += int(prepared.periods[task.start:task.stop].sum())
            failed += sum(r["outcome"] in ("diverged", "stopped") for r in rows)
            busy += seconds
            if bar:
                bar.update(count, periods, failed)
    finally:
        if bar:
            bar.close()
    return {"this_session": {"runs": count, "already_done": len(done), "tasks": n_tasks},
            "executor": executor.describe(), "busy": busy, "periods": periods}


def read_summary(out) -> dict:
    """``<out>/study.json``."""
    return json.loads((Path(out) / "study.json").read_text())
