"""The docs/soak.md tables (apfc.studies.soak_doc_tables) at a reduced size: the rows made
from the soak.json of a two-cycle `apfc soak` of the SCARA (PID and recommended), and the
--identify table for one variant. Cells are parsed back against the JSON, the TV/PID cell
against the applied torque of the same soaks run through apfc.simulate, and the --identify
E_A against numpy's mean |e| of the variant's run."""

import json

import numpy as np
import pytest

from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import soak, soak_doc_tables

HOURS = 4.4 / 3600.0  # two cycles
SENSING = "coarse"
COLUMNS = 13  # the header of docs/soak.md's soak table


@pytest.fixture(scope="module")
def soak_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("soak")
    assert main(["soak", str(PAPER_SCARA), "--hours", repr(HOURS), "--sensing", SENSING,
                 "--controllers", "pid,recommended", "--out", str(out)]) == 0
    return out / "soak.json"


def cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_a_row_per_soaked_controller_with_every_column(soak_json):
    lines = soak_doc_tables.rows(soak_json)
    document = json.loads(soak_json.read_text())
    assert len(lines) == len(document["rows"]) == 2
    table = [cells(line) for line in lines]
    assert all(len(row) == COLUMNS for row in table)
    assert [row[0] for row in table] == [f"paper_scara, {SENSING}", ""]
    assert [row[1] for row in table] == ["PID", "recommended"]
    assert [row[-1] for row in table] == ["ok", "ok"]
    for row, r in zip(table, document["rows"]):
        assert float(row[2]) == pytest.approx(r["E_A_mean"], rel=5e-3)
    assert table[0][6:10] == ["-", "-", "-", "-"]  # the PID has no estimates
    assert float(table[1][6]) == pytest.approx(document["rows"][1]["largest"]["m"], rel=5e-3)


def test_the_tv_over_pid_cell_is_the_applied_torques_variation_ratio(soak_json):
    scenario = Scenario.from_toml(PAPER_SCARA)
    tau_max = np.asarray(json.loads(soak_json.read_text())["tau_max"])
    variation = {}
    for controller, law in (("pid", "pid"), ("recommended", "adaptive_paper")):
        run = simulate(soak.soak_scenario(scenario, controller, SENSING, HOURS, tau_max), law)
        variation[controller] = np.abs(np.diff(run.tau_applied, axis=0)).sum()
    table = [cells(line) for line in soak_doc_tables.rows(soak_json)]
    assert float(table[0][5]) == 1.0
    assert float(table[1][5]) == pytest.approx(variation["recommended"] / variation["pid"],
                                               rel=5e-3)


def test_the_identify_row_has_the_variants_E_A_and_payload_errors():
    [line] = soak_doc_tables.identify_rows([str(PAPER_SCARA)], ["recommended"])
    row = cells(line)
    assert row[:2] == ["paper_scara", "recommended"]
    scenario = Scenario.from_toml(PAPER_SCARA)
    run = simulate(soak.variant_scenario(scenario, "recommended", "ideal"), "adaptive_paper")
    assert float(row[2]) == pytest.approx(np.abs(run.e).mean(), rel=5e-3)
    for cell in row[3:5]:
        number, unit = cell.split()[:2]
        assert unit == "%" and abs(float(number)) < 100


def test_by_default_every_adaptive_variant_and_no_baseline_is_identified(monkeypatch):
    called = []
    monkeypatch.setattr(soak, "identification",
                        lambda scenario, variant: called.append(variant) or
                        {"I": 1.0, "m_error": 0.0, "I_error": 0.0})
    monkeypatch.setattr(soak, "ideal_run", lambda scenario, variant: 1e-3)
    assert len(soak_doc_tables.identify_rows([str(PAPER_SCARA)])) == len(called)
    assert tuple(called) == soak.variants.NAMES


def test_the_status_cell_is_the_runs_status(soak_json, tmp_path):
    """A finished run that lost tracking says so in its row (it said "ok" before: only a
    divergence changed the cell); a diverged one gives its time."""
    document = json.loads(soak_json.read_text())
    document["rows"][1]["status"] = "tracking_lost"
    document["rows"][0]["diverged_at"] = 12.5
    edited = tmp_path / "soak.json"
    edited.write_text(json.dumps(document))
    table = [cells(line) for line in soak_doc_tables.rows(edited)]
    assert [row[-1] for row in table] == ["diverged at 12.5 s", "tracking_lost"]


def test_the_command_names_a_missing_file_in_one_line(capsys):
    assert soak_doc_tables.main(["no-such-soak.json"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "no-such-soak.json" in err
