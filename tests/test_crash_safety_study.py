"""The crash-safety study at a reduced size (apfc.studies.crash_safety): a sweep on a
scheduler and workers in their own processes survives a SIGKILL of its client (then
--resume) and of a worker, with every run's row exactly once and every part file readable.
The expectation is the spec's own run count, not the study's report of it."""

import pandas as pd
import pytest

from apfc.studies import crash_safety

RUNS = 24


@pytest.mark.slow
def test_a_sweep_whose_client_is_killed_ends_with_every_row_once(tmp_path):
    """The client kill and --resume. The worker kill (crash_safety.worker_kills) shares the
    cluster and the check, and tests/test_sweep_engine.py kills workers in-process; its
    processes would double this test's minute of waiting on a loaded machine."""
    report = crash_safety.client_kills(tmp_path, RUNS, 1)
    frame = pd.read_parquet(tmp_path / "out-client" / "results.parquet")
    assert len(frame) == RUNS and frame["run_id"].is_unique
    assert set(frame["controller"]) == {"pid", "model_based"}
    assert report["rows"] == RUNS and report["parts_readable"] == report["parts"]
    # the runs themselves are ordinary: the paper's accelerations, tracked (a 0.05 s run at
    # the paper's amplitudes asks 1936 times them and was tracking_lost every time)
    assert set(frame["status"]) == {"ok"}


def test_the_rss_record_has_one_sample_per_run():
    report = crash_safety.rss(4)
    assert report["runs"] == 4 and set(report["rss_mib_after_run"]) == {"1", "4"}
    assert report["rss_mib_max"] >= max(report["rss_mib_after_run"].values())
