"""The controller registry (apfc.controllers.registry) drives the API, the CLI, reproduce, the sweeps
and the gains check; the default law is the recommended variant of apfc.controllers.variants; bad
names and fields get one-line errors naming what is wrong."""

import tomllib

import numpy as np
import pytest

import apfc
from apfc import controllers
from apfc.controllers import registry, variants
from apfc.cli import main
from apfc.errors import GainsError, ScenarioError
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

PAPER = tomllib.loads(PAPER_SCARA.read_text())


def short(document=None):
    """The paper's scenario (one cycle of 2.2 s: a shorter cycle would be a faster motion)."""
    return {**(document or PAPER)}


def with_adaptive(**fields):
    document = short()
    document["controllers"] = {**PAPER["controllers"],
                               "adaptive": {**PAPER["controllers"]["adaptive"], **fields}}
    return document


@pytest.fixture
def dummy():
    """A PID with half the gains, registered for the test only."""
    def build(experiment):
        p = experiment.scenario.controllers.pid
        return controllers.pid(experiment.robot.nv, 0.5 * np.asarray(p.Kp), p.Ki,
                               0.5 * np.asarray(p.Kd), p.integral_limit,
                               experiment.timing.control_period)

    def check(scenario, payload_scale=2.0, delay=False):
        from apfc.gains import check_scenario_law
        return check_scenario_law(scenario, "pid", payload_scale, delay)

    registry.register(registry.Entry("half_pid", "half PID", build, "pid", False, check))
    yield "half_pid"
    registry.unregister("half_pid")


def test_a_registered_controller_is_seen_by_the_api_the_cli_reproduce_and_the_sweeps(
        dummy, tmp_path, capsys):
    from apfc.simulation import CONTROLLERS
    from apfc.studies.reproduce import run_all, summary
    from apfc.sweep.spec import SweepSpec

    assert dummy in CONTROLLERS and registry.label(dummy) == "half PID"
    scenario = Scenario.from_dict(short(), source=PAPER_SCARA)
    ours = simulate(scenario, dummy)
    # the independent expectation: the core's PID with those gains, through the same loop
    # its own gains, not the PID's: the halved gains track worse
    assert ours.metrics["E_A"] > apfc.simulate(scenario, "pid").metrics["E_A"]
    assert main(["simulate", str(PAPER_SCARA), "--controller", dummy, "--out", str(tmp_path / "o"),
                 "--json", "-"]) == 0
    assert '"controller": "half_pid"' in capsys.readouterr().out
    results, diverged = run_all(scenario)
    assert dummy in results and dummy in summary(scenario, results, diverged)["controllers"]
    spec = SweepSpec.from_dict({"name": "d", "scenario": "scara", "controllers": [dummy]})
    assert spec.controllers == (dummy,)
    from apfc.gains import check_scenario
    assert any(loop.controller == dummy for loop in check_scenario(scenario).loops)


