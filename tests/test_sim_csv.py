"""The CSV of ``python -m nsctrl.sim``: written for short recordings or on request, the
.npz always (issue 19: writing a long run must not cost more than simulating it)."""

import dataclasses

import numpy as np

from nsctrl import load_scenario, simulate
from nsctrl import sim as cli


def test_want_csv_by_choice_and_rows():
    assert cli.want_csv("auto", cli.CSV_AUTO_ROWS) and not cli.want_csv("auto", cli.CSV_AUTO_ROWS + 1)
    assert cli.want_csv("yes", 10 * cli.CSV_AUTO_ROWS) and not cli.want_csv("no", 1)


def test_save_result_csv_choice(tmp_path, monkeypatch, capsys):
    sc = dataclasses.replace(load_scenario("paper", controller="pid"), duration=0.05)
    res = simulate(sc)
    cli.save_result(res, tmp_path / "no", "no")
    assert (tmp_path / "no" / "pid.npz").exists() and not (tmp_path / "no" / "pid.csv").exists()
    cli.save_result(res, tmp_path / "yes", "yes")
    rows = np.loadtxt(tmp_path / "yes" / "pid.csv", delimiter=",", skiprows=1)
    with np.load(tmp_path / "yes" / "pid.npz") as z:
        assert np.array_equal(rows[:, 0], z["t"])  # %.17g round-trips: exact
    monkeypatch.setattr(cli, "CSV_AUTO_ROWS", len(res.t) - 1)
    cli.save_result(res, tmp_path / "auto", "auto")
    assert not (tmp_path / "auto" / "pid.csv").exists()
    assert "pid.csv not written" in capsys.readouterr().out


def test_a_csv_of_no_rows_is_its_header():
    """A run that ended before its first row (a robot lost at the first cycle) still writes
    its CSV: the header, no rows (io.write_csv takes each width from the shape)."""
    import tempfile
    from pathlib import Path

    from nsctrl.io import write_csv

    path = Path(tempfile.mkdtemp()) / "empty.csv"
    write_csv(path, {"t": np.zeros(0), "q": np.zeros((0, 3))})
    assert path.read_text().splitlines() == ["t,q1,q2,q3"]
