"""Issue 18's reproducers, each a regression test: every one of them once gave an
OverflowError, a TypeError, a MemoryError or a silent NaN; each now gives one line of an
apfc.errors error naming the file and the field (and, for work too large to run, the
limit and the size it would take). Also: the friction ranges keep the model finite at
every corner, and each reproducer is one line in the command line (the contract itself:
tests/test_cli_contract.py)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import apfc
import apfc.sweep
from apfc import _core, scenario as scenario_module
from apfc.cli import EXIT_BAD_INPUT, main
from apfc.friction import LuGre, PiecewiseLinearFriction
from apfc.scenario import FRICTION_RANGES, Scenario
from scenario_helpers import doc, paper_document, set_in, write  # noqa: F401 - doc: a fixture


def _rejected(tmp_path, document, kind, *fields):
    """Load the document from a file: the error is `kind`, one line, and names the file
    and every one of `fields`."""
    path = write(tmp_path, document)
    with pytest.raises(kind) as caught:
        Scenario.from_toml(path)
    message = str(caught.value)
    assert "\n" not in message, message
    assert str(path) in message, message
    for field in fields:
        assert field in message, (field, message)
    return message


# -- the reproducers: OverflowError from round(inf) -------------------------------

@pytest.mark.parametrize("dotted, value, field", [
    ("timing.duration", 1e308, "timing"),
    ("timing.control_period", 1e308, "timing"),
    ("timing.plant_step", 5e-324, "timing"),
    ("timing.plant_step", 1e-300, "timing"),  # a TypeError at simulate, once
])
def test_timing_ratios_that_overflow_are_a_scenario_error(tmp_path, doc, dotted, value, field):
    set_in(doc, dotted, value)
    message = _rejected(tmp_path, doc, apfc.ScenarioError, field)
    assert "limit" in message


def test_a_reference_period_that_overflows_is_a_trajectory_error(tmp_path, doc):
    doc["reference"]["period"] = 5e-324
    message = _rejected(tmp_path, doc, apfc.TrajectoryError, "reference", "reference.period")
    assert "limit" in message


# -- TypeError: integers the core cannot hold ----------------------------------------------

@pytest.mark.parametrize("field, value", [("seed", 2**64), ("delay", 2**40),
                                          ("delay", 1_000_000_000), ("delay", -1),
                                          ("seed", -1)])
def test_sensing_integers_beyond_the_core_are_a_scenario_error(tmp_path, doc, field, value):
    doc["sensing"] = {field: value}
    _rejected(tmp_path, doc, apfc.ScenarioError, f"sensing.{field}")


def test_the_largest_seed_and_delay_still_build(tmp_path, doc):
    doc["sensing"] = {"seed": scenario_module.MAX_SEED, "delay": 3}
    built = Scenario.from_toml(write(tmp_path, doc)).build()
    assert built.sensing.seed == 2**64 - 1 and built.sensing.delay == 3


# -- MemoryError: work too large to run -----------------------------------------------------

def test_a_long_duration_states_the_limit_and_the_size(tmp_path, doc):
    doc["timing"]["duration"] = 1e6  # 1e9 control periods; once a MemoryError
    message = _rejected(tmp_path, doc, apfc.TrajectoryError, "reference", "timing.control_period")
    # The size it would take: 1e9 + 1 samples of (t, q, v, a) for 4 joints, 8 bytes each.
    size = (1e6 / 1e-3 + 1) * (3 * 4 + 1) * 8 / 2**30
    assert f"{size:.3g} GiB" in message and "4 GiB" in message


def test_a_long_repeated_reference_is_refused_before_its_logs_are_allocated(tmp_path, doc):
    """One short cycle builds; the run's logs would not fit: simulate refuses at once,
    stating the size (reference and logs, 8 bytes a number)."""
    doc["reference"]["period"] = 0.2
    doc["timing"]["duration"] = 0.2 * 1_000_000  # 2e8 control instants
    scenario = Scenario.from_toml(write(tmp_path, doc))
    samples = scenario.build().reference.n_samples
    with pytest.raises(apfc.ScenarioError) as caught:
        apfc.simulate(scenario, "pid")
    message = str(caught.value)
    n = 4
    size = samples * ((1 + 3 * n) + (2 + 11 * n) + (2 + 10 * n)) * 8 / 2**30
    assert f"{samples} control instants" in message and f"{size:.3g} GiB" in message
    assert "4 GiB" in message and "\n" not in message


def test_more_plant_steps_than_the_limit(tmp_path, doc):
    # 1e8 control periods of 1e-5 s with 1000 substeps: 1e11 plant steps.
    doc["timing"].update(duration=1000.0, control_period=1e-5, plant_step=1e-8)
    message = _rejected(tmp_path, doc, apfc.ScenarioError, "plant steps")
    assert "1e+11" in message and "1e+10" in message


# -- CSV references: regular files under a size limit ---------------------------------------

def test_a_csv_reference_at_dev_zero_is_refused(tmp_path, doc):
    doc["reference"] = {"kind": "csv", "path": "/dev/zero"}  # once read until memory ran out
    message = _rejected(tmp_path, doc, apfc.TrajectoryError, "reference", "/dev/zero")
    assert "not a regular file" in message


def test_a_csv_reference_over_the_size_limit_is_refused(tmp_path, doc):
    big = tmp_path / "big.csv"
    with big.open("wb") as stream:  # sparse: no disk used
        stream.truncate(apfc.trajectory.MAX_CSV_BYTES + 1)
    doc["reference"] = {"kind": "csv", "path": "big.csv"}
    message = _rejected(tmp_path, doc, apfc.TrajectoryError, "big.csv")
    assert "64 MiB" in message


def test_a_scenario_file_that_is_a_device_or_too_large(tmp_path):
    with pytest.raises(apfc.ScenarioError, match="is not a regular file"):
        Scenario.from_toml("/dev/zero")
    big = tmp_path / "big.toml"
    with big.open("wb") as stream:
        stream.truncate(scenario_module.MAX_FILE_BYTES + 1)
    with pytest.raises(apfc.ScenarioError, match="over the limit of 16 MiB"):
        Scenario.from_toml(big)


# -- friction: vs = 5e-324 once exited 0 with NaN metrics -------------------------------------

@pytest.mark.parametrize("parameter, value", [
    ("vs", 5e-324), ("vs", [0.05, 5e-324]), ("sigma0", 1e-300), ("sigma0", 1e300),
    ("Fs", 1e300), ("Fv", 5e-324), ("v_max", 1e308), ("sigma1", 1e-320)])
def test_friction_outside_its_physical_range_is_refused(tmp_path, doc, parameter, value):
    doc["friction"][0][parameter] = value
    low, high = FRICTION_RANGES[parameter]
    message = _rejected(tmp_path, doc, apfc.ScenarioError, f"friction.0.{parameter}")
    # "Input should be greater than or equal to 0.00001": the range's end, in pydantic's words
    bound = float(message.split(" equal to ")[1].split()[0])
    assert bound in (low, high), message


def _lugre(values):
    return LuGre(values["sigma0"], values["sigma1"], values["Fv"], values["Fc"], values["Fs"],
                 values["vs"])


def test_every_corner_of_the_friction_ranges_gives_a_finite_model():
    """At each of the 2^7 corners of FRICTION_RANGES (with Fs nudged above Fc, the LuGre
    model's own rule), the two lines (8)-(11) and the static curve are finite."""
    names = list(FRICTION_RANGES)
    corners = 0
    for corner in itertools.product((0, 1), repeat=len(names)):
        values = {name: FRICTION_RANGES[name][side] for name, side in zip(names, corner)}
        if values["Fs"] <= values["Fc"]:
            values["Fs"] = math.nextafter(values["Fc"], math.inf)
            if values["Fs"] > FRICTION_RANGES["Fs"][1]:  # Fc at its top: lower it instead
                values["Fc"] = math.nextafter(FRICTION_RANGES["Fs"][1], 0.0)
                values["Fs"] = FRICTION_RANGES["Fs"][1]
        model = PiecewiseLinearFriction.from_lugre(_lugre(values), values["v_max"])
        assert np.all(np.isfinite(model.theta_FS)), values
        speeds = np.array([-values["v_max"], -1e-9, 0.0, 1e-9, values["v_max"]])
        assert np.all(np.isfinite(_lugre(values).static_torque(speeds))), values
        corners += 1
    assert corners == 2 ** len(names)


@settings(max_examples=200, deadline=None)
@given(st.fixed_dictionaries({
    name: st.floats(*FRICTION_RANGES[name]) for name in FRICTION_RANGES}))
def test_any_friction_in_range_gives_a_finite_two_line_model(values):
    if not values["Fs"] > values["Fc"]:
        values["Fc"], values["Fs"] = sorted((values["Fc"], values["Fs"]))
        if values["Fs"] == values["Fc"]:
            values["Fs"] = math.nextafter(values["Fc"], math.inf)
    model = PiecewiseLinearFriction.from_lugre(_lugre(values), values["v_max"])
    assert np.all(np.isfinite(model.theta_FS))
    # (8): d1+ passes through (0, Fs) with the curve's slope at 0+, Fv - (Fs - Fc)/vs.
    a1, b1 = model.lines["d1+"]
    assert a1 == values["Fs"]
    assert b1 == pytest.approx(values["Fv"] - (values["Fs"] - values["Fc"]) / values["vs"],
                               rel=1e-12, abs=1e-12 * values["Fv"])


def test_the_shipped_scenarios_are_within_the_friction_ranges():
    from apfc.scenario.shipped import SCENARIOS

    for path in SCENARIOS.values():
        Scenario.from_toml(path)  # would raise if a shipped value were out of range


# -- no run exits 0 with non-finite output ------------------------------------------------------

def doctor_the_core_log(monkeypatch, edit):
    """_core.run_closed_loop, its log then changed in place by edit(log)."""
    real = _core.run_closed_loop

    def doctored(*args, **kwargs):
        log = real(*args, **kwargs)
        edit(log)
        return log

    monkeypatch.setattr(_core, "run_closed_loop", doctored)


def nan_tau_at_sample_7(log):
    log["tau"] = np.array(log["tau"], copy=True)
    log["tau"][7, 1] = np.nan


def nan_estimate_at_sample_9_flagged(log):
    log["estimates"] = np.array(log["estimates"], copy=True)
    log["estimates"][9, 3] = np.nan
    log["statistics"]["largest_estimate"][3] = np.inf  # as the core records it


@pytest.mark.parametrize("edit, controller, sample, name", [
    (nan_tau_at_sample_7, "pid", 7, "tau"),
    (nan_estimate_at_sample_9_flagged, "adaptive_paper", 9, "estimates"),
])
def test_a_run_whose_logs_stop_being_finite_is_a_divergence(monkeypatch, tmp_path, doc, edit,
                                                            controller, sample, name):
    """Whatever gets past the checks, a NaN in the logs is SimulationDiverged with the time
    of the first bad sample, not a result: the C++ loop's log is doctored to hold one. The
    estimates are checked again only when the core's statistics say that one was not finite
    (its largest |estimate| +inf, simulation._core_checked_logs): flagged so, they are found
    and named."""
    scenario = Scenario.from_toml(write(tmp_path, doc))
    doctor_the_core_log(monkeypatch, edit)
    with pytest.raises(apfc.SimulationDiverged) as caught:
        apfc.simulate(scenario, controller)
    t = np.asarray(caught.value.log["t"])
    assert caught.value.time == t[sample] and name in str(caught.value)


def test_friction_share_of_an_arm_at_rest_is_zero_not_nan():
    from apfc.simulation.metrics import friction_share

    t = np.linspace(0.0, 1.0, 11)
    assert friction_share(t, np.zeros((11, 2)), np.zeros((11, 2))) == 0.0
    assert friction_share(t, np.ones((11, 2)), 4 * np.ones((11, 2))) == pytest.approx(0.25)
    # Friction and no effort at all: undefined (None: null in JSON), once Infinity.
    assert friction_share(t, np.ones((11, 2)), np.zeros((11, 2))) is None


# -- found by the fuzzer (apfc.cli.fuzz_inputs, 10,000 scenarios) -------------------------

def test_pid_gains_so_small_that_no_torque_is_applied_give_finite_json(tmp_path, doc, capsys):
    """PID gains of 5e-324: every torque is 0, the prismatic joint falls against its
    friction, and the friction share was Infinity in the metrics JSON with exit 0."""
    import json

    doc["controllers"]["pid"] = {"Kp": 5e-324, "Ki": 0.0, "Kd": 5e-324}
    path = write(tmp_path, doc)
    out = tmp_path / "metrics.json"
    assert main(["simulate", str(path), "--controller", "pid", "--out", str(tmp_path / "o"),
                 "--json", str(out)]) == 0
    document = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(c))
    assert document["metrics"]["friction_share"] is None
    assert "friction share of the effort undefined (no effort)" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["a\x00b", "a/b", "../outside", "", "..", "x" * 101, "tab\t"])
