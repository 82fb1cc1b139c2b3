"""The reference as the composite regression's instrument against the default law
(apfc.studies.composite_instrument, docs/default-law.md) at a reduced size: the SCARA with
its cycle in half the time over half the amplitude, one sensing cycle and 35 s of the soak.
Z differs from W wherever the arm is off its reference, so every run differs from the
default's, and the table's cells read back against the JSON."""

import pytest

from apfc.studies import composite_instrument
from scenario_helpers import (assert_another_run_without_events, assert_comparison_cells,
                              comparison_through_an_event, docs_table_cells)

KEY = composite_instrument.INSTRUMENT.key


@pytest.fixture(scope="module")
def row():
    return comparison_through_an_event(composite_instrument.INSTRUMENT)


def test_the_instrument_is_another_run_even_without_events(row):
    assert_another_run_without_events(row, KEY)


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(composite_instrument.main, composite_instrument.MARKERS, [row],
                             tmp_path)
    assert len(lines) == 3 and "instrument / default" in lines[0][1]
    assert_comparison_cells(lines[2], row["variants"][KEY], row["variants"]["recommended"])
