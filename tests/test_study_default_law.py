"""The default-law study (apfc.studies.default_law, docs/default-law.md) at a reduced size:
one shipped scenario (the SCARA) with its cycle in half the time over half the amplitude,
one sensing cycle, then the table written into a docs file from the JSON (--from-json). Its
E_A entries are checked against the time mean of |e| (trapezoid rule, docs/method.md §8) of
runs built here by hand, and the table's cells are parsed back against the JSON."""

import copy

import numpy as np
import pytest

from apfc.controllers.variants import scenario_document
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, with_sensing
from apfc.simulation import simulate
from apfc.studies import default_law
from scenario_helpers import docs_table_cells, half_cycle_scara

HALF = 0.5  # the cycle in half the time (1.1 s) over half the amplitude: the same speeds
CYCLES = 1


def time_mean_abs(result) -> np.ndarray:
    """Per joint 1/T int |e_i| dt (docs/method.md §8's E_A), by the trapezoid rule."""
    e, t = np.abs(result.e), result.t
    return ((e[1:] + e[:-1]) / 2 * np.diff(t)[:, None]).sum(axis=0) / (t[-1] - t[0])


@pytest.fixture(scope="module")
def scenario():
    return half_cycle_scara(HALF)


@pytest.fixture(scope="module")
def row(scenario):
    return default_law.measure(scenario, CYCLES)


def test_the_row_has_the_check_the_sensing_runs_the_payload_range_and_identification(row):
    assert row["scenario"] == "paper_scara" and row["nv"] == 4
    assert set(row["check_gains_delay"]["worst"]) == set(default_law.CONTROLLERS)
    assert set(row["sensing"]) == set(default_law.CONTROLLERS)
    assert [p["scale"] for p in row["payload_range"]] == list(default_law.PAYLOAD_SCALES)
    assert all(set(p) == {"scale", "pid", "adaptive"} for p in row["payload_range"])
    assert set(row["identification"]) == set(default_law.IDENTIFY)


def test_the_payload_range_entries_are_the_mean_error_of_the_scaled_runs(scenario, row):
    """The true payload scaled by an event at t = 0; the controllers keep the nominal one."""
    for entry in row["payload_range"][::2]:  # 0x, 1x and 2x
        document = scenario_document(scenario)
        document["payload_events"] = [{"t": 0.0, "mass": entry["scale"] * scenario.payload.mass,
                                       "inertia": entry["scale"] * scenario.payload.inertia}]
        run = Scenario.from_dict(document, source=PAPER_SCARA)
        for controller in ("pid", "adaptive"):
            per_joint = time_mean_abs(simulate(run, controller))
            assert entry[controller]["E_A"] == pytest.approx(per_joint.mean(), rel=1e-12)
            np.testing.assert_allclose(entry[controller]["per_joint_E_A"], per_joint,
                                       rtol=1e-12)


def test_the_sensing_entry_is_one_cycle_under_coarse_sensing_with_a_delay(scenario, row):
    document = copy.deepcopy(scenario_document(scenario))
    document["timing"]["duration"] *= CYCLES
    document["sensing"] = with_sensing(PAPER_SCARA, default_law.SENSING).model_dump(
        exclude_none=True)["sensing"]
    run = simulate(Scenario.from_dict(document, source=PAPER_SCARA), "pid")
    assert row["sensing"]["pid"]["E_A"] == pytest.approx(time_mean_abs(run).mean(), rel=1e-12)


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(default_law.main, default_law.MARKERS, [row], tmp_path)
    assert len(lines) == 3  # header, rule, the one scenario
    cells = lines[2]
    assert len(cells) == 9 and cells[0] == "paper_scara"
    s = row["sensing"]
    assert float(cells[2]) == pytest.approx(s["pid"]["E_A"], rel=5e-3)
    assert float(cells[5]) == pytest.approx(s["adaptive"]["E_A"] / s["pid"]["E_A"], rel=5e-3)
    worst = max(p["adaptive"]["E_A"] / p["pid"]["E_A"] for p in row["payload_range"])
    assert float(cells[6].split()[0]) == pytest.approx(worst, rel=5e-3)
