"""The payload restart against the default law (apfc.studies.payload_restart,
docs/default-law.md) at a reduced size: the SCARA with its cycle in half the time over half
the amplitude, one sensing cycle and 35 s of the soak. Without payload events the
restart never acts, so the identification and the sensing runs are the default's bit for
bit; the soak's events make it act; and the table's cells read back against the JSON."""

import pytest

from apfc.studies import payload_restart
from scenario_helpers import (assert_comparison_cells, comparison_through_an_event,
                              docs_table_cells)

KEY = payload_restart.RESTART.key


@pytest.fixture(scope="module")
def row():
    return comparison_through_an_event(payload_restart.RESTART)


def test_without_events_the_restart_is_the_default_law_bit_for_bit(row):
    restarted, plain = row["variants"][KEY], row["variants"]["recommended"]
    assert restarted["identification"] == plain["identification"]
    assert restarted["sensing"] == plain["sensing"]


def test_the_soak_s_events_make_it_act(row):
    restarted, plain = row["variants"][KEY], row["variants"]["recommended"]
    assert restarted["soak"]["E_A_mean"] != plain["soak"]["E_A_mean"]


def test_the_docs_table_from_the_json_reads_back(row, tmp_path):
    lines = docs_table_cells(payload_restart.main, payload_restart.MARKERS, [row], tmp_path)
    assert len(lines) == 3 and "restart / default" in lines[0][1]
    assert_comparison_cells(lines[2], row["variants"][KEY], row["variants"]["recommended"])
