"""The sweep studies of docs/sweeps.md (apfc.studies.sweep_studies) at a reduced size: the
four shipped specs with 2 x 2 grid points or 4 draws, each run's cycle in half the time over
half the amplitude, swept on one local worker, then the report (figures and JSON). Its summary
numbers are recomputed with pandas from the Parquet rows the sweeps wrote."""

import contextlib
import io
import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIOS
from apfc.studies import sweep_studies
from apfc.sweep.engine import sweep
from scenario_helpers import dump_toml

GRID = {"speed_scale": [0.5, 1.0], "payload_scale": [0.5, 1.0], "friction_scale": [0.5, 1.0]}
DRAWS = 4
HALF = 0.5  # the cycle in half the time (1.1 s) over half the amplitude: the same speeds


def reduced(name: str) -> dict:
    document = tomllib.loads((sweep_studies.STUDIES / f"{name}.toml").read_text())
    base = Scenario.from_toml(SCENARIOS[document["scenario"]])
    document.setdefault("set", {}).update({
        "timing.duration": HALF * base.timing.duration,
        "reference.amplitude": (HALF * np.asarray(base.reference.amplitude)).tolist()})
    for axis in document["axes"]:
        if "values" in axis:
            axis["values"] = GRID[axis["name"]]
    if "samples" in document:
        document["samples"] = DRAWS
    return document


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    """The reduced specs swept on one in-process worker, then the study's --report-only
    (what it runs after its sweeps): the figures and the JSON, also printed."""
    from distributed import Client

    root = tmp_path_factory.mktemp("sweep_studies")
    specs, out = root / "specs", root / "out"
    specs.mkdir()
    for name in sweep_studies.ORDERING + sweep_studies.MONTE_CARLO:
        (specs / f"{name}.toml").write_text(dump_toml(reduced(name)))
    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as client:
        for name in sweep_studies.ORDERING + sweep_studies.MONTE_CARLO:
            sweep(specs / f"{name}.toml", client, out=out / name, progress=False)
    json_path, printed = root / "sweep_studies.json", io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert sweep_studies.main(["--report-only", "--out", str(out), "--figures",
                                   str(root / "figures"), "--json", str(json_path),
                                   "--studies", str(specs)]) == 0
    return {"root": root, "out": out, "document": json.loads(json_path.read_text()),
            "printed": printed.getvalue()}


def rows(studies, name) -> pd.DataFrame:
    return pd.read_parquet(studies["out"] / name / "results.parquet")


def test_the_report_has_each_studys_summary_and_its_figures(studies):
    document = studies["document"]
    assert set(document) == {*sweep_studies.ORDERING, *sweep_studies.MONTE_CARLO, "figures"}
    assert len(document["figures"]) == 4
    for path in map(Path, document["figures"]):
        assert path.parent.resolve() == (studies["root"] / "figures").resolve()
        assert path.suffix == ".png" and path.stat().st_size > 0
    for name in sweep_studies.ORDERING:
        summary = document[name]
        assert summary["points"] == 4
        assert set(summary["inside"]) == {"model_based_beats_pid", "adaptive_beats_model_based",
                                          "adaptive_beats_pid", "full_paper_ordering"}
        assert set(summary["ratio_ranges"]) == {"model_based/pid", "adaptive/pid",
                                                "adaptive/model_based"}
    for name in sweep_studies.MONTE_CARLO:
        summary = document[name]
        assert summary["draws"] == DRAWS
        assert set(summary["controllers"]) == {"pid", "model_based", "adaptive_paper",
                                               "adaptive_robust"}
        assert all(c["runs"] == DRAWS for c in summary["controllers"].values())


@pytest.mark.parametrize("name", sweep_studies.ORDERING)
def test_the_ordering_shares_are_pandas_on_the_parquet_rows(studies, name):
    frame = rows(studies, name)
    axes = [a["name"] for a in reduced(name)["axes"]]
    E = frame.assign(E=frame["E_A"].where(frame["status"] == "ok")).pivot_table(
        index=axes, columns="controller", values="E", dropna=False)
    summary = studies["document"][name]
    assert summary["share_model_based_beats_pid"] == pytest.approx(
        (E["model_based"] < E["pid"]).mean())
    assert summary["share_adaptive_beats_pid"] == pytest.approx(
        (E["adaptive_paper"] < E["pid"]).mean())
    low, high = summary["ratio_ranges"]["adaptive/pid"]
    ratio = E["adaptive_paper"] / E["pid"]
    assert (low, high) == pytest.approx((ratio.min(), ratio.max()), rel=1e-12)
    assert summary["diverged_runs"] == int((frame["status"] != "ok").sum())


@pytest.mark.parametrize("name", sweep_studies.MONTE_CARLO)
def test_the_monte_carlo_quantiles_are_numpys_on_the_finished_runs(studies, name):
    frame = rows(studies, name)
    summary = studies["document"][name]["controllers"]
    for controller, runs in frame.groupby("controller"):
        ok = runs.loc[runs["status"] == "ok", "E_A"].to_numpy()
        assert summary[controller]["diverged_share"] == pytest.approx(
            np.mean(runs["status"] == "diverged"))
        if ok.size:
            assert summary[controller]["E_A_quantiles"]["0.5"] == pytest.approx(
                np.median(ok), rel=1e-12)
            assert summary[controller]["E_A_quantiles"]["0.9"] == pytest.approx(
                np.quantile(ok, 0.9), rel=1e-12)


def test_the_printed_json_is_the_written_one(studies):
    def text(document):  # NaN is written as NaN both times, and NaN != NaN
        return json.dumps(document, sort_keys=True)
    assert text(json.loads(studies["printed"])) == text(studies["document"])


def test_an_existing_results_directory_is_one_line_not_a_traceback(tmp_path, capsys):
    """Rerunning without --resume over the rows of an earlier run: the sweep's own message,
    on one line, exit 2, and nothing written over."""
    from apfc.studies import sweep_studies

    parts = tmp_path / "out" / "ordering_speed_payload" / "parts"
    parts.mkdir(parents=True)
    marker = parts / "part-0.parquet"  # only its name is looked at before the refusal
    marker.write_text("{}")
    code = sweep_studies.main(["--study", "ordering_speed_payload", "--out", str(tmp_path / "out"),
                               "--json", str(tmp_path / "s.json"), "--figures", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--resume" in err[0], err
    assert marker.read_text() == "{}" and not (tmp_path / "s.json").exists()
