"""Studies on a real Dask cluster: a scheduler and two workers started by the fixture as
processes on 127.0.0.1 with the ``dask`` command line (``dask scheduler``, ``dask
worker``), and torn down afterwards. The table must equal the local executor's bit
for bit, also when a worker is killed (SIGKILL) during the study."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from nsctrl.study import run

from ci_policy import require  # noqa: E402

distributed = require("distributed", part="Dask (dask[distributed])")

STUDY = """
scenario = "paper"
controllers = ["pid", "nso"]
task_periods = 10000

[set]
duration = 0.5

[sweeps.a]
axes = [
  { field = "dob.g_dis", grid = { start = 100.0, stop = 900.0, num = 9 } },
  { fields = ["controllers.pid.K_P[0]", "controllers.pid.K_P[3]"], values = [500.0, 1000.0] },
]

[sweeps.mc]
draws = 6
axes = [{ field = "work.K_D[1]", normal = { mean = 60.0, std = 5.0 } }]
"""
RUNS = 9 * 2 * 2 + 6 * 2


def dask_command() -> str:
    exe = Path(sys.executable).with_name("dask")
    found = str(exe) if exe.exists() else shutil.which("dask")
    if found is None:
        pytest.fail("the dask command line is not installed (pip install 'nsctrl[study]')")
    return found


class Cluster:
    """A scheduler and workers as processes of their own, on 127.0.0.1."""

    def __init__(self, tmp: Path, workers: int = 2):
        self.tmp, self.logs, self.workers = tmp, [], []
        self.file = tmp / "scheduler.json"
        # every server on the loopback: the HTTP servers too (they bind 0.0.0.0 by default)
        self.scheduler = self._start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0",
                                     "--no-dashboard", "--dashboard-address", "127.0.0.1:0",
                                     "--scheduler-file", str(self.file))
        deadline = time.monotonic() + 60
        while True:  # the file appears before it is completely written: wait until it parses
            assert self.scheduler.poll() is None, self.log("scheduler")
            assert time.monotonic() < deadline, "the scheduler did not start"
            try:
                self.address = json.loads(self.file.read_text())["address"]
                break
            except (FileNotFoundError, json.JSONDecodeError, KeyError):
                time.sleep(0.05)
        for i in range(workers):
            self.add_worker(f"w{i}")
        self.wait_for_workers(workers)

    def _start(self, name: str, *args) -> subprocess.Popen:
        log = open(self.tmp / f"{name}.log", "w")
        self.logs.append(log)
        return subprocess.Popen([dask_command(), *args], stdout=log, stderr=subprocess.STDOUT,
                                cwd=self.tmp, env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def add_worker(self, name: str) -> subprocess.Popen:
        proc = self._start(name, "worker", "--scheduler-file", str(self.file), "--host", "127.0.0.1",
                           "--nthreads", "1", "--no-nanny", "--no-dashboard",
                           "--dashboard-address", "127.0.0.1:0", "--name", name,
                           "--death-timeout", "60")
        self.workers.append(proc)
        return proc

    def wait_for_workers(self, count: int) -> None:
        with distributed.Client(self.address, timeout=30) as client:
            client.wait_for_workers(count, timeout=120)

    def log(self, name: str) -> str:
        return (self.tmp / f"{name}.log").read_text()

    def close(self) -> None:
        for proc in [*self.workers, self.scheduler]:
            if proc.poll() is None:
                proc.terminate()
        for proc in [*self.workers, self.scheduler]:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=30)
        for log in self.logs:
            log.close()


@contextlib.contextmanager
def running_cluster(folder: Path):
    c = Cluster(folder)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """Shared by the tests that leave it as it was."""
    with running_cluster(tmp_path_factory.mktemp("cluster")) as c:
        yield c


@pytest.fixture
def fresh_cluster(tmp_path_factory):
    """One of its own, for a test that kills a worker."""
    with running_cluster(tmp_path_factory.mktemp("cluster")) as c:
        yield c


@pytest.fixture
def study_file(tmp_path) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    return path


@pytest.fixture
def local_table(study_file, tmp_path):
    return run(study_file, out=tmp_path / "local", workers=2), tmp_path / "local"


def same_files(a: Path, b: Path) -> None:
    for name in ("results.parquet", "results.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def cli(*args, cwd) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "nsctrl.study", *map(str, args)], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_cli_on_a_running_cluster_equals_the_local_run(cluster, study_file, local_table, tmp_path):
    table, local = local_table
    out = tmp_path / "dask"
    proc = cli(study_file, "--scheduler", cluster.address, "--out", out, "--no-plots", "--quiet",
               cwd=tmp_path)
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert f"dask, 2 workers, {cluster.address}" in stdout
    same_files(local, out)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "results.parquet"), table, check_exact=True)
    summary = json.loads((out / "study.json").read_text())
    assert summary["executor"]["kind"] == "dask" and summary["executor"]["scheduler"] == cluster.address
    assert len(table) == RUNS and (table["outcome"] == "diverged").any()


def test_python_api_with_a_client_leaves_it_open(cluster, study_file, local_table):
    table, _ = local_table
    with distributed.Client(cluster.address, timeout=30) as client:
        got = run(study_file, client=client)
        pd.testing.assert_frame_equal(got, table, check_exact=True)
        assert client.status == "running" and client.submit(sum, [1, 2]).result() == 3


def test_a_worker_killed_during_the_study_the_study_completes_and_is_equal(fresh_cluster, study_file,
                                                                           local_table, tmp_path):
    cluster = fresh_cluster
    table, local = local_table
    out = tmp_path / "killed"
    proc = cli(study_file, "--scheduler", cluster.address, "--out", out, "--no-plots", "--quiet",
               cwd=tmp_path)
    deadline = time.monotonic() + 120
    while not list((out / "parts").glob("runs-*.parquet")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no part appeared"
        time.sleep(0.01)
    victim = cluster.workers[0]
    with distributed.Client(cluster.address, timeout=30) as client:
        # kill it while the scheduler has a study task on it (else nothing is lost to rerun)
        address = next(a for a, w in client.scheduler_info()["workers"].items() if w["name"] == "w0")
        while not client.processing(workers=[address]).get(address):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the victim never had a task"
            time.sleep(0.005)
        os.kill(victim.pid, signal.SIGKILL)
    assert victim.wait(timeout=30) == -signal.SIGKILL
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    done = pd.read_parquet(out / "results.parquet")
    assert done["run"].tolist() == list(range(RUNS))
    same_files(local, out)
    with distributed.Client(cluster.address, timeout=30) as client:  # the other worker did the rest
        assert [w["name"] for w in client.scheduler_info()["workers"].values()] == ["w1"]
        # a task was lost with the worker and run again: the scheduler sent it to processing
        # twice (its transition log keeps every key's story)
        assert client.run_on_scheduler(rerun_tasks()) >= 1


def rerun_tasks():
    """A function for the scheduler: how many of the study's tasks went to ``processing`` more
    than once. Made here (a closure) so that it is pickled by value: the scheduler's process
    cannot import this test module."""
    def count(dask_scheduler) -> int:
        from collections import Counter

        sent = Counter(t.key for t in dask_scheduler.transition_log
                       if t.finish == "processing" and str(t.key).startswith("nsctrl-study-"))
        return sum(1 for n in sent.values() if n > 1)

    return count


def test_scheduler_local_starts_and_closes_a_local_cluster(study_file, local_table, tmp_path):
    table, local = local_table
    got = run(study_file, out=tmp_path / "lc", scheduler="local", workers=2)
    pd.testing.assert_frame_equal(got, table, check_exact=True)
    same_files(local, tmp_path / "lc")
    assert got.attrs["study"]["executor"]["workers"] == 2
