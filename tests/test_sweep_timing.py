"""The engine's per-run timings: each row's CPU time is the run's own thread's, so it is
positive and never more than the row's wall time; the batch sizes keep many tasks per
worker (a short idle tail) within MAX_BATCH."""

from __future__ import annotations

import pytest

pytest.importorskip("distributed")

from apfc.sweep import SweepSpec, engine, results  # noqa: E402


def test_each_row_has_its_cpu_time_within_its_wall_time():
    spec = SweepSpec.from_dict({
        "name": "timing", "scenario": "scara", "controllers": ["pid", "adaptive_paper"],
        "samples": 2, "seed": 3,
        "axes": [{"name": "payload", "path": ["payload.mass"], "scale": True,
                  "distribution": "uniform", "low": 0.9, "high": 1.1}]})
    rows = engine.run_batch(spec, spec.runs())
    assert [r["status"] for r in rows] == ["ok"] * 4
    for row in rows:
        # the two clocks' resolutions differ: allow 0.1 ms
        assert 0.0 < row["cpu_time_s"] <= row["wall_time_s"] + 1e-4
    frame = results.frame(spec, rows)
    assert list(frame["cpu_time_s"]) == [r["cpu_time_s"] for r in rows]


@pytest.mark.parametrize("total, workers", [(1000, 2), (10, 2), (100000, 8), (1, 1)])
def test_the_default_batch_size_gives_many_short_tasks(total, workers):
    size = engine.default_batch_size(total, workers)
    assert 1 <= size <= engine.MAX_BATCH
    tasks = -(-total // size)
    assert tasks >= min(total, workers * engine.TASKS_PER_WORKER) or size == engine.MAX_BATCH
