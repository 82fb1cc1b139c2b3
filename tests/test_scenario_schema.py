"""Scenario files, the schema: the shipped paper scenario loads with its documented values,
and every kind of invalid file (fields, robot, gains, timing, friction, the file itself)
is rejected with a ValueError naming the file, the field and the problem."""

from __future__ import annotations

import math
import re
import shutil
import tomllib

import numpy as np
import pytest

from apfc.robot import builtin as robots
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import CONTROLLERS, simulate

from scenario_helpers import (  # noqa: F401 (doc is a fixture)
    JOINTS, SHORT, delete_in, doc, dump_toml, load, load_and_run, paper_document, set_in, write)


# -- the writer itself -----------------------------------------------------------------------


def test_the_toml_writer_round_trips_the_shipped_file():
    document = paper_document()
    assert tomllib.loads(dump_toml(document)) == document
    special = {"a": {"x": math.inf, "s": 'quote " and \\ and\nnewline', "k-ey": [[1, 2.5]]},
               "t": [{"joint": "j", "b": True}]}
    back = tomllib.loads(dump_toml(special))
    assert back == special


# -- the shipped scenario ---------------------------------------------------------------------


def test_shipped_paper_scenario_loads_with_its_documented_values():
    scenario = Scenario.from_toml(PAPER_SCARA)
    assert scenario.name == "paper_scara"
    assert scenario.source == str(PAPER_SCARA)
    assert scenario.robot.name == "scara" and scenario.robot.urdf is None
    assert scenario.robot.payload_offset == [0.0, 0.0, 0.0]
    robot = scenario.robot_model()
    assert robot.joint_names == JOINTS
    assert robot.payload_frame == "tool_flange"
    assert (scenario.payload.mass, scenario.payload.inertia) == (2.34, 0.0243)

    assert scenario.timing.duration == 2.2
    assert scenario.timing.control_period == 1e-3
    assert scenario.timing.plant_step == 1e-3
    assert scenario.timing.substeps == 1
    assert scenario.timing.plant_method == "rosenbrock2"
    assert scenario.timing.plant_tolerance == 1e-3

    assert scenario.reference.kind == "back_and_forth"
    assert scenario.reference.start == [-0.5, 0.6, 0.05, -1.0]
    assert scenario.reference.amplitude == [1.0, -1.2, 0.1, 2.0]
    reference = scenario.reference_samples()
    assert reference.n_joints == 4 and reference.n_samples == 2201
    np.testing.assert_allclose(reference.q[0], scenario.reference.start)

    # Four friction tables, in joint order, each the LuGre model of its table.
    assert [f.joint for f in scenario.friction] == JOINTS
    tables = paper_document()["friction"]
    for table, model in zip(tables, scenario.friction_models(), strict=True):
        for name in ("Fc", "Fs", "vs", "Fv"):
            assert getattr(model, name) == tuple(table[name])
        assert (model.sigma0, model.sigma1) == (table["sigma0"], table["sigma1"])
    theta_FS, theta_FD = scenario.true_friction_parameters()
    assert theta_FS.shape == (4, 8) and np.all(np.isfinite(theta_FS))
    assert theta_FD.shape == (4, 2) and not theta_FD.any()

    # The gains (tuned, so not pinned here): all given, PID's K_P = K_S Lambda, K_D = K_S.
    gains = scenario.controllers
    assert gains.pid.Kd == gains.K_S
    np.testing.assert_allclose(gains.pid.Kp, np.multiply(gains.K_S, gains.Lambda))
    assert gains.adaptive.friction_velocity in ("measured", "desired")


def test_a_short_copy_of_the_paper_scenario_runs_with_every_controller(tmp_path):
    document = paper_document()
    document["timing"]["duration"] = SHORT
    document["reference"]["amplitude"] = [0.0, 0.0, 0.0, 0.0]  # hold still
    scenario = load(tmp_path, document)
    for controller in CONTROLLERS:
        result = simulate(scenario, controller)
        assert result.q.shape == (201, 4)
        assert np.all(np.isfinite(result.q))


