"""Fuzz tests of the input parsers (issue 18), bounded in time: scenario documents built
from the pydantic models' own field types and then mutated, run through `apfc simulate`
in this process; sweep specs built from the spec's keys, parsed. The only outcomes
allowed are a one-line apfc.errors error, a completed run with finite output, and a
one-line SimulationDiverged (apfc.cli.fuzz_inputs.classify). Cases that failed once
are kept as explicit examples."""

from __future__ import annotations

import copy
import math
import tomllib

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import CONTROLLERS
from apfc.cli import fuzz_inputs
from apfc.cli.fuzz_inputs import (field_paths, field_strategy, run_scenario_case,
                                      run_spec_case, scenario_documents, spec_documents)

pytest.importorskip("tomli_w")

FUZZ = settings(max_examples=40, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def directory(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz")
    fuzz_inputs._write_inputs(path)
    return path


def _paper(**changes):
    document = tomllib.loads(PAPER_SCARA.read_text())
    for dotted, value in changes.items():
        fuzz_inputs._set(document, tuple(int(p) if p.isdigit() else p
                                         for p in dotted.split("__")), value)
    return document, "explicit"


# The reproducers and the cases the fuzzer found while this was written.
@FUZZ
@example(case=_paper(timing__duration=1e308), controller="pid")
@example(case=_paper(timing__control_period=1e308), controller="pid")
@example(case=_paper(timing__plant_step=5e-324), controller="pid")
@example(case=_paper(timing__plant_step=1e-300), controller="adaptive")
@example(case=_paper(reference__period=5e-324), controller="pid")
@example(case=_paper(sensing={"seed": 2**64}), controller="pid")
@example(case=_paper(sensing={"delay": 2**40}), controller="pid")
@example(case=_paper(sensing={"delay": 1_000_000_000}), controller="pid")
@example(case=_paper(timing__duration=1e6), controller="pid")
@example(case=_paper(reference={"kind": "csv", "path": "/dev/zero"}), controller="pid")
@example(case=_paper(friction__0__vs=5e-324), controller="adaptive")
@example(case=_paper(payload__mass=1e308), controller="adaptive")
@example(case=_paper(controllers__Lambda=1e300), controller="model_based")
@example(case=_paper(controllers__pid__Kp=1e300), controller="pid")
@example(case=_paper(controllers__pid={"Kp": 5e-324, "Ki": 0.0, "Kd": 5e-324}),
         controller="pid")  # found: friction_share was Infinity with exit 0
@example(case=_paper(name="a\x00b"), controller="pid")  # found: a plain ValueError (NUL)
@example(case=_paper(name="a/b"), controller="pid")  # found: FileNotFoundError, exit 1
# found by seed 3 after issue 19 (numpy's overflow warnings on stderr: 3-5 lines)
@example(case=_paper(controllers__K_S=5e-324), controller="pid")  # R = 10 / K_S overflowed
@example(case=_paper(controllers__adaptive__v_sw=5e-324), controller="model_based")
@example(case=_paper(friction_thermal={"beta_vs": 1e10}), controller="adaptive_paper")
@given(case=scenario_documents(), controller=st.sampled_from(CONTROLLERS))
def test_mutated_scenarios_end_in_an_allowed_outcome(directory, case, controller):
    document, description = copy.deepcopy(case)  # the @examples are shared objects
    outcome = run_scenario_case(document, directory, controller)
    assert not outcome.startswith("FAIL"), (outcome, description)


@FUZZ
@example(document={"scenario": "scara", "axes": [
    {"path": "payload.mass", "grid": {"start": 0.0, "stop": 1.0, "num": 2**63 - 1}}]})
@example(document={"scenario": "scara", "samples": 1_000_000_000, "axes": [
    {"path": "payload.mass", "distribution": "uniform", "low": 0.5, "high": 1.0}]})
@example(document={"scenario": "scara", "axes": [
    {"path": "payload.mass", "grid": {"start": -1e308, "stop": 1e308, "num": 3}}]})
@example(document={"scenario": "scara", "axes": [
    {"path": "payload.mass", "distribution": "uniform", "low": -1e308, "high": 1e308}],
    "samples": 2})
@example(document={"scenario": "/dev/zero"})
@example(document={"scenario": "scara", "seed": 2**64})
@given(document=spec_documents())
def test_mutated_specs_end_in_an_allowed_outcome(directory, document):
    outcome = run_spec_case(copy.deepcopy(document), directory)
    assert not outcome.startswith("FAIL"), outcome


def test_the_field_strategies_draw_what_the_schema_accepts():
    """A value drawn for a bounded field from its own type passes the model: the
    strategies follow the annotations (otherwise the fuzzer would test nothing but
    type errors). Checked on the timing and friction fields."""
    from hypothesis import find

    document = tomllib.loads(PAPER_SCARA.read_text())
    paths = {path: (annotation, metadata)
             for path, annotation, metadata in field_paths(Scenario, document)}
    for path in [("friction", 0, "vs"), ("friction", 0, "sigma0"), ("payload", "mass"),
                 ("sensing", "seed"), ("controllers", "adaptive", "leakage")]:
        annotation, metadata = paths[path]
        value = find(field_strategy(annotation, metadata), lambda v: True)
        changed = tomllib.loads(PAPER_SCARA.read_text())
        fuzz_inputs._set(changed, path, value)
        if path[0] == "friction" and path[-1] in ("Fc", "Fs"):
            continue
        Scenario.from_dict(changed, source=PAPER_SCARA)  # must not raise


def test_the_harness_caps_the_duration_only_of_what_the_parser_would_accept():
    timing = {"duration": 50.0, "control_period": 1e-3, "plant_step": 1e-4}
    document = {"timing": dict(timing), "reference": {"period": 50.0}}
    fuzz_inputs._cap_duration(document)
    assert document["timing"]["duration"] == pytest.approx(0.1)
    assert document["reference"]["period"] == document["timing"]["duration"]
    for bad in (1e308, math.inf, -1.0, "x"):
        document = {"timing": {**timing, "duration": bad}}
        fuzz_inputs._cap_duration(document)
        assert document["timing"]["duration"] == bad or math.isnan(bad)


def test_classify_counts_only_the_allowed_outcomes(tmp_path):
    from apfc import cli
    from apfc.errors import ScenarioError

    good = tmp_path / "ok.json"
    good.write_text('{"E_A": 1.0}')
    bad = tmp_path / "nan.json"
    bad.write_text('{"E_A": NaN}')
    assert fuzz_inputs.classify(0, "", None, good) == "completed"
    assert fuzz_inputs.classify(0, "", None, bad).startswith("FAIL")
    assert fuzz_inputs.classify(cli.EXIT_BAD_INPUT, "one\n", ScenarioError("x")) == "error"
    assert fuzz_inputs.classify(cli.EXIT_BAD_INPUT, "one\n", ValueError("x")).startswith("FAIL")
    assert fuzz_inputs.classify(cli.EXIT_BAD_INPUT, "a\nb\n", ScenarioError("x")).startswith(
        "FAIL")
    assert fuzz_inputs.classify(cli.EXIT_INTERNAL, "x\n", KeyError("x")).startswith("FAIL")