def test_a_name_that_is_not_a_file_stem_is_refused(tmp_path, doc, name):
    """The name is the stem of the output files: a NUL was a plain ValueError from the OS,
    'a/b' a FileNotFoundError, '../outside' wrote beside --out."""
    doc["name"] = name
    _rejected(tmp_path, doc, apfc.ScenarioError, "name")


# -- the command line: one line for an expected error, a distinct code for a bug ---------------

@pytest.mark.parametrize("dotted, value", [
    ("timing.duration", 1e308), ("timing.plant_step", 5e-324), ("reference.period", 5e-324),
    ("timing.duration", 1e6), ("friction.0.vs", 5e-324), ("payload.mass", "heavy"),
    ("friction.0.Fc", [1.0, 2.0, 3.0])])
def test_the_cli_prints_one_line_for_each_reproducer(tmp_path, capsys, doc, dotted, value):
    set_in(doc, dotted, value)
    path = write(tmp_path, doc)
    for command in (["simulate", str(path), "--out", str(tmp_path / "o")],
                    ["check-gains", str(path)]):
        assert main(command) == EXIT_BAD_INPUT
        captured = capsys.readouterr()
        lines = captured.err.splitlines()
        assert len(lines) == 1, captured.err
        assert lines[0].startswith(f"apfc {command[0]}: error: ") and str(path) in lines[0]
        assert "Traceback" not in captured.err + captured.out


