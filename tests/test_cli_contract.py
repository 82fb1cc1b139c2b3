"""The command line's contract: help and defaults, --version, outputs checked before a run,
readable output, quiet exit on a closed pipe, and divergence reported without a traceback."""

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import apfc
from apfc import cli
from apfc.cli import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERNAL, main
from apfc.scenario.shipped import PAPER_SCARA
from apfc.robot.units import fmt

REPO = Path(__file__).resolve().parent.parent


def _subcommands(parser):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_registry_lists_every_command_once():
    names = [module.NAME for module in cli.command_modules()]
    assert len(names) == len(set(names))
    assert set(_subcommands(cli.build_parser())) == set(names)
    for module in cli.command_modules():
        assert module.HELP and callable(module.run) and callable(module.add_arguments)


def test_version(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"apfc {apfc.__version__}"


def test_every_option_has_help_and_shows_its_default():
    for name, sub in _subcommands(cli.build_parser()).items():
        text = sub.format_help()
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            assert action.help, f"{name} {action.dest}: no help text"
            # A flag (store_true) has no default to show: its default is its absence.
            if action.option_strings and action.default not in (None, argparse.SUPPRESS) \
                    and not isinstance(action.default, bool):
                shown = " ".join(map(str, action.default)) if isinstance(
                    action.default, (list, tuple)) else str(action.default)
                default = f"(default: {action.default})"
                assert default in " ".join(text.split()), f"{name} {action.dest}: {shown}"


def test_bench_json_help_says_numbers():
    text = _subcommands(cli.build_parser())["bench"].format_help()
    assert "numbers" in text and "figures" not in text.split("--json")[1].split("--")[0]


def test_reproduce_checks_out_before_running(tmp_path, capsys, monkeypatch):
    """An --out that cannot be a directory fails at once, before any run."""
    import apfc.studies.reproduce

    def not_expected(*args, **kwargs):
        raise AssertionError("the experiment ran before --out was checked")

    monkeypatch.setattr(apfc.studies.reproduce, "run_all", not_expected)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert main(["reproduce", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(blocker / "sub") in err and "Traceback" not in err


def test_reproduce_checks_json_before_running(tmp_path, capsys, monkeypatch):
    import apfc.studies.reproduce

    monkeypatch.setattr(apfc.studies.reproduce, "run_all", lambda *a, **k: pytest.fail("ran"))
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--json", str(tmp_path)]) == 2
    assert "--json" in capsys.readouterr().err


def test_simulate_given_a_directory_says_so(tmp_path, capsys):
    assert main(["simulate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is a directory" in err and "does not exist" not in err


def test_simulate_prints_a_readable_summary_and_json_only_on_request(tmp_path, capsys):
    json_path = tmp_path / "metrics.json"
    assert main(["simulate", str(PAPER_SCARA), "--controller", "pid",
                 "--out", str(tmp_path / "runs")]) == 0
    out = capsys.readouterr().out
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)
    robot = apfc.robot.builtin.scara()
    for name in robot.joint_names:
        assert name in out
    assert not json_path.exists()

    assert main(["simulate", str(PAPER_SCARA), "--controller", "pid",
                 "--out", str(tmp_path / "runs"), "--json", str(json_path)]) == 0
    document = json.loads(json_path.read_text())
    # The JSON's E_A is the one of the saved logs, recomputed here.
    run = np.load(tmp_path / "runs" / "paper_scara_pid_pinocchio.npz")
    error = np.abs(run["q"] - run["q_d"])
    E_A = np.trapezoid(error.sum(axis=1), run["t"]) / (error.shape[1] * run["t"][-1])
    assert document["metrics"]["E_A"] == pytest.approx(E_A, rel=1e-12)
    assert f"E_A = {fmt(E_A)} " in capsys.readouterr().out


def test_simulate_says_whether_the_plant_met_its_tolerance(tmp_path, capsys):
    """The shipped SCARA file's plant_tolerance is met at every substep of the paper run (its
    JSON holds the counts); a tolerance no split can meet (1e-14: each substep takes the
    finest split, 2^6 steps, docs/method.md §2.1) is said to be missed at every substep."""
    assert main(["simulate", str(PAPER_SCARA), "--controller", "pid", "--json", "-",
                 "--out", str(tmp_path / "runs")]) == 0
    report = json.loads(capsys.readouterr().out)["metrics"]["plant_tolerance"]
    assert report["tolerance"] == 1e-3 and report["substeps"] == 2200 and report["missed"] == 0
    assert main(["simulate", str(PAPER_SCARA), "--controller", "pid",
                 "--out", str(tmp_path / "runs")]) == 0
    assert (f"plant_tolerance 0.001 met at every substep (2200 substeps in {report['steps']} "
            "Rosenbrock steps)") in capsys.readouterr().out
    text = PAPER_SCARA.read_text().replace("plant_tolerance = 1e-3", "plant_tolerance = 1e-14")
    text = text.replace("duration = 2.2 ", "duration = 0.11 ")
    assert "1e-14" in text and "duration = 0.11" in text
    tight = tmp_path / "tight.toml"
    tight.write_text(text)
    assert main(["simulate", str(tight), "--controller", "pid", "--out", str(tmp_path / "t")]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("plant:"))
    assert "NOT met at 110 of 110 substeps in 7040 Rosenbrock steps" in line


def test_closed_pipe_gives_no_traceback():
    """`apfc demo | head -1`: the reader goes away before apfc writes."""
    process = subprocess.Popen([sys.executable, "-m", "apfc.cli", "demo"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO)
    process.stdout.close()  # the reader is gone before the first write
    _, err = process.communicate(timeout=120)
    assert b"Traceback" not in err and b"BrokenPipeError" not in err, err.decode()
    assert process.returncode == 0


def test_robots_load_raises_a_value_error_without_example_robot_data(monkeypatch):
    from apfc.robot import builtin as robots
    monkeypatch.setattr(robots.sys, "path", [])
    monkeypatch.setattr(robots.site, "getsitepackages", lambda: [])
    monkeypatch.setattr(robots.site, "getusersitepackages", lambda: "/nonexistent")
    with pytest.raises(ValueError, match="example-robot-data is not installed") as caught:
        robots.load("panda")
    assert isinstance(caught.value, apfc.RobotError)


def test_friction_errors_name_the_scenario_file(tmp_path):
    bad = tmp_path / "friction.toml"
    bad.write_text(PAPER_SCARA.read_text().replace('joint = "joint2"', 'joint = "joint9"'))
    with pytest.raises(apfc.FrictionError) as caught:
        apfc.Scenario.from_toml(bad)
    assert str(bad) in str(caught.value) and "joint9" in str(caught.value)


def test_errors_are_value_errors():
    for name in ("ScenarioError", "RobotError", "FrictionError", "GainsError",
                 "TrajectoryError", "OutputError", "SweepSpecError"):
        assert issubclass(getattr(apfc, name), ValueError)
        assert getattr(apfc.errors, name) is getattr(apfc, name)


def test_make_says_what_the_first_build_does_before_it_starts():
    """The install recipe announces each stage, and the long one with its duration,
    before running it (make -n prints the recipe without running it)."""
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    recipe = subprocess.run(["make", "-n", "-W", "pyproject.toml", ".venv/.apfc-installed"],
                            cwd=REPO, capture_output=True, text=True, check=True).stdout
    lines = recipe.splitlines()
    build = next(i for i, line in enumerate(lines) if "--no-build-isolation" in line)
    announced = [line for line in lines[:build] if line.startswith("echo")]
    assert any("C++ core" in line and "min" in line for line in announced), recipe
    assert any("built and installed in" in line for line in lines[build:build + 3]), recipe


def test_the_reproduce_table_shows_the_paper_only_for_the_paper_and_says_the_units():
    from apfc.studies.reproduce import format_table

    document = json.loads((REPO / "docs" / "results" /
                           "reproduce-paper_scara-pinocchio.json").read_text())
    table = format_table(document)
    assert "paper E_A" in table and '"[mm]"' in table
    assert "joints 1, 2, 4 in rad, joint 3 in m" in table
    # One number format: every E_A (ours and the paper's) through apfc.robot.units.fmt.
    pid_row = next(line for line in table.splitlines() if line.startswith("PID "))
    assert fmt(document['controllers']['pid']['E_A']) in pid_row and " 0.0013 " in pid_row

    panda = json.loads((REPO / "docs" / "results" /
                        "reproduce-panda-pinocchio.json").read_text())
    table = format_table(panda)
    assert "paper E_A" not in table and "[mm]" not in table
    assert "all joints in rad" in table


# -- the error contract (README, "Errors"): one line, --verbose, --debug, exit codes ------------

def _bad_scenario(tmp_path, **changes):
    import tomllib

    from scenario_helpers import dump_toml

    document = tomllib.loads(PAPER_SCARA.read_text())
    for dotted, value in changes.items():
        table, key = dotted.split(".")
        document.setdefault(table, {})[key] = value
    path = tmp_path / "bad.toml"
    path.write_text(dump_toml(document))
    return path


def test_verbose_lists_every_schema_error_below_the_line(tmp_path, capsys):
    path = _bad_scenario(tmp_path, **{"payload.mass": -1.0, "payload.inertia": "big"})
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    short = capsys.readouterr().err.splitlines()
    assert len(short) == 1 and "(and 1 more; --verbose lists them)" in short[0]
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "--verbose"]) == 2
    long = capsys.readouterr().err.splitlines()
    assert long[0] == short[0]
    assert any("payload.mass" in line for line in long[1:])
    assert any("payload.inertia" in line for line in long[1:])


def test_an_unexpected_exception_is_one_line_with_its_own_exit_code(monkeypatch, capsys):
    import apfc.cli.demo

    def broken(args):
        raise KeyError("a bug")

    monkeypatch.setattr(apfc.cli.demo, "run", broken)
    assert main(["demo"]) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "apfc demo: internal error: KeyError: 'a bug', rerun with --debug for the traceback"]
    assert len({EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_DIVERGED, 0, 1}) == 5
    for argv in (["--debug", "demo"], ["demo", "--debug"]):
        assert main(argv) == EXIT_INTERNAL
        err = capsys.readouterr().err
        assert "Traceback (most recent call last)" in err and "in broken" in err


def test_the_contract_holds_in_a_real_process(tmp_path):
    """The same through `python -m apfc.cli`: the interpreter adds nothing to stderr."""
    path = _bad_scenario(tmp_path, **{"sensing.seed": 2**64})
    done = subprocess.run([sys.executable, "-m", "apfc.cli", "check-gains", str(path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == EXIT_BAD_INPUT
    assert len(done.stderr.splitlines()) == 1 and "sensing.seed" in done.stderr, done.stderr




@pytest.mark.parametrize("argv", [["simulate"], ["nonesuch"], ["sweep", "s.toml", "--workers", "two"]])
def test_a_bad_command_line_is_one_line_too(capsys, argv):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and ": error: " in lines[0] and "--help" in lines[0], lines


def test_an_unknown_controller_is_one_line_naming_the_known_ones(capsys):
    # The registry, not argparse, knows the controllers (a registered one is accepted too).
    assert main(["simulate", "x.toml", "--controller", "lqr"]) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "unknown controller 'lqr'" in lines[0], lines
    assert "adaptive_paper" in lines[0]
