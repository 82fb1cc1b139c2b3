"""Consistent outputs: `--json -` is stdout alone in every command, printed numbers go through
one formatter (apfc.robot.units.fmt), and check-gains ends with one verdict line, margins that
read unambiguously, and the parts of the law it does not cover.

Independent expectations: json.loads of what was printed against the files the same
commands write, Python's own float formatting, the report's loops."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from apfc import gains
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.robot.units import fmt

from test_sweep_engine import SMALL, _toml


# -- --json - ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_reproduce_json_dash_is_the_document_on_stdout_alone(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["reproduce", "--out", str(out), "--json", "-"]) == 0
    printed = json.loads(capsys.readouterr().out)  # nothing but the JSON
    assert printed == json.loads((out / "reproduce.json").read_text())
    assert not (tmp_path / "-").exists() and not (out / "-").exists()


def test_sweep_json_dash_is_the_report_on_stdout_alone(tmp_path, capsys, monkeypatch):
    spec = dict(SMALL, axes=[SMALL["axes"][0] | {"values": [1.0]}], controllers=["pid"])
    path = tmp_path / "tiny.toml"
    path.write_text(_toml(spec))
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "out"),
                 "--json", "-"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["runs"] == 1 and printed["summary"]["pid/pinocchio"]["ok"] == 1
    assert not (tmp_path / "-").exists()


# -- the formatter ------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [-99.03999999999999, 0.049999997938846366, 1234567.0,
                                   1e-7, 3.0, -0.5])
def test_fmt_gives_significant_digits_without_float_noise(value):
    text = fmt(value)
    assert text == f"{value:.4g}"
    assert float(text) == pytest.approx(value, rel=5e-4)
    assert len(text.lstrip("-").replace(".", "").split("e")[0]) <= 4


def test_fmt_of_sequences_and_special_values():
    assert fmt((0.049999997938846366, 0.05)) == "(0.05, 0.05)"
    assert fmt(np.array([1.0, -99.03999999999999])) == "(1, -99.04)"
    assert fmt(math.inf) == "inf" and fmt(0.0) == "0" and fmt(7) == "7"


def test_plot_friction_prints_v_sw_without_float_noise(tmp_path, capsys):
    assert main(["plot-friction", "--out", str(tmp_path / "f.png")]) == 0
    out = capsys.readouterr().out
    line = next(row for row in out.splitlines() if row.startswith("v_sw"))
    assert not re.search(r"\d{7,}", line), line


# -- check-gains ----------------------------------------------------------------------------------
CHECKED = ("pid", "model_based", "adaptive")  # what `apfc check-gains` checks by default


def _check_gains(capsys, path, *extra):
    code = main(["check-gains", str(path), *extra])
    return code, capsys.readouterr()


def test_check_gains_ends_with_one_verdict_line_naming_the_smallest_margin(capsys):
    code, captured = _check_gains(capsys, PAPER_SCARA)
    lines = captured.out.strip().splitlines()
    assert code == 0
    assert sum(line.startswith("verdict:") for line in lines) == 1
    assert lines[-1].startswith("verdict: safe:")
    report = gains.check_scenario(Scenario.from_toml(PAPER_SCARA), 2.0, controllers=CHECKED)
    least = min(report.loops, key=lambda lp: lp.margin)
    assert f"the smallest is {fmt(least.margin, 3)} ({least.controller} {least.joint} " \
           f"{least.gain})" in lines[-1]


def test_a_capped_margin_reads_as_at_least_the_cap(capsys):
    _, captured = _check_gains(capsys, PAPER_SCARA)
    report = gains.check_scenario(Scenario.from_toml(PAPER_SCARA), 2.0, controllers=CHECKED)
    capped = [lp for lp in report.loops if lp.margin >= 1e3]
    assert capped, "the paper's SCARA has loops at the search cap (gamma_I)"
    rows = [line for line in captured.out.splitlines() if ">= 1000" in line]
    assert len(rows) == len(capped) and all(line.endswith("safe") for line in rows)
    assert "1e+03" not in captured.out and "1.000000" not in captured.out


def test_an_unsafe_scenario_gets_an_unsafe_verdict(capsys, tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text(PAPER_SCARA.read_text().replace("[robot]\n", "[robot]\narmature = 0.0\n", 1))
    code, captured = _check_gains(capsys, path)
    last = captured.out.strip().splitlines()[-1]
    assert code == 1 and last.startswith("verdict: UNSAFE:") and "joint4" in last


def test_check_gains_names_the_law_parts_it_does_not_cover(capsys, tmp_path):
    text = PAPER_SCARA.read_text()
    assert "[controllers.adaptive]\n" in text
    path = tmp_path / "composite.toml"
    path.write_text(text.replace("[controllers.adaptive]\n", "[controllers.adaptive]\n"
                                 'composite = true\ncomposite_friction = true\n'
                                 'composite_gain = "least_squares"\n', 1))
    _, captured = _check_gains(capsys, path, "--controller", "adaptive_paper")
    assert "not covered by this check: the composite adaptation" in captured.out
    assert "not covered by this check: the least-squares gain" in captured.out
    _, plain = _check_gains(capsys, PAPER_SCARA, "--controller", "adaptive_paper")
    assert "not covered" not in plain.out
    # the default law is composite least squares whatever the table says
    _, default = _check_gains(capsys, PAPER_SCARA)
    assert "not covered by this check: the least-squares gain" in default.out


# -- soak: progress, --identify ---------------------------------------------------------------
def test_soak_shows_a_bar_per_controller_counting_simulated_seconds(capsys):
    from apfc.studies import soak

    scenario = Scenario.from_toml(PAPER_SCARA)
    hours = 4.4 / 3600.0  # two cycles
    results = soak.soak_all(scenario, ["pid", "recommended_dead_zone"], "good", hours,
                            soak.torque_limits(scenario), progress=True)
    err = capsys.readouterr().err
    for index, result in enumerate(results, start=1):
        # the controller's bar, filled: its count reached its total, the simulated time
        filled = re.search(rf"soak {index}/2 {result.controller}: 100%\|[^|]*\| "
                           rf"([\d.]+)/\1 \[", err)
        assert filled, err
        assert float(filled.group(1)) == pytest.approx(result.simulated, rel=0.01)
    assert "sim s" in err


def test_soak_identify_honours_controllers_and_fits_long_names(capsys):
    from apfc.studies import soak

    name = "recommended_dead_zone"  # longer than the old 12-character column
    assert main(["soak", str(PAPER_SCARA), "--identify", "--controllers", name]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2  # the header and the one variant asked for
    header, row = lines
    assert row.split()[0] == name
    # the E_A column (right-aligned, 10 wide) starts after the name's column, not inside it
    assert header.index("E_A") + len("E_A") == len(name) + 1 + 10
    found = soak.identification(Scenario.from_toml(PAPER_SCARA), name)
    assert f"{found['m']:.4g}" in row


def test_soak_identify_refuses_a_named_baseline(capsys):
    assert main(["soak", str(PAPER_SCARA), "--identify", "--controllers", "pid"]) == 2
    assert "adapt(s) no estimates" in capsys.readouterr().err


# -- sweep figures ------------------------------------------------------------------------------
def test_sweep_writes_the_box_plots_and_ratio_maps_the_readme_promises(tmp_path, capsys):
    import pandas as pd

    from apfc.sweep import plots

    axes = [SMALL["axes"][0] | {"values": [1.0, 1.5]}, SMALL["axes"][1]]
    path = tmp_path / "maps.toml"
    path.write_text(_toml(dict(SMALL, axes=axes, controllers=["pid", "adaptive"])))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in ("E_A_distribution.png", "E_A_ratio_payload_friction.png"):
        assert (out / name).stat().st_size > 10_000 and f"wrote {out / name}" in printed
    # The map's cells are the runs' E_A ratios (pandas on the Parquet rows, independently).
    frame = pd.read_parquet(out / "results.parquet")
    table = plots.ratio_table(frame, "payload", "friction", "adaptive", "pid")
    e = frame.set_index(["payload", "friction", "controller"])["E_A"]
    for friction in (0.5, 2.0):
        for payload in (1.0, 1.5):
            assert table.loc[friction, payload] == pytest.approx(
                e[(payload, friction, "adaptive")] / e[(payload, friction, "pid")], rel=1e-12)
    # --no-plots: the table alone.
    assert main(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "bare"),
                 "--no-plots"]) == 0
    assert not list((tmp_path / "bare").glob("*.png"))


# -- sweep: the runs an axis cannot change ---------------------------------------------------
def test_a_sweep_axis_on_the_adaptive_law_runs_the_baselines_once(tmp_path, capsys):
    import pandas as pd

    from apfc.simulation import simulate
    from apfc.sweep.spec import SweepSpec

    document = dict(SMALL, controllers=["pid", "model_based", "adaptive"], axes=[
        {"name": "gamma_m", "path": "controllers.adaptive.gamma_m", "values": [50.0, 100.0, 150.0]}])
    path = tmp_path / "gamma.toml"
    path.write_text(_toml(document))
    out, summary = tmp_path / "out", tmp_path / "s.json"
    assert main(["sweep", str(path), "--workers", "1", "--out", str(out), "--no-plots",
                 "--json", str(summary)]) == 0
    report = json.loads(summary.read_text())
    assert report["runs"] == 9 and report["ran"] == 5 and report["copied"] == 4
    assert "4 copied from an identical run" in capsys.readouterr().out
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) == 9
    for controller in ("pid", "model_based"):
        rows = frame[frame["controller"] == controller]
        first = rows.iloc[0]
        assert first["same_as"] == "" and (rows.iloc[1:]["same_as"] == first["run_id"]).all()
        assert (rows["E_A"] == first["E_A"]).all()
        # What a rerun would give: the copy equals a fresh run at its own point.
        spec = SweepSpec.from_toml(path)
        fresh = simulate(spec.scenario({"gamma_m": 150.0}), controller)
        assert rows.iloc[2]["E_A"] == pytest.approx(fresh.metrics["E_A"], rel=1e-12)
    adaptive = frame[frame["controller"] == "adaptive"]
    assert (adaptive["same_as"] == "").all() and adaptive["E_A"].nunique() == 3


# -- apfc results on a user's own JSON -------------------------------------------------------
def test_results_on_a_users_own_json_keeps_no_text_written_for_the_shipped_robots(
        tmp_path, capsys):
    from pathlib import Path

    shipped = Path(__file__).resolve().parent.parent / "docs" / "results"
    paths = []
    for plant in ("pinocchio", "mujoco"):
        document = json.loads((shipped / f"reproduce-ur5-{plant}.json").read_text())
        document["scenario"], document["is_paper_scenario"] = "my_arm", False
        paths.append(tmp_path / f"my_arm-{plant}.json")
        paths[-1].write_text(json.dumps(document))
    out = tmp_path / "mine.md"
    assert main(["results", *map(str, paths), "--out", str(out)]) == 0
    text = out.read_text()
    assert "| my_arm |" in text  # the user's table is there
    for shipped_text in ("shipped scenario", "docs/results/", "src/apfc/scenario/shipped",
                         "Three arms", "paper_ordering_scara"):
        assert shipped_text not in text, shipped_text
    assert f"apfc results {paths[0]} {paths[1]} --out {out}" in text


def test_simulate_prints_the_true_payload_without_float_noise(tmp_path, capsys):
    import tomllib

    path = tmp_path / "noisy.toml"  # a payload mass of 0.1 + 0.2 = 0.30000000000000004
    path.write_text(PAPER_SCARA.read_text().replace(
        f"mass = {tomllib.loads(PAPER_SCARA.read_text())['payload']['mass']}",
        f"mass = {0.1 + 0.2!r}", 1))
    assert Scenario.from_toml(path).payload.mass == 0.1 + 0.2
    assert main(["simulate", str(path), "--controller", "adaptive",
                 "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "(true 0.3)" in out and "0.30000000000000004" not in out