def test_an_unknown_controller_is_one_line_naming_it_and_the_known_ones(tmp_path, capsys):
    scenario = Scenario.from_dict(short(), source=PAPER_SCARA)
    with pytest.raises(ScenarioError) as caught:
        simulate(scenario, "adaptve")
    message = str(caught.value)
    assert "\n" not in message and "'adaptve'" in message and "controller" in message
    assert all(name in message for name in registry.names())
    assert main(["simulate", str(PAPER_SCARA), "--controller", "adaptve",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown controller 'adaptve'" in err


def test_the_default_is_the_recommended_variant_and_the_paper_law_is_the_table_as_given():
    scenario = Scenario.from_dict(short(), source=PAPER_SCARA)
    default = simulate(scenario)
    assert default.controller == registry.DEFAULT == "adaptive"
    # independent: the recommended variant written into the table, run as given
    pasted = variants.scenario_with(scenario, "recommended", "ideal")
    np.testing.assert_array_equal(default.q, simulate(pasted, registry.PAPER).q)
    # the paper's law: (18) with the table's gains and no modification, built by hand
    paper = simulate(scenario, registry.PAPER)
    a, c = scenario.controllers.adaptive, scenario.controllers
    law = controllers.adaptive(scenario.robot_model(), c.Lambda, c.K_S, Phi=a.Phi, D_FM=a.D_FM,
                               gamma_m=a.gamma_m, gamma_I=a.gamma_I, Gamma_FS=a.Gamma_FS,
                               Gamma_FD=a.Gamma_FD, v_sw=scenario.build().v_sw,
                               dt=scenario.timing.control_period)
    assert law.num_estimates == paper.estimates.shape[1]
    assert not np.array_equal(default.q, paper.q)


def test_a_field_the_table_sets_itself_overrides_the_default_laws_rule():
    box = [0.0, 3.0]
    scenario = Scenario.from_dict(with_adaptive(m_bounds=box), source=PAPER_SCARA)
    assert variants.default_modifications(scenario)["m_bounds"] == box
    plain = Scenario.from_dict(short(), source=PAPER_SCARA)
    rated = variants.RATED_LOAD_FACTOR * plain.payload.mass
    assert variants.default_modifications(plain)["m_bounds"] == [0.0, rated]


@pytest.mark.parametrize("field, value", [("regressor", "measured"), ("composite", False),
                                          ("composite_gain", "gradient"),
                                          ("composite_step", "explicit"),
                                          ("include_C_I", False)])
def test_a_paper_law_field_on_the_default_law_is_one_line_naming_it(field, value):
    scenario = Scenario.from_dict(with_adaptive(**{field: value}), source=PAPER_SCARA)
    with pytest.raises(variants.DefaultLawFieldError) as caught:
        simulate(scenario)
    message = str(caught.value)
    assert "\n" not in message and f"controllers.adaptive.{field}" in message
    assert "adaptive_paper" in message
    simulate(scenario, registry.PAPER)  # the paper's law takes it


def test_an_option_that_another_needs_is_one_line_naming_the_missing_one():
    # least squares needs theta_FS in the composite regression (composite_friction)
    document = with_adaptive(composite=True, composite_gain="least_squares")
    with pytest.raises(GainsError) as caught:
        Scenario.from_dict(document, source=PAPER_SCARA)
    message = str(caught.value)
    assert "\n" not in message and "composite_friction" in message
    # composite_friction needs composite
    with pytest.raises(GainsError, match="composite_friction needs composite"):
        Scenario.from_dict(with_adaptive(composite_friction=True), source=PAPER_SCARA)


def test_the_built_in_controllers_cannot_be_unregistered_or_registered_twice():
    with pytest.raises(ValueError, match="built in"):
        registry.unregister("pid")
    with pytest.raises(ValueError, match="registered already"):
        registry.register(registry.get("pid"))
    with pytest.raises(ScenarioError, match="unknown controller"):
        registry.unregister("nothing")


def test_a_dumped_scenario_runs_the_default_law_as_the_file_does():
    scenario = Scenario.from_dict(short(), source=PAPER_SCARA)
    dumped = Scenario.from_dict(scenario.model_dump(exclude={"source"}), source=PAPER_SCARA)
    assert variants.default_modifications(dumped) == variants.default_modifications(scenario)
    # a dump of a table with its own box keeps the box
    boxed = Scenario.from_dict(with_adaptive(m_bounds=[0.0, 3.0]), source=PAPER_SCARA)
    again = Scenario.from_dict(boxed.model_dump(exclude={"source"}), source=PAPER_SCARA)
    assert variants.default_modifications(again)["m_bounds"] == [0.0, 3.0]


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.text(max_size=30), st.integers(), st.none(), st.floats()))
def test_any_name_that_is_not_registered_is_one_line_naming_it(name):
    if isinstance(name, str) and name in registry.names():
        return
    with pytest.raises(ScenarioError) as caught:
        registry.get(name)
    message = str(caught.value)
    assert message.startswith("controller: unknown controller ") and repr(name) in message
    assert "\n" not in message  # repr() escapes a newline in the name