def test_a_urdf_robot_relative_to_the_scenario_file_loads(tmp_path, doc):
    shutil.copy(robots.SCARA_URDF, tmp_path / "arm.urdf")
    doc["robot"] = {"urdf": "arm.urdf", "payload_frame": "tool_flange"}
    scenario = load(tmp_path, doc)
    assert scenario.robot_model().joint_names == JOINTS
    assert scenario.robot_model().payload_frame == "tool_flange"


def test_no_friction_tables_is_a_frictionless_plant(tmp_path, doc):
    del doc["friction"]
    scenario = load(tmp_path, doc)
    assert scenario.friction_models() == []
    assert not scenario.true_friction_parameters()[0].any()


def test_friction_table_order_does_not_matter(tmp_path, doc):
    reference = load(tmp_path, doc)
    doc["friction"] = doc["friction"][::-1]
    reordered = Scenario.from_toml(write(tmp_path, doc, "reordered.toml"))
    assert [m.Fc for m in reordered.friction_models()] == \
        [m.Fc for m in reference.friction_models()]
    np.testing.assert_array_equal(reordered.true_friction_parameters()[0],
                                  reference.true_friction_parameters()[0])


# -- rejected at loading: missing, wrongly typed or unknown fields -----------------------------


@pytest.mark.parametrize("field, match", [
    ("payload.mass", r"payload\.mass: Field required"),
    ("payload.inertia", r"payload\.inertia: Field required"),
    ("controllers.K_S", r"controllers\.K_S: Field required"),
    ("controllers.adaptive.gamma_m", r"controllers\.adaptive\.gamma_m: Field required"),
    ("controllers.pid", r"controllers\.pid: Field required"),
    ("reference", r"reference: Field required"),
    ("reference.start", r"reference\.back_and_forth\.start: Field required"),
    ("friction.0.sigma0", r"friction\.0\.sigma0: Field required"),
    ("name", r"name: Field required"),
    ("robot", r"robot: Field required"),
])
def test_a_missing_required_field_is_rejected(tmp_path, doc, field, match):
    delete_in(doc, field)
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


@pytest.mark.parametrize("field, value, match", [
    ("payload.mass", "heavy", r"payload\.mass: Input should be a valid number"),
    ("payload.inertia", [0.02], r"payload\.inertia: Input should be a valid number"),
    ("timing.plant_step", "fast", r"timing\.plant_step: Input should be a valid number"),
    ("controllers.Lambda", "twenty-five", r"controllers\.Lambda.*valid number"),
    ("friction.1.sigma0", "stiff", r"friction\.1\.sigma0: Input should be a valid number"),
    ("reference.start", [0.0, "a", 0.0, 0.0], r"reference\.back_and_forth\.start\.1: "
                                              r"Input should be a valid number"),
    ("robot.name", 3, r"robot\.name: Input should be a valid string"),
    ("friction.0.joint", 1, r"friction\.0\.joint: Input should be a valid string"),
    ("controllers.adaptive.friction_velocity", "measurd",
     r"controllers\.adaptive\.friction_velocity: Input should be 'measured' or 'desired'"),
])
def test_a_wrong_type_is_rejected(tmp_path, doc, field, value, match):
    set_in(doc, field, value)
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


@pytest.mark.parametrize("field, value", [
    ("payload.mass", "2.34"),
    ("payload.mass", True),
    ("timing.duration", "0.2"),
    ("controllers.K_S", "120"),
])
def test_a_number_written_as_a_string_or_boolean_is_rejected(tmp_path, doc, field, value):
    set_in(doc, field, value)
    with pytest.raises(ValueError, match=re.escape(field) + r".*valid number"):
        load(tmp_path, doc)


@pytest.mark.parametrize("rename, match", [
    (("controllers", "Lambda", "Lamda"), r"controllers\.Lamda: Extra inputs are not permitted"),
    (("payload", "mass", "mas"), r"payload\.mas: Extra inputs are not permitted"),
    (("timing", "plant_step", "plantstep"), r"timing\.plantstep: Extra inputs are not permitted"),
    (("controllers.adaptive", "Phi", "phi"),
     r"controllers\.adaptive\.phi: Extra inputs are not permitted"),
    (("friction.2", "sigma1", "sigma_1"), r"friction\.2\.sigma_1: Extra inputs are not permitted"),
])
def test_an_unknown_field_is_rejected(tmp_path, doc, rename, match):
    table_path, old, new = rename
    table = doc
    for part in table_path.split("."):
        table = table[int(part)] if isinstance(table, list) else table[part]
    table[new] = table.pop(old)
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


