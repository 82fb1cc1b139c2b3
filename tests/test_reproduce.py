"""`apfc reproduce`: the table, the JSON document and the figures it promises."""

import json

import numpy as np
import pytest

from apfc.cli import main


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    json_path = out / "summary.json"
    assert main(["reproduce", "--out", str(out), "--json", str(json_path)]) == 0
    return out, json.loads(json_path.read_text())


def test_json_has_the_documented_keys(reproduced):
    _, document = reproduced
    for name in ("pid", "model_based", "adaptive_paper", "adaptive_robust"):
        assert document["controllers"][name]["E_A"] > 0
    for key in ("payload_mass_ratio", "payload_inertia_ratio", "friction_share"):
        assert 0 < document["calibration"][key] < 1
    assert set(document["paper"]) >= {"pid", "model_based", "adaptive_paper"}
    assert document["paper"]["ratios"]["adaptive_to_pid"] == pytest.approx(5.34 / 13, rel=1e-12)


def test_json_ratios_and_saved_runs_agree_with_the_logs(reproduced):
    """The E_A in the JSON is the paper's metric recomputed from the saved logs."""
    out, document = reproduced
    E = {}
    for name in document["controllers"]:
        run = np.load(out / "runs" / f"paper_scara_{name}_pinocchio.npz")
        error = np.abs(run["q"] - run["q_d"])
        t = run["t"]
        E[name] = np.trapezoid(error.sum(axis=1), t) / (error.shape[1] * (t[-1] - t[0]))
        assert document["controllers"][name]["E_A"] == pytest.approx(E[name], rel=1e-12)
    for name, entry in document["controllers"].items():
        assert entry["ratio_to_pid"] == pytest.approx(E[name] / E["pid"], rel=1e-12)
        assert entry["ratio_to_model_based"] == pytest.approx(E[name] / E["model_based"],
                                                              rel=1e-12)


def test_figures_are_written(reproduced):
    out, _ = reproduced
    for stem in ("fig1_friction", "fig2_tracking_errors", "fig2_estimates"):
        assert (out / f"{stem}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:2000]


def test_table_shows_every_controller_and_the_calibration(reproduced):
    from apfc.studies.reproduce import format_table

    _, document = reproduced
    out = format_table(document)
    for label in ("PID", "model-based", "adaptive (default)", "adaptive (paper)",
                  "adaptive (robust, retired)",
                  "payload mass / links' mass", "friction share"):
        assert label in out


def test_simulate_command_reports_a_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n')
    assert main(["simulate", str(bad)]) == 2
    assert "invalid" in capsys.readouterr().err
