"""Generated tables in docs pages: the marker replacement, and pages whose table must equal
what their committed JSON renders (so a hand edit or a stale rerun is caught)."""

import json
from pathlib import Path

import pytest

from apfc.studies import ablation
from apfc.studies.doc_tables import replace_between, write_between

ROOT = Path(__file__).resolve().parents[1]
MARKERS = ("<!-- t: begin -->", "<!-- t: end -->")


def test_replace_between_keeps_the_prose_around_the_table():
    text = "intro\n<!-- t: begin -->\nold\nrows\n<!-- t: end -->\nafter <!-- t: begin -->"
    new = replace_between(text, MARKERS, "new")
    assert new == "intro\n<!-- t: begin -->\nnew\n<!-- t: end -->\nafter <!-- t: begin -->"
    assert replace_between("no markers", MARKERS, "new") == "no markers"


def test_replace_between_refuses_a_missing_end_marker():
    with pytest.raises(ValueError, match="t: end"):
        replace_between("<!-- t: begin -->\nold", MARKERS, "new")


def test_write_between_leaves_a_page_without_markers_alone(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("hand-written only\n")
    assert write_between(page, MARKERS, "rows") is False
    assert page.read_text() == "hand-written only\n"
    assert write_between(tmp_path / "absent.md", MARKERS, "rows") is False


def test_the_ablation_page_is_its_json_rendered():
    document = json.loads((ROOT / ablation.PAGE_JSON).read_text())
    page = (ROOT / "docs/ablation.md").read_text()
    begin, end = ablation.PAGE_MARKERS
    table = page.split(begin, 1)[1].split(end, 1)[0].strip()
    assert table == ablation.page_table(document["cases"])
    cases = [(c["setup"]["robot"], c["setup"]["cycles"], c["setup"]["friction"])
             for c in document["cases"]]
    assert cases == [tuple(case) for case in ablation.PAGE_CASES]


def test_the_ablation_json_matches_a_fresh_run_of_its_first_case():
    """The committed numbers are today's: rerun the cheapest case (Panda, one cycle)."""
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import SCENARIOS

    committed = json.loads((ROOT / ablation.PAGE_JSON).read_text())["cases"][0]
    fresh = ablation.include_C_I(Scenario.from_toml(SCENARIOS["panda"]), cycles=1, friction=True)
    for name in ablation.VARIANTS:
        assert fresh[name]["E_A"] == pytest.approx(committed[name]["E_A"], rel=1e-9)
        assert fresh[name]["I"]["final"] == pytest.approx(committed[name]["I"]["final"], rel=1e-9)


@pytest.mark.parametrize("gain, path", [(None, "docs/results/soak/recommended_grid.json"),
                                        ("information",
                                         "docs/results/information-form/recommended_grid.json")])
def test_the_recommended_grid_in_soak_md_is_its_json_rendered(gain, path):
    from apfc.studies import soak_recommended_grid as grid

    rows = json.loads((ROOT / path).read_text())["rows"]
    page = (ROOT / "docs/soak.md").read_text()
    begin, end = grid.markers(gain)
    table = page.split(begin, 1)[1].split(end, 1)[0].strip()
    assert table == "\n".join(grid.table(rows))
    assert [(r["weight_factor"], r["forgetting"]) for r in rows] == [tuple(g) for g in grid.GRID]
