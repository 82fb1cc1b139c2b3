"""Payload events (pick-up, drop) in the closed loop, their metrics, and their checks;
the rotor inertia (armature) in the plant and in the controllers' model."""

import tomllib

import numpy as np
import pinocchio as pin
import pytest

import apfc
from apfc import _core
from apfc.simulation.metrics import event_metrics
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, PICK_AND_PLACE
from apfc.simulation import CONTROLLERS, simulate


def document(path=PAPER_SCARA):
    return tomllib.loads(path.read_text())


def test_a_payload_event_changes_the_plants_H_by_exactly_dm_H_m_plus_dI_H_I(robot, rng):
    offset = robot.payload_offset
    plant = _core.PinocchioPlant(robot.core, 1.5, 0.01, [], 1e-4)
    model = robot.pinocchio_model()
    q = pin.randomConfiguration(model, np.maximum(model.lowerPositionLimit, -3),
                                np.minimum(model.upperPositionLimit, 3))
    plant.reset(q, np.zeros(robot.nv))
    H0 = np.array(plant.mass_matrix())
    plant.set_payload(4.0, 0.03, offset)
    H1 = np.array(plant.mass_matrix())
    terms = robot.terms(q, np.zeros(robot.nv))
    expected = (4.0 - 1.5) * terms.H_m + (0.03 - 0.01) * terms.H_I
    np.testing.assert_allclose(H1 - H0, expected, rtol=1e-9, atol=1e-12 * np.abs(H0).max())
    # and the new H is the augmented model's (pinocchio's own API)
    augmented = robot.augmented_model(4.0, 0.03)
    np.testing.assert_allclose(H1, pin.crba(augmented, augmented.createData(), q), rtol=1e-10,
                               atol=1e-12)


def test_an_event_at_t0_is_the_same_run_as_that_payload_from_the_start():
    with_event = document()
    with_event["payload_events"] = [{"t": 0.0, "mass": 1.0, "inertia": 0.01}]
    direct = document()
    direct["payload"] = {"mass": 1.0, "inertia": 0.01}
    a = simulate(Scenario.from_dict(with_event), "adaptive_paper")
    b = simulate(Scenario.from_dict(direct), "adaptive_paper")
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, rtol=1e-9, atol=1e-9)


def test_a_lighter_payload_takes_weight_off_the_vertical_joint_at_the_first_instant_after_it():
    doc = document()
    doc["payload_events"] = [{"t": 1.0005, "mass": 0.3, "inertia": 0.0243}]  # wrist inertia kept
    result = simulate(Scenario.from_dict(doc), "model_based")
    k = int(np.searchsorted(result.t, 1.0005))  # the first control instant >= t
    assert result.t[k] >= 1.0005 > result.t[k - 1]
    reference = simulate(Scenario.from_dict(document()), "model_based")
    # identical up to the event's instant (its state is reached before the payload changes)
    np.testing.assert_array_equal(result.q[:k + 1], reference.q[:k + 1])
    # then joint 3 (vertical, positive down) rises relative to the loaded run: the payload's
    # weight, unknown to the model-based controller, is gone
    assert result.q[k + 200, 2] < reference.q[k + 200, 2]


def test_event_metrics_against_a_hand_made_error():
    t = np.arange(0, 3.001, 0.01)
    q_d = np.zeros((len(t), 2))
    q = np.zeros((len(t), 2))
    q[(t >= 1.0) & (t < 1.3), 0] = 0.5   # joint 1 out of the band until 1.3 s
    q[t >= 2.5, 1] = 1.0                  # joint 2 out of it at the end
    metrics = event_metrics(t, q, q_d, [1.0, 2.0], band=[0.1, 0.1])
    assert metrics["reconvergence_time"][0] == pytest.approx(0.3)
    assert metrics["reconvergence_time"][1] is None  # never back inside
    segments = metrics["segments"]
    assert [s["t_start"] for s in segments] == pytest.approx([0.0, 1.0, 2.0])
    assert segments[0]["E_A"] == pytest.approx(0.5 * 0.5 * 0.01 / 1.0 / 2)  # one ramp sample
    expected = np.trapezoid(np.abs(q - q_d)[(t >= 2.0 - 1e-9)], t[t >= 2.0 - 1e-9], axis=0).mean()
    assert segments[2]["E_A"] == pytest.approx(expected / 1.0)


@pytest.fixture(scope="module")
def pick_and_place_runs():
    return {name: simulate(Scenario.from_toml(PICK_AND_PLACE), name) for name in CONTROLLERS}


def test_pick_and_place_has_cycles_of_pick_up_and_drop_and_reports_every_event(pick_and_place_runs):
    scenario = Scenario.from_toml(PICK_AND_PLACE)
    masses = [scenario.payload.mass] + [e.mass for e in scenario.payload_events]
    assert len(scenario.payload_events) >= 5
    assert masses[0] > 0 and all((a > 0) != (b > 0) for a, b in zip(masses, masses[1:]))
    assert np.all(scenario.robot_model().armature > 0)
    for result in pick_and_place_runs.values():
        events = result.metrics["events"]
        assert len(events["segments"]) == len(scenario.payload_events) + 1
        assert len(events["reconvergence_time"]) == len(scenario.payload_events)
        for value in events["reconvergence_time"]:
            assert value is None or 0.0 <= value <= scenario.timing.duration


