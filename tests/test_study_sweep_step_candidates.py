"""apfc.studies.sweep_step_candidates, reduced: two runs per sweep, one worker, a candidate
and the legacy step. Each candidate's fields reach the runs (a run's E_A is the one
apfc.simulate gives on paper_scara.toml with those fields and that run's payload), and the
ratio is the walls' as the JSON records them."""

import copy
import tomllib

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import bench
from apfc.studies import sweep_step_candidates as study
from apfc.sweep.spec import SweepSpec

CANDIDATES = {"two substeps": study.CANDIDATES["rosenbrock2, 2 substeps (shipped until 2026-12-18)"],
              "legacy": study.CANDIDATES["legacy"]}


def _direct_E_A(settings: dict, runs: int) -> float:
    """E_A of the sweep's first run, computed without the sweep: the shipped TOML with the
    fields set and the payload scaled by the run's drawn factor."""
    first = min(SweepSpec.from_dict(bench.sweep_document(runs, settings)).runs(),
                key=lambda r: r.run_id)
    scale = first.values["payload"]
    document = tomllib.loads(PAPER_SCARA.read_text())
    for path, value in settings.items():  # a dotted field, or a whole table
        *tables, key = path.split(".")
        node = document
        for table in tables:
            node = node[table]
        node[key] = copy.deepcopy(value)
    document["payload"]["mass"] *= scale
    document["payload"]["inertia"] *= scale
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    return simulate(scenario, "adaptive_paper").metrics["E_A"]


@pytest.mark.slow
def test_each_candidate_sweeps_with_its_fields_and_the_ratio_is_of_the_walls():
    report = study.run(runs=2, workers=1, candidates=CANDIDATES)
    assert report["order"] == ["two substeps", "legacy", "legacy", "two substeps"]
    rows = report["candidates"]
    for name, settings in CANDIDATES.items():
        row = rows[name]
        assert row["ok"] == 2 and len(row["walls_s"]) == 2
        assert row["E_A_first"] == pytest.approx(_direct_E_A(settings, 2), rel=1e-12)
        assert row["wall_vs_legacy"] == pytest.approx(
            np.mean(row["walls_s"]) / np.mean(rows["legacy"]["walls_s"]), rel=1e-12)
    assert rows["two substeps"]["E_A_first"] != rows["legacy"]["E_A_first"]  # the steps differ


def test_the_candidates_must_include_the_legacy_step():
    with pytest.raises(ValueError, match="legacy"):
        study.run(runs=1, workers=1, candidates={"shipped": {}})