def test_an_unknown_top_level_table_is_rejected(tmp_path, doc):
    doc["frictions"] = doc["friction"]
    with pytest.raises(ValueError, match=r"frictions: Extra inputs are not permitted"):
        load(tmp_path, doc)


def test_the_error_names_the_file(tmp_path, doc):
    del doc["payload"]["mass"]
    path = write(tmp_path, doc)
    with pytest.raises(ValueError, match=re.escape(f"scenario '{path}' is invalid")):
        Scenario.from_toml(path)


# -- the robot --------------------------------------------------------------------------------


def test_an_unknown_robot_name_is_rejected(tmp_path, doc):
    doc["robot"]["name"] = "scarra"
    with pytest.raises(ValueError, match=r"robot.*unknown robot 'scarra'.*scara, panda, ur5"):
        load(tmp_path, doc)


def test_an_unknown_payload_frame_of_a_built_in_robot_is_rejected(tmp_path, doc):
    doc["robot"]["payload_frame"] = "gripper_tip"
    with pytest.raises(ValueError,
                       match=r"robot.*payload_frame 'gripper_tip' is not a frame of robot"):
        load(tmp_path, doc)


def test_an_unknown_payload_frame_of_a_urdf_robot_is_rejected(tmp_path, doc):
    shutil.copy(robots.SCARA_URDF, tmp_path / "arm.urdf")
    doc["robot"] = {"urdf": "arm.urdf", "payload_frame": "gripper_tip"}
    with pytest.raises(ValueError,
                       match=r"robot.*payload_frame 'gripper_tip' is not a frame of robot"):
        load(tmp_path, doc)


@pytest.mark.parametrize("robot, match", [
    ({"urdf": "arm.urdf"}, r"robot\.payload_frame is required with robot\.urdf"),
    ({"name": "scara", "urdf": "arm.urdf", "payload_frame": "tool_flange"},
     r"exactly one of robot\.name .* or robot\.urdf"),
    ({"payload_frame": "tool_flange"}, r"exactly one of robot\.name .* or robot\.urdf"),
    ({"urdf": "missing.urdf", "payload_frame": "tool_flange"},
     r"robot.*URDF file '.*missing\.urdf' does not exist"),
    ({"name": "scara", "payload_offset": [0.0, 0.0]},
     r"robot\.payload_offset: List should have at least 3 items"),
])
def test_an_inconsistent_robot_table_is_rejected(tmp_path, doc, robot, match):
    shutil.copy(robots.SCARA_URDF, tmp_path / "arm.urdf")
    doc["robot"] = robot
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


def test_a_file_that_is_not_urdf_is_rejected(tmp_path, doc):
    (tmp_path / "arm.urdf").write_text("<robot name='x'><link name='a'/><joint/></robot")
    doc["robot"] = {"urdf": "arm.urdf", "payload_frame": "tool_flange"}
    with pytest.raises(ValueError, match=r"robot.*arm\.urdf' is not a valid URDF"):
        load(tmp_path, doc)


# -- gains, payload, timing ---------------------------------------------------------------------


@pytest.mark.parametrize("field, value, match", [
    ("controllers.K_S", 0.0, r"controllers\.K_S.*greater than 0"),
    ("controllers.K_S", [120.0, 0.0, 150.0, 1.0], r"controllers\.K_S.*\.1: .*greater than 0"),
    ("controllers.Lambda", -25.0, r"controllers\.Lambda.*greater than 0"),
    ("controllers.adaptive.Phi", 0.0, r"controllers\.adaptive\.Phi.*greater than 0"),
    ("controllers.pid.Kp", -1.0, r"controllers\.pid\.Kp.*greater than 0"),
    ("controllers.pid.Kp", [3000.0, -375.0, 3750.0, 25.0],
     r"controllers\.pid\.Kp.*\.1: .*greater than 0"),
    ("controllers.pid.Kd", 0.0, r"controllers\.pid\.Kd.*greater than 0"),
    ("controllers.pid.Ki", -1.0, r"controllers\.pid\.Ki.*greater than or equal to 0"),
    ("controllers.adaptive.gamma_m", -1.0,
     r"controllers\.adaptive\.gamma_m: .*greater than or equal to 0"),
    ("controllers.adaptive.v_sw", 0.0, r"controllers\.adaptive\.v_sw.*greater than 0"),
    ("controllers.K_S", math.inf, r"controllers\.K_S.*finite number"),
])
def test_a_non_positive_gain_is_rejected(tmp_path, doc, field, value, match):
    set_in(doc, field, value)
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


