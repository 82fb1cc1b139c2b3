"""The time-scale separation study (apfc.studies.separation, docs/default-law.md) at a
reduced size: the SCARA with its cycle in half the time over half the amplitude, one
sensing cycle and a soak of two cycles. The separated variant's entries are checked against
runs built another way: the default law with the scenario's own table setting
composite_friction_forgetting (a tunable field, docs/method.md §9.6), which must be the
same law bit for bit; and the table's cells are parsed back against the JSON."""


import pytest

from apfc.controllers.variants import FRICTION_FORGETTING, scenario_document, sensing_spec
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import separation, soak
from apfc.studies.default_law import repeated
from scenario_helpers import assert_comparison_cells, docs_table_cells, half_cycle_scara

HALF = 0.5


@pytest.fixture(scope="module")
def scenario():
    return half_cycle_scara(HALF)


@pytest.fixture(scope="module")
def row(scenario):
    return separation.measure(scenario, cycles=1, soak_hours=2 * 1.1 / 3600)


def _with_own_field(scenario, document=None):
    """The scenario (or `document`) with [controllers.adaptive] setting the separated
    variant's one field for the default law."""
    document = document or scenario_document(scenario)
    document["controllers"]["adaptive"]["composite_friction_forgetting"] = FRICTION_FORGETTING
    return Scenario.from_dict(document, source=PAPER_SCARA)


def test_the_separated_identification_is_the_default_law_with_the_field_set(scenario, row):
    entry = row["variants"]["recommended_separated"]["identification"]
    document = repeated(scenario_document(scenario), 2)
    run = simulate(_with_own_field(scenario, document), "adaptive")
    final = run.metrics["final_estimates"]
    assert entry["m_error"] == final["m"] / scenario.payload.mass - 1
    assert entry["I_error"] == final["I"] / scenario.payload.inertia - 1
    # and the field changes the law: the default's own entry differs
    assert row["variants"]["recommended"]["identification"]["m_error"] != entry["m_error"]


def test_the_sensing_entries_are_the_default_law_under_coarse_sensing(scenario, row):
    document = repeated(scenario_document(scenario), 1)
    document["sensing"] = sensing_spec(scenario, separation.SENSING)
    plain = simulate(Scenario.from_dict(document, source=PAPER_SCARA), "adaptive")
    separated = simulate(_with_own_field(scenario, document), "adaptive")
    assert row["variants"]["recommended"]["sensing"]["E_A"] == plain.metrics["E_A"]
    assert row["variants"]["recommended_separated"]["sensing"]["E_A"] == \
        separated.metrics["E_A"]


def test_the_soak_entry_is_the_soaks_own(scenario, row):
    tau_max = soak.torque_limits(scenario)
    again = soak.soak(scenario, "recommended_separated", separation.SENSING, 2 * 1.1 / 3600,
                      tau_max).summary()
    assert row["variants"]["recommended_separated"]["soak"]["E_A_mean"] == again["E_A_mean"]


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(separation.main, separation.MARKERS, [row], tmp_path)
    assert len(lines) == 3  # header, rule, the one scenario
    cells = lines[2]
    assert cells[0] == "paper_scara"
    assert_comparison_cells(cells, row["variants"]["recommended_separated"],
                            row["variants"]["recommended"])
