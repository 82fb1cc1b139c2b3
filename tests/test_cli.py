"""The command line: each command runs, writes what it says, and reports bad input."""

import numpy as np
import pytest

import apfc
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.robot.units import fmt


def test_demo_prints_the_split_of_the_scara(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    for name in ("H_R", "C_R", "D_R", "H_m", "C_m", "D_m", "H_I", "C_I"):
        assert f"{name} =" in out
    # The printed H eigenvalues are those of H_R + m H_m + I H_I at the printed state.
    robot = apfc.robot.builtin.scara()
    terms = robot.terms([0.3, -0.8, 0.05, 0.4], [0.5, -1.0, 0.1, 2.0])
    smallest = np.linalg.eigvalsh(terms.H(2.0, 0.004))[0]
    assert f"{smallest:.5f}" in out


@pytest.mark.parametrize("joint", ["joint1", "joint3"])
def test_plot_friction_writes_png_and_svg(tmp_path, capsys, joint):
    out = tmp_path / "fig1.png"
    assert main(["plot-friction", "--joint", joint, "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in out.with_suffix(".svg").read_bytes()[:2000]
    spec = next(f for f in Scenario.from_toml(PAPER_SCARA).friction if f.joint == joint)
    v_sw = apfc.PiecewiseLinearFriction.from_lugre(spec.lugre(), spec.v_max).v_sw
    assert f"v_sw = {fmt(v_sw)}" in capsys.readouterr().out  # significant digits, no noise


def test_plot_friction_unknown_joint_is_reported(tmp_path, capsys):
    assert main(["plot-friction", "--joint", "elbow", "--out", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert "'elbow'" in err and "joint1" in err


def test_plot_friction_reports_a_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "scenario.toml"
    bad.write_text(PAPER_SCARA.read_text().replace("Fs = [0.90, 0.99]", "Fs = [0.90, 0.10]"))
    assert main(["plot-friction", "--scenario", str(bad), "--out", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err
    assert "joint1" in err and "Fs" in err
