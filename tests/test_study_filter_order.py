"""The second-order composite filter against the default law (apfc.studies.filter_order,
docs/default-law.md) at a reduced size: the SCARA with its cycle in half the time over half
the amplitude, one sensing cycle and 35 s of the soak. The filter acts without events, so
every run differs from the default's, and the table's cells read back against the JSON."""

import pytest

from apfc.studies import filter_order
from scenario_helpers import (assert_another_run_without_events, assert_comparison_cells,
                              comparison_through_an_event, docs_table_cells)

KEY = filter_order.SECOND_ORDER.key


@pytest.fixture(scope="module")
def row():
    return comparison_through_an_event(filter_order.SECOND_ORDER)


def test_the_second_order_filter_is_another_run_even_without_events(row):
    assert_another_run_without_events(row, KEY)


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(filter_order.main, filter_order.MARKERS, [row], tmp_path)
    assert len(lines) == 3 and "second order / default" in lines[0][1]
    assert_comparison_cells(lines[2], row["variants"][KEY], row["variants"]["recommended"])