@pytest.mark.parametrize("field", ["payload.mass", "payload.inertia"])
def test_a_negative_payload_is_rejected(tmp_path, doc, field):
    set_in(doc, field, -0.1)
    with pytest.raises(ValueError, match=re.escape(field) + r": .*greater than or equal to 0"):
        load(tmp_path, doc)


def test_a_zero_payload_is_allowed(tmp_path, doc):
    doc["payload"] = {"mass": 0.0, "inertia": 0.0}
    assert load(tmp_path, doc).payload.mass == 0.0


@pytest.mark.parametrize("timing", [
    {"control_period": 1.5e-4, "plant_step": 1e-4},
    {"control_period": 1e-3, "plant_step": 3e-4},
    {"control_period": 1e-4, "plant_step": 1e-3},  # less than one plant step per period
])
def test_a_control_period_not_a_whole_multiple_of_the_plant_step_is_rejected(
        tmp_path, doc, timing):
    doc["timing"].update(timing, duration=0.003)
    with pytest.raises(ValueError, match=r"timing.*timing\.control_period \(.*\) must be a "
                                         r"whole multiple of timing\.plant_step"):
        load(tmp_path, doc)


@pytest.mark.parametrize("duration", [0.2005, 0.0004, 2.2e-3 + 1e-7])
def test_a_duration_not_a_whole_multiple_of_the_control_period_is_rejected(
        tmp_path, doc, duration):
    doc["timing"]["duration"] = duration
    with pytest.raises(ValueError, match=r"timing.*timing\.duration \(.*\) must be a whole "
                                         r"multiple of timing\.control_period"):
        load(tmp_path, doc)


@pytest.mark.parametrize("field, value", [
    ("timing.duration", 0.0), ("timing.control_period", -1e-3), ("timing.plant_step", 0.0)])
def test_a_non_positive_time_is_rejected(tmp_path, doc, field, value):
    set_in(doc, field, value)
    with pytest.raises(ValueError, match=re.escape(field) + r": .*greater than 0"):
        load(tmp_path, doc)


def test_commensurate_timing_is_accepted(tmp_path, doc):
    doc["timing"] = {"duration": 0.3, "control_period": 2e-3, "plant_step": 2.5e-4}
    assert load(tmp_path, doc).timing.substeps == 8


# -- friction tables ----------------------------------------------------------------------------


def test_a_friction_table_naming_an_unknown_joint_is_rejected(tmp_path, doc):
    doc["friction"][3]["joint"] = "joint5"
    with pytest.raises(ValueError, match=r"friction names unknown joint\(s\) joint5; the "
                                         r"robot's joints are joint1, joint2, joint3, joint4"):
        load(tmp_path, doc)


def test_a_friction_table_missing_a_joint_is_rejected(tmp_path, doc):
    del doc["friction"][1]
    with pytest.raises(ValueError, match=r"friction is missing joint\(s\) joint2"):
        load(tmp_path, doc)


def test_a_duplicate_friction_joint_is_rejected(tmp_path, doc):
    doc["friction"][3]["joint"] = "joint3"
    with pytest.raises(ValueError, match=r"friction.*joint\(s\) joint3 more than once"):
        load(tmp_path, doc)


