"""recommended_drift against the default law (apfc.studies.drift_variant,
docs/default-law.md) at a reduced size: the SCARA with its cycle in half the time over half
the amplitude, one sensing cycle and 35 s of the soak. The variant differs from the default
everywhere (its hold and its separation act without events), and the table's cells read
back against the JSON."""

import pytest

from apfc.studies import drift_variant
from scenario_helpers import (assert_another_run_without_events, assert_comparison_cells,
                              comparison_through_an_event, docs_table_cells)

KEY = drift_variant.DRIFT.key


@pytest.fixture(scope="module")
def row():
    return comparison_through_an_event(drift_variant.DRIFT)


def test_the_variant_is_another_run_even_without_events(row):
    assert_another_run_without_events(row, KEY)


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(drift_variant.main, drift_variant.MARKERS, [row], tmp_path)
    assert len(lines) == 3 and "drift / default" in lines[0][1]
    assert_comparison_cells(lines[2], row["variants"][KEY], row["variants"]["recommended"])
