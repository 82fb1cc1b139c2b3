"""docs/drift.md's generator (apfc.studies.drift_page): the page holds the numbers of the
JSON it is given, and the map's cells are the ratio of the two controllers' E_A."""

from apfc.studies import drift_page


def document(robot="panda", sensing="coarse"):
    return {"robot": robot, "sensing": sensing, "payload_events": True, "rows": [
        {"controller": "recommended", "window_E_A": [4e-4, 2.5e-4], "status": "ok"},
        {"controller": "friction_feedforward", "window_E_A": [3e-3, 3.5e-3], "status": "ok"}],
        "warm_constant": {"window_E_A": [3e-4, 2e-4], "status": "ok"},
        "goals": {"last_window_over_warm": 1.25, "tracking_relative_last": [0.08, None],
                  "beats_feedforward": [True]}}


def test_the_page_holds_the_documents_numbers():
    text = drift_page.page([document()], [], [])
    assert "### panda, coarse sensing" in text
    assert "| recommended law | 0.0004 | 0.00025 | ok |" in text
    assert "| recommended law, warm friction constant | 0.0003 | 0.0002 | ok |" in text
    # goal 1 over 1.2 gets no tick; the tracking per joint, "-" for a joint not compared
    assert "| panda | coarse | 1.25 | 0.08, - | 1 of 1 |" in text


def test_the_map_cell_is_the_ratio_of_the_two_controllers():
    rows = [{"effect_scale": 1.0, "speed_scale": 0.5, "controller": "adaptive", "status": "ok",
             "E_A": 2e-4, "friction_tracking": 0.123},
            {"effect_scale": 1.0, "speed_scale": 0.5, "controller": "friction_feedforward",
             "status": "ok", "E_A": 8e-4, "friction_tracking": None}]
    text = drift_page.page([], [], rows)
    assert f"| 1 | {2e-4 / 8e-4:.2g} (tracking 0.12) |" in text


def test_docs_drift_md_is_the_page_of_the_committed_json():
    import json
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    results = repo / "docs" / "results" / "drift"

    def runs(name):
        return json.loads((results / name).read_text())["runs"]

    expected = drift_page.page(runs("warmup.json"), runs("warmup-no-payload.json"),
                               json.loads((results / "drift_map.json").read_text()))
    assert (repo / "docs" / "drift.md").read_text() == expected, \
        "docs/drift.md is stale: run `python -m apfc.studies.drift_page`"