@pytest.mark.parametrize("Fs, match", [
    ([0.60, 0.99], r"Fs \(positive direction\) = 0.6 must exceed Fc \(positive direction\)"),
    ([0.90, 0.50], r"Fs \(negative direction\) = 0.5 must exceed Fc \(negative direction\)"),
    (0.3, r"Fs \(positive direction\) = 0.3 must exceed Fc"),
])
def test_static_friction_not_above_coulomb_is_rejected(tmp_path, doc, Fs, match):
    doc["friction"][0]["Fs"] = Fs
    with pytest.raises(ValueError, match=r"friction of joint1: .*" + match):
        load(tmp_path, doc)


@pytest.mark.parametrize("field, value, match", [
    ("sigma0", 0.0, r"friction\.0\.sigma0: .*greater than or equal to 0\.01"),
    ("Fc", [0.6, 0.66, 0.7], r"friction\.0\.Fc.*at most 2 items"),
    ("vs", -0.05, r"friction\.0\.vs.*greater than or equal to 0\.00001"),
    ("v_max", math.nan, r"friction\.0\.v_max.*finite number"),
])
def test_a_bad_friction_parameter_is_rejected(tmp_path, doc, field, value, match):
    doc["friction"][0][field] = value
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


# -- per-joint gain lists of the wrong length ---------------------------------------------------

WRONG_LENGTH_GAINS = [
    # (field, value, a controller that uses it, the gain's name in the message)
    ("controllers.K_S", [120.0, 15.0, 150.0], "model_based", "K_S"),
    ("controllers.K_S", [120.0, 15.0, 150.0], "adaptive", "K_S"),
    ("controllers.Lambda", [25.0] * 5, "model_based", "Lambda"),
    ("controllers.pid.Kp", [3000.0, 375.0], "pid", "Kp"),
    ("controllers.pid.Ki", [1.0] * 5, "pid", "Ki"),
    ("controllers.pid.Kd", [1.0], "pid", "Kd"),
    ("controllers.pid.integral_limit", [1.0] * 3, "pid", "integral_limit"),
    ("controllers.adaptive.Phi", [0.005] * 3, "adaptive", "Phi"),
    ("controllers.adaptive.D_FM", [0.0] * 5, "adaptive_robust", "D_FM"),
    ("controllers.adaptive.Gamma_FS", [[1.0] * 8] * 3, "adaptive", "Gamma_FS"),
    ("controllers.adaptive.Gamma_FS", [1.0] * 8, "adaptive", "Gamma_FS"),
    ("controllers.adaptive.Gamma_FD", [[0.0] * 3] * 4, "adaptive", "Gamma_FD"),
    ("controllers.adaptive.v_sw", [[0.05, 0.05, 0.05]] * 4, "adaptive", "v_sw"),
]


@pytest.mark.parametrize("field, value, controller, gain", WRONG_LENGTH_GAINS)
def test_a_per_joint_gain_list_of_the_wrong_length_is_rejected(
        tmp_path, doc, field, value, controller, gain):
    set_in(doc, field, value)
    with pytest.raises(ValueError, match=rf"\b{gain}\b.*(4 numbers|list of 4|4 values)"):
        load_and_run(tmp_path, doc, controller)



# -- files ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("content", [
    "name = \"x\"\n[robot\nname = \"scara\"\n",
    "this is not = = toml",
    "{\"name\": \"json, not toml\"}",
])
def test_a_file_that_is_not_toml_is_rejected(tmp_path, content):
    path = tmp_path / "broken.toml"
    path.write_text(content)
    with pytest.raises(ValueError, match=r"scenario file '.*broken\.toml' is not valid TOML"):
        Scenario.from_toml(path)


def test_a_file_that_is_not_text_is_rejected(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00name = 1\x80")
    with pytest.raises(ValueError, match=r"scenario file '.*binary\.toml' is not valid TOML"):
        Scenario.from_toml(path)


def test_a_file_that_does_not_exist_is_rejected(tmp_path):
    with pytest.raises(ValueError, match=r"scenario file '.*nowhere\.toml' does not exist"):
        Scenario.from_toml(tmp_path / "nowhere.toml")


def test_a_directory_is_not_a_scenario_file(tmp_path):
    with pytest.raises(ValueError, match=r"is a directory") as caught:
        Scenario.from_toml(tmp_path)
    assert "does not exist" not in str(caught.value)
