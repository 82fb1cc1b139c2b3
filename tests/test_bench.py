"""`apfc bench` runs and writes its figures (tiny repeat counts: no time is asserted)."""

import json
import math

import numpy as np
import pytest

from apfc import _core, bench, trajectory
from apfc.cli import main


def test_bench_writes_every_key_for_both_robots(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--robot", "all", "--repeats", "1", "--iterations", "20",
                 "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    assert set(document["robots"]) == {"scara", "panda"}
    for name, figures in document["robots"].items():
        for key in bench.KEYS:
            assert key in figures, (name, key)
            if key == "closed_loop_vs_mujoco" and figures["mujoco_step_us"] is None:
                continue  # MuJoCo not installed
            if key == "mujoco_step_us" and figures[key] is None:
                continue
            assert math.isfinite(figures[key]) and figures[key] > 0, (name, key)
        assert figures["controller_vs_rnea"] == pytest.approx(
            figures["controller_step_us"] / figures["rnea_us"])
        assert figures["mujoco_friction_vs_bare"] == pytest.approx(
            figures["mujoco_plant_substep_us"] / figures["mujoco_bare_step_us"])
        assert figures["E_A"] < 1e-3  # the timed runs track: they are the real experiment
    assert set(document["met"]["scara"]) == set(bench.TARGETS)
    table = capsys.readouterr().out
    assert "controller_vs_rnea" in table and "scara" in table and "panda" in table


def test_bench_rejects_bad_counts(capsys):
    assert main(["bench", "--robot", "scara", "--repeats", "0"]) == 2
    assert "--repeats" in capsys.readouterr().err


def test_cpp_back_and_forth_is_the_python_profile():
    """examples/cpp and tests/cpp use the C++ port of the reference: bit for bit the same."""
    for fraction in (0.1, 0.25, 0.5):
        start, amplitude = np.array([-0.5, 0.6, 0.05, -1.0]), np.array([1.0, -1.2, 0.1, 2.0])
        expected = trajectory.back_and_forth(start, amplitude, 2.2, 1e-3, fraction)
        q, v, a = _core.back_and_forth(start, amplitude, 2.2, 1e-3, fraction)
        np.testing.assert_array_equal(q, expected.q)
        np.testing.assert_array_equal(v, expected.v)
        np.testing.assert_array_equal(a, expected.a)
    with pytest.raises(ValueError, match="divide"):
        _core.back_and_forth(start, amplitude, 2.2, 0.3e-3)
