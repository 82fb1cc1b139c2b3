"""The composite filter's signals between samples against the default law
(apfc.studies.signal_hold, docs/default-law.md) at a reduced size: the SCARA with its cycle
in half the time over half the amplitude, one sensing cycle and a soak of two cycles. The
candidate is the default law with `composite_signal_hold = "first_order"` in the scenario's
own table; its entries are checked against the default law's registry entry run on that
table, and the table's cells are parsed back against the JSON."""

import pytest

from apfc.controllers.variants import scenario_document
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import separation, signal_hold
from apfc.studies.default_law import repeated
from scenario_helpers import assert_comparison_cells, docs_table_cells, half_cycle_scara

HALF = 0.5
KEY = signal_hold.FIRST_ORDER_HOLD.key


@pytest.fixture(scope="module")
def scenario():
    return half_cycle_scara(HALF)


@pytest.fixture(scope="module")
def row(scenario):
    return separation.measure(scenario, cycles=1, soak_hours=2 * 1.1 / 3600,
                              candidate=signal_hold.FIRST_ORDER_HOLD)


def test_with_fields_sets_the_one_field_and_nothing_else(scenario):
    changed = separation.with_fields(scenario, signal_hold.FIRST_ORDER_HOLD.fields)
    a, b = scenario_document(scenario), scenario_document(changed)
    assert b["controllers"]["adaptive"].pop("composite_signal_hold") == "first_order"
    a["controllers"]["adaptive"].pop("composite_signal_hold", None)
    assert a == b


def test_the_identification_is_the_default_law_with_the_field_in_its_table(scenario, row):
    # the study runs the variant "recommended" through soak.identification; here the
    # default law's registry entry ("adaptive") on the table that sets the field
    document = repeated(scenario_document(scenario), 2)
    document["controllers"]["adaptive"]["composite_signal_hold"] = "first_order"
    final = simulate(Scenario.from_dict(document, source=PAPER_SCARA),
                     "adaptive").metrics["final_estimates"]
    entry = row["variants"][KEY]["identification"]
    assert entry["m_error"] == final["m"] / scenario.payload.mass - 1
    assert entry["I_error"] == final["I"] / scenario.payload.inertia - 1
    # the field reaches the law: the default's own entry differs
    assert row["variants"]["recommended"]["identification"]["m_error"] != entry["m_error"]


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(signal_hold.main, signal_hold.MARKERS, [row], tmp_path)
    assert len(lines) == 3 and "first-order hold / default" in lines[0][1]
    cells = lines[2]
    assert_comparison_cells(cells, row["variants"][KEY], row["variants"]["recommended"])
