"""docs/results.md is what `apfc results` generates from the committed JSON, and that JSON
holds what the code computes today: the page's numbers cannot drift."""

import json
from pathlib import Path

import pytest

from apfc.studies import results_doc
from apfc.cli import main
from apfc.cli.results import COMMAND
from apfc.studies.reproduce import run_all
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_ORDERING_SCARA, SCENARIOS

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "docs" / "results"
JSON = sorted(RESULTS.glob("*.json"))


def test_results_md_is_the_generated_page():
    expected = results_doc.render(results_doc.load(JSON), COMMAND)
    assert (REPO / "docs" / "results.md").read_text() == expected, (
        f"docs/results.md is stale: run `{COMMAND}`")


def test_the_command_writes_the_page(tmp_path, capsys):
    out = tmp_path / "results.md"
    assert main(["results", *map(str, JSON), "--out", str(out)]) == 0
    assert out.read_text() == (REPO / "docs" / "results.md").read_text()


@pytest.mark.parametrize("path", [p for p in JSON if p.stem.endswith("pinocchio")],
                         ids=lambda p: p.stem)
def test_committed_json_holds_what_the_code_computes(path):
    """Each committed pinocchio document against a fresh run of its scenario."""
    document = json.loads(path.read_text())
    by_name = {Scenario.from_toml(f).name: f for f in (*SCENARIOS.values(), PAPER_ORDERING_SCARA)}
    results, diverged = run_all(Scenario.from_toml(by_name[document["scenario"]]), "pinocchio")
    for name, entry in document["controllers"].items():
        if entry["diverged"]:
            assert name in diverged
        else:
            assert results[name].metrics["E_A"] == pytest.approx(entry["E_A"], rel=1e-12), name
            # the plant's tolerance report (docs/method.md §2.1): the same splits, counted
            assert results[name].metrics.get("plant_tolerance") == entry.get("plant_tolerance")


def test_a_section_can_be_added(monkeypatch):
    monkeypatch.setattr(results_doc, "SECTIONS", list(results_doc.SECTIONS))
    results_doc.section(lambda documents: f"## Extra\n\n{len(documents)} documents")
    page = results_doc.render(results_doc.load(JSON), COMMAND)
    assert page.rstrip().endswith(f"{len(JSON)} documents")


def test_an_unreadable_json_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(ValueError, match="bad.json"):
        results_doc.load([bad])


def test_the_sensing_study_json_is_what_the_study_computes(tmp_path):
    # docs/results/sensing.json is rerun from scratch: the same E_A, torque variation and
    # divergence (time and joint) for every case and controller, exactly.
    import json
    import subprocess
    import sys

    out = tmp_path / "sensing.json"
    subprocess.run([sys.executable, "-m", "apfc.studies.sensing_study", "--json", str(out)],
                   check=True, capture_output=True)
    committed = json.loads((RESULTS / "sensing.json").read_text())
    assert json.loads(out.read_text()) == committed


def test_the_page_says_where_a_plant_missed_its_tolerance():
    """The paper's section says whether every run met plant_tolerance; a report with misses
    (written here: no shipped run misses) is named with its count and controller."""
    document, = results_doc.load([RESULTS / "reproduce-paper_scara-pinocchio.json"])
    reports = [e["plant_tolerance"] for e in document["controllers"].values()]
    assert all(r["missed"] == 0 for r in reports)
    assert "`plant_tolerance = 0.001` met at every substep of every run" in \
        results_doc.paper_experiment([document])
    document["controllers"]["pid"]["plant_tolerance"]["missed"] = 7
    assert "`plant_tolerance = 0.001` missed at 7 substeps of PID." in \
        results_doc.paper_experiment([document])
