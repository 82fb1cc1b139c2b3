"""`apfc bench` runs and writes its numbers (tiny repeat counts: no time is asserted)."""

import json
import math

import numpy as np
import pytest

from apfc import _core, trajectory
from apfc.studies import bench
from apfc.cli import main

import trajectory_reference


def test_bench_writes_every_key_for_both_robots(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--robot", "all", "--repeats", "1", "--iterations", "20",
                 "--sweep-runs", "20", "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    assert set(document["robots"]) == {"scara", "panda"}
    for name, figures in document["robots"].items():
        for key in bench.KEYS:
            assert key in figures, (name, key)
            assert math.isfinite(figures[key]) and figures[key] > 0, (name, key)
        assert figures["controller_vs_rnea"] == pytest.approx(
            figures["controller_step_us"] / figures["rnea_us"])
        assert figures["mujoco_friction_vs_bare"] == pytest.approx(
            figures["mujoco_plant_substep_us"] / figures["mujoco_bare_step_us"])
        assert figures["parallel_efficiency_bound"] == pytest.approx(
            1.0 / figures["parallel_slowdown"])
        assert figures["recommended_vs_controller"] == pytest.approx(
            figures["recommended_step_us"] / figures["controller_step_us"])
        assert figures["instrument_vs_recommended"] == pytest.approx(
            figures["instrument_step_us"] / figures["recommended_step_us"])
        assert figures["plant_substep_vs_mujoco"] == pytest.approx(
            figures["plant_substep_us"] / figures["mujoco_step_us"])
        assert figures["E_A"] < 1e-3  # the timed runs track: they are the real experiment
    assert set(document["met"]["scara"]) == set(bench.TARGETS)
    sweep = document["sweep"]  # the shipped step's sweep and the legacy step's, one call
    assert sweep["ok"] == sweep["legacy_ok"] == 20
    assert sweep["wall_vs_legacy_step"] == pytest.approx(
        sweep["shipped_wall_s"] / sweep["legacy_wall_s"])
    assert sweep["legacy_step"] == bench.legacy_step()
    table = capsys.readouterr().out
    assert "controller_vs_rnea" in table and "scara" in table and "panda" in table


def test_bench_rejects_bad_counts(capsys):
    assert main(["bench", "--robot", "scara", "--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err


def test_back_and_forth_is_the_closed_form_profile():
    """apfc.trajectory.back_and_forth (the C++ apfc::backAndForth, which examples/cpp and
    tests/cpp use too) is bit for bit the closed form of an independent numpy version."""
    for fraction in (0.1, 0.25, 0.5):
        start, amplitude = np.array([-0.5, 0.6, 0.05, -1.0]), np.array([1.0, -1.2, 0.1, 2.0])
        t, q, v, a = trajectory_reference.back_and_forth(start, amplitude, 2.2, 1e-3, fraction)
        got = trajectory.back_and_forth(start, amplitude, 2.2, 1e-3, fraction)
        np.testing.assert_array_equal(got.t, t)
        np.testing.assert_array_equal(got.q, q)
        np.testing.assert_array_equal(got.v, v)
        np.testing.assert_array_equal(got.a, a)
    with pytest.raises(ValueError, match="divide"):
        _core.back_and_forth(start, amplitude, 2.2, 0.3e-3)


def test_bench_parts_times_each_part_of_the_law_against_the_papers(tmp_path, capsys):
    out = tmp_path / "parts.json"
    assert main(["bench", "--parts", "--robot", "scara", "--repeats", "2", "--iterations", "20",
                 "--json", str(out)]) == 0
    parts = json.loads(out.read_text())["parts"]
    assert set(parts) == {"scara"}
    steps, ratios = parts["scara"]["steps_us"], parts["scara"]["vs_paper"]
    assert list(steps) == [label for label, _, _ in bench.PARTS]
    for label, step in steps.items():
        assert math.isfinite(step) and step > 0, label
        assert ratios[label] == pytest.approx(step / steps["paper"])
    assert ratios["paper"] == 1.0
    printed = capsys.readouterr().out
    assert "scara: (median of 2 x 20 steps)" in printed
    assert len([line for line in printed.splitlines() if "x paper" in line]) == len(bench.PARTS)


def test_bench_parts_rejects_bad_counts():
    with pytest.raises(ValueError, match="repeats and iterations >= 1"):
        bench.law_parts("scara", 0, 20)
    with pytest.raises(ValueError, match="not 'scar'"):
        bench.law_parts("scar")


def test_bench_json_dash_prints_the_json_alone_on_stdout(tmp_path, capsys, monkeypatch):
    """--json -: the JSON document on stdout (parseable as a whole), the table on stderr,
    and no file named "-" (as simulate, reproduce and convergence do)."""
    monkeypatch.chdir(tmp_path)
    assert main(["bench", "--parts", "--robot", "scara", "--repeats", "1", "--iterations", "5",
                 "--json", "-"]) == 0
    captured = capsys.readouterr()
    document = json.loads(captured.out)
    assert set(document["parts"]) == {"scara"}
    assert "x paper" in captured.err
    assert not (tmp_path / "-").exists()


def test_the_bench_plant_is_the_scenarios_setting_with_its_tolerance():
    """The bench times the shipped setting: the SCARA's plant_tolerance reaches its plant (it
    did not before 2026-12-18, so the bench timed the SCARA without its tolerance); a method
    or step given (the legacy comparisons) takes none."""
    scenario = bench.scenario_for("scara")
    assert scenario.timing.plant_tolerance == 1e-3
    assert bench.core_plant(scenario).tolerance == scenario.timing.plant_tolerance
    assert bench.core_plant(scenario, "rosenbrock2", 1e-4).tolerance == 0.0
    assert bench.core_plant(bench.scenario_for("panda")).tolerance == 0.0