# -- sweep specs: num = 2**63 - 1 was an IndexError, samples = 1e9 a MemoryError ---------------

GRID = 'scenario = "scara"\n[[axes]]\npath = "payload.mass"\n'


@pytest.mark.parametrize("text, field", [
    (GRID + "grid = {start = 0.0, stop = 1.0, num = 9223372036854775807}\n", "grid.num"),
    ('scenario = "scara"\nsamples = 1000000000\n[[axes]]\npath = "payload.mass"\n'
     'distribution = "uniform"\nlow = 0.5\nhigh = 1.0\n', "'samples'"),
    (GRID + "grid = {start = 0.0, stop = 1.0, num = 1001}\n"
     "[[axes]]\npath = \"payload.inertia\"\ngrid = {start = 0.0, stop = 1.0, num = 1000}\n",
     "1e+06 runs"),
])
def test_sweep_specs_too_large_state_the_limit_in_one_line(tmp_path, capsys, text, field):
    path = tmp_path / "spec.toml"
    path.write_text(text)
    with pytest.raises(apfc.SweepSpecError) as caught:
        apfc.sweep.SweepSpec.from_toml(path)
    assert str(path) in str(caught.value) and field in str(caught.value)
    assert "1e+06" in str(caught.value) and "\n" not in str(caught.value)
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and str(path) in lines[0], lines


@pytest.mark.parametrize("text, field", [
    ('scenario = "scara"\nseeds = 1\n', "unknown key(s) seeds"),
    ('scenario = "scara"\nseed = 18446744073709551616\n', "'seed'"),
    (GRID + "grid = {start = -1e308, stop = 1e308, num = 3}\n", "not finite"),
    (GRID + 'distribution = "uniform"\nlow = -1e308\nhigh = 1e308\n', "overflows"),
    ("scenario = [", "not valid TOML"),
])
def test_every_spec_error_is_a_spec_error_naming_the_file(tmp_path, text, field):
    path = tmp_path / "spec.toml"
    path.write_text(text.replace("[[axes]]", "samples = 2\n[[axes]]")
                    if "distribution" in text else text)
    with pytest.raises(apfc.SweepSpecError) as caught:
        apfc.sweep.SweepSpec.from_toml(path)
    assert str(path) in str(caught.value) and field in str(caught.value), str(caught.value)
    assert "\n" not in str(caught.value)


def test_a_spec_at_dev_zero_is_refused():
    with pytest.raises(apfc.SweepSpecError, match="is not a regular file"):
        apfc.sweep.SweepSpec.from_toml("/dev/zero")