@pytest.mark.parametrize("events, match", [
    ([{"t": 3.0, "mass": 0.0, "inertia": 0.0}], r"payload_events\[0\]\.t = 3 s is outside the run"),
    ([{"t": -0.1, "mass": 0.0, "inertia": 0.0}], r"payload_events\[0\]\.t .* outside the run"),
    ([{"t": 1.0, "mass": 0.0, "inertia": 0.0}, {"t": 0.5, "mass": 1.0, "inertia": 0.0}],
     r"payload_events\[1\]\.t = 0\.5 s must be later than payload_events\[0\]\.t"),
    ([{"t": 1.0, "mass": -1.0, "inertia": 0.0}], r"payload_events\[0\]\.mass must be finite and >= 0"),
    ([{"t": 1.0, "mass": 1.0, "inertia": float("nan")}], r"payload_events\[0\]\.inertia"),
    ([{"t": 1.0, "mass": 1.0}], r"payload_events\.0\.inertia: Field required"),
    ([{"t": 1.0, "mass": 1.0, "inertia": 0.0, "offset": [0.0, 0.1]}], r"payload_events\.0\.offset"),
])
def test_a_bad_payload_event_is_a_value_error_naming_it(events, match):
    doc = document()
    doc["payload_events"] = events
    with pytest.raises(ValueError, match=match):
        Scenario.from_dict(doc)


# -- rotor inertia ---------------------------------------------------------------------------

def test_armature_adds_diag_armature_to_H_R_as_pinocchios_crba_does(robot, rng):
    armature = rng.uniform(0.01, 0.5, robot.nv)
    geared = robot.with_armature(armature)
    np.testing.assert_array_equal(geared.armature, armature)
    model = robot.pinocchio_model()
    model.armature = armature
    for _ in range(3):
        q = pin.randomConfiguration(model, np.maximum(model.lowerPositionLimit, -3),
                                    np.minimum(model.upperPositionLimit, 3))
        v, vr, ar = (rng.normal(size=robot.nv) for _ in range(3))
        bare, terms = robot.terms(q, v), geared.terms(q, v)
        np.testing.assert_allclose(terms.H_R, pin.crba(model, model.createData(), q),
                                   rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(terms.H_R - bare.H_R, np.diag(armature), atol=1e-12)
        # the O(n) regressor pass the controllers use includes it too
        Y_R = geared.regressors(q, v, vr, ar).Y_R
        np.testing.assert_allclose(Y_R, terms.H_R @ ar + terms.C_R @ vr + terms.D_R,
                                   rtol=1e-9, atol=1e-9)


def test_the_plant_and_the_controllers_model_both_get_the_scenarios_armature():
    doc = document()
    doc["robot"]["armature"] = [0.3, 0.07, 4.0, 0.004]
    experiment = Scenario.from_dict(doc).build()
    q = experiment.reference.q[0]
    plant = _core.PinocchioPlant(experiment.robot.core, 0.0, 0.0, [], 1e-4)
    plant.reset(q, np.zeros(4))
    bare = apfc.robot.builtin.load("scara")
    H_bare = bare.terms(q, np.zeros(4)).H_R
    np.testing.assert_allclose(np.array(plant.mass_matrix()) - H_bare,
                               np.diag([0.3, 0.07, 4.0, 0.004]), atol=1e-12)


def test_built_in_armature_is_used_unless_the_scenario_gives_one():
    doc = document()
    assert "armature" not in doc["robot"]  # the shipped file uses the built-in values
    assert list(Scenario.from_dict(doc).robot_model().armature) == list(apfc.robot.builtin.ARMATURE["scara"])
    doc["robot"]["armature"] = 0.0
    assert np.all(Scenario.from_dict(doc).robot_model().armature == 0.0)


@pytest.mark.parametrize("armature, match", [
    (-0.1, r"robot: armature\[0\] must be finite and >= 0"),
    ([0.1, 0.1, -1.0, 0.1], r"robot: armature\[2\] must be finite and >= 0"),
    ([0.1, 0.1], r"armature .*4"),
    ("0.1", r"robot\.armature"),
])
def test_a_bad_armature_is_a_value_error_naming_it(armature, match):
    doc = document()
    doc["robot"]["armature"] = armature
    with pytest.raises(ValueError, match=match):
        Scenario.from_dict(doc)


def test_with_the_class_rotor_inertia_the_scara_without_payload_stays_stable():
    """Without armature and payload the wrist (9e-5 kg m^2) with K_S = 1 at 1 kHz is past
    the sampled loop's limit (test_ideal_loop: it diverges); the class armature fixes it."""
    doc = document()
    doc["payload"] = {"mass": 0.0, "inertia": 0.0}  # the file has the built-in class values
    scenario = Scenario.from_dict(doc)
    for controller in CONTROLLERS:
        result = simulate(scenario, controller)
        assert np.all(np.isfinite(result.q)) and result.metrics["max_error"] < 0.05, controller
