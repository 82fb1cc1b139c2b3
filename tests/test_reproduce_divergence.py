"""`apfc reproduce` and apfc.studies.calibration_report go on past a diverging controller: the
diverged one is named and marked in the table, the JSON and the figures, the others run."""

import json
import runpy
import sys
from pathlib import Path

import pytest

from apfc.cli import main
from scenario_helpers import doc, write  # noqa: F401 (doc is a fixture)

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def pid_diverges(tmp_path, doc):
    # Kd = 1e7 at 1 kHz: the PID's derivative loop is far beyond its discrete stability
    # limit (as in test_scenario_divergence); the other controllers do not use Kd.
    doc["controllers"]["pid"]["Kd"] = 1e7
    doc["timing"]["duration"] = 0.2
    return write(tmp_path, doc)


@pytest.mark.slow
def test_reproduce_marks_the_diverged_controller_and_runs_the_others(tmp_path, pid_diverges,
                                                                     capsys):
    out = tmp_path / "out"
    assert main(["reproduce", "--scenario", str(pid_diverges), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    document = json.loads((out / "reproduce.json").read_text())
    pid = document["controllers"]["pid"]
    assert pid["diverged"] is True and pid["E_A"] is None
    assert "t = " in pid["message"] and "joint" in pid["message"]
    for name in ("model_based", "adaptive_paper", "adaptive_robust"):
        entry = document["controllers"][name]
        assert entry["diverged"] is False and entry["E_A"] > 0
        assert entry["ratio_to_pid"] is None  # no PID run to compare with
        assert (out / "runs" / f"{document['scenario']}_{name}_pinocchio.npz").exists()
    assert not (out / "runs" / f"{document['scenario']}_pid_pinocchio.npz").exists()
    pid_row = next(line for line in table.splitlines() if line.startswith("PID "))
    assert "DIVERGED" in pid_row
    assert "PID diverged: " in table
    # The figure names the diverged controller (its legend, in the SVG's text).
    svg = (out / "fig2_tracking_errors.svg").read_text()
    assert "DIVERGED" in svg


def test_calibration_report_names_a_diverged_run_without_a_traceback(pid_diverges, capsys,
                                                                     monkeypatch):
    monkeypatch.setattr(sys, "argv", ["calibration_report.py", str(pid_diverges)])
    with pytest.raises(SystemExit) as stop:
        runpy.run_module("apfc.studies.calibration_report", run_name="__main__")
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert "pid: diverged" in out and "adaptive_paper" in out


def test_calibration_report_reports_a_bad_file_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["calibration_report.py", str(tmp_path / "none.toml")])
    with pytest.raises(SystemExit) as stop:
        runpy.run_module("apfc.studies.calibration_report", run_name="__main__")
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and len(err.strip().splitlines()) == 1
