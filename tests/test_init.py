"""`apfc init`, robots from any URDF (lock, frame type, continuous joints), and the
scenario's Python entry with an apfc.Robot.

Independent expectations: the URDF's own limits and frames read with pinocchio, the
Jacobian's singular values, apfc.gains.check on the written gains, and closed-loop runs."""

import copy
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from apfc import gains
from apfc.robot import builtin as robots
from apfc.cli import main
from apfc.robot import Robot
from apfc.scenario import Scenario
from apfc.simulation import CONTROLLERS, simulate

# Three arms of example-robot-data beyond the Panda and UR5, end to end.
ARMS = ("ur3", "z1", "xarm7")


@pytest.fixture(scope="module", params=ARMS)
def written(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("init") / f"{request.param}.toml"
    assert main(["init", "--robot", request.param, "-o", str(path)]) == 0
    return request.param, path


def test_written_scenario_loads_and_explains_itself(written):
    arm, path = written
    text = path.read_text()
    scenario = Scenario.from_toml(path)
    robot = scenario.robot_model()
    assert scenario.robot.name == arm
    for joint in robot.joint_names:
        assert f'joint = "{joint}"' in text
    assert text.count("PLACEHOLDER") >= 3
    for gain in ("K_S", "Lambda", "Phi", "Gamma_FD", "gamma_I", "Kp"):
        assert re.search(rf"#.*{gain}", text), gain


def test_reference_stays_inside_the_limits_away_from_singularities(written):
    arm, path = written
    scenario = Scenario.from_toml(path)
    robot = scenario.robot_model()
    model = robot.pinocchio_model()
    q = scenario.reference_samples().q
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    margin = np.minimum(0.1 * (upper - lower), 0.1 + 0 * lower)
    assert (q.min(axis=0) >= lower + margin - 1e-9).all()
    assert (q.max(axis=0) <= upper - margin + 1e-9).all()
    data = model.createData()
    frame = model.getFrameId(robot.payload_frame)
    sigma = min(np.linalg.svd(pin.computeFrameJacobian(model, data, qk, frame,
                                                       pin.LOCAL_WORLD_ALIGNED),
                              compute_uv=False)[-1] for qk in q[::100])
    assert sigma > 0.05


def test_written_gains_pass_the_check_over_twice_the_payload(written):
    _, path = written
    report = gains.check_scenario(Scenario.from_toml(path), payload_scale=2.0)
    assert not report.unsafe, report.format()


def test_written_gains_pass_check_gains_with_a_period_of_delay(written, capsys):
    """`apfc check-gains --delay`: the default controllers (PID, model-based, the default
    law) keep the margin with the torque one control period late."""
    _, path = written
    assert main(["check-gains", str(path), "--delay"]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("scale", [0.0, 0.5, 1.0, 2.0])
def test_every_controller_runs_over_the_payload_range(written, scale):
    """The sweep of [0, 2x] the placeholder payload: no controller diverges, and the
    adaptive law is at or below the PID (issue 12's goal)."""
    _, path = written
    document = Scenario.from_toml(path).model_dump(exclude={"source"})
    document["payload"]["mass"] *= scale
    document["payload"]["inertia"] *= scale
    scenario = Scenario.from_dict(document, source=path)
    errors = {c: simulate(scenario, c).metrics["E_A"] for c in CONTROLLERS}
    assert all(np.isfinite(list(errors.values())))
    assert errors["adaptive"] <= errors["pid"], errors


# -- bad input ------------------------------------------------------------------------------
def _fails(capsys, *argv):
    assert main(["init", *argv]) == 2
    return capsys.readouterr().err


def test_unknown_payload_frame_is_named(capsys, tmp_path):
    err = _fails(capsys, "--robot", "ur3", "--payload-frame", "flange_x", "-o",
                 str(tmp_path / "a.toml"))
    assert "'flange_x' is not a frame" in err and "tool0" in err


def test_unknown_locked_joint_is_named(capsys, tmp_path):
    err = _fails(capsys, "--robot", "ur3", "--lock", "elbow", "-o", str(tmp_path / "a.toml"))
    assert "unknown joint 'elbow'" in err and "elbow_joint" in err


def _scara_with_limits(tmp_path, joint, lower, upper):
    text = robots.SCARA_URDF.read_text()
    pattern = rf'(<joint name="{joint}".*?<limit[^>]*?)lower="[^"]*"([^>]*?)upper="[^"]*"'
    text, count = re.subn(pattern, rf'\1lower="{lower}"\2upper="{upper}"', text, flags=re.S)
    assert count == 1
    path = tmp_path / "scara_tight.urdf"
    path.write_text(text)
    return path


def test_limits_too_tight_for_motion_are_named(capsys, tmp_path):
    urdf = _scara_with_limits(tmp_path, "joint2", -0.05, 0.05)
    err = _fails(capsys, "--urdf", str(urdf), "--payload-frame", "tool_flange", "-o",
                 str(tmp_path / "a.toml"))
    assert "joint2" in err and "too tight" in err


def test_a_velocity_limit_of_zero_is_written_as_none_not_as_a_limit(tmp_path):
    # URDF authors write velocity="0" for "unspecified" (example-robot-data's double
    # pendulum): the reference's comment must not read "peak speed 0.97 (limit 0)".
    text = robots.SCARA_URDF.read_text()
    text, count = re.subn(r'(<joint name="joint2".*?<limit[^>]*?)velocity="[^"]*"',
                          r'\1velocity="0"', text, flags=re.S)
    assert count == 1
    urdf = tmp_path / "scara_no_speed_limit.urdf"
    urdf.write_text(text)
    out = tmp_path / "a.toml"
    assert main(["init", "--urdf", str(urdf), "--payload-frame", "tool_flange", "-o",
                 str(out)]) == 0
    lines = {line.split(":")[0].strip("# "): line for line in out.read_text().splitlines()
             if re.match(r"#   joint\d: ", line)}
    assert lines["joint2"].endswith("(no velocity limit in the URDF)")
    assert lines["joint1"].endswith("(limit 6.7)")  # the URDF's own


def test_a_control_period_too_long_for_any_gain_is_named(capsys, tmp_path):
    err = _fails(capsys, "--robot", "ur3", "--control-period", "0.1", "-o",
                 str(tmp_path / "a.toml"))
    assert "control period 0.1 s is too long" in err


def test_urdf_needs_a_payload_frame(capsys, tmp_path):
    err = _fails(capsys, "--urdf", str(robots.SCARA_URDF), "-o", str(tmp_path / "a.toml"))
    assert "--payload-frame" in err


def test_init_from_a_urdf_file_with_a_lock(tmp_path):
    path = tmp_path / "sub" / "scara3.toml"
    assert main(["init", "--urdf", str(robots.SCARA_URDF), "--payload-frame", "tool_flange",
                 "--lock", "joint3", "-o", str(path)]) == 0
    scenario = Scenario.from_toml(path)
    assert scenario.robot_model().joint_names == ["joint1", "joint2", "joint4"]
    assert scenario.robot.lock == ["joint3"]


# -- robots from any URDF -------------------------------------------------------------------
@pytest.mark.slow
def test_init_names_a_gripper_joint_that_was_not_locked(tmp_path, capsys):
    """z1's URDF moves its gripper with 'jointGripper': init keeps it as an arm joint and
    says how to lock it; locked, the note goes."""
    urdf = str(robots.urdf_path("z1"))
    common = ["init", "--urdf", urdf, "--payload-frame", "gripperStator", "--frame-type", "body"]
    assert main(common + ["-o", str(tmp_path / "z1.toml")]) == 0
    assert "note: joint 'jointGripper' looks like a gripper's" in capsys.readouterr().out
    assert main(common + ["--lock", "jointGripper", "-o", str(tmp_path / "z1_locked.toml")]) == 0
    assert "note:" not in capsys.readouterr().out


def test_ambiguous_frame_needs_a_frame_type():
    """z1's 'gripperStator' names a fixed joint and a body (pinocchio's own raw error
    otherwise: 'Several frames match the filter')."""
    path = robots.urdf_path("z1")
    model = pin.buildModelFromUrdf(str(path))
    types = sorted(str(f.type) for f in model.frames if f.name == "gripperStator")
    assert types == ["BODY", "FIXED_JOINT"]
    with pytest.raises(ValueError, match=r"'gripperStator' names 2 frames .*frame_type"):
        Robot.from_urdf(path, "gripperStator", lock=["jointGripper"])
    for frame_type in ("body", "fixed_joint"):
        robot = Robot.from_urdf(path, "gripperStator", frame_type=frame_type,
                                lock=["jointGripper"])
        assert robot.payload_frame == "gripperStator" and robot.nv == 6
    with pytest.raises(ValueError, match="0 frames of type 'joint'"):
        Robot.from_urdf(path, "gripperStator", frame_type="joint", lock=["jointGripper"])


def test_continuous_joints_run_end_to_end_on_the_pinocchio_plant():
    """Kinova's continuous joints (nq = 9, nv = 6 in pinocchio) load as revolute joints:
    nq = nv and the same mass matrix as pinocchio's continuous model."""
    path = robots.urdf_path("kinova")
    continuous = pin.buildModelFromUrdf(str(path))
    assert (continuous.nq, continuous.nv) == (9, 6)
    robot = robots.load("kinova")
    assert robot.nq == robot.nv == 6
    q = np.array([0.3, 2.9, 1.2, -0.4, 0.8, 0.2])
    q_continuous = np.concatenate([[np.cos(x), np.sin(x)] if continuous.joints[i + 1].nq == 2
                                   else [x] for i, x in enumerate(q)])
    data = continuous.createData()
    expected = pin.crba(continuous, data, q_continuous)
    expected = np.triu(expected) + np.triu(expected, 1).T
    np.testing.assert_allclose(robot.terms(q, np.zeros(6)).H_R, expected, atol=1e-10)


def test_a_model_with_nq_not_nv_is_rejected_at_scenario_load():
    from apfc.scenario.shipped import PAPER_SCARA

    model = pin.buildModelFromUrdf(str(robots.urdf_path("kinova")))
    robot = Robot.from_pinocchio(model, "j2s6s200_end_effector")  # terms work; plants do not
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source", "robot"})
    with pytest.raises(ValueError, match=r"j2s6s200_joint_1.*nq = 2 but nv = 1"):
        Scenario.from_dict(document, robot=robot)


def test_scenario_takes_an_apfc_robot(tmp_path):
    from apfc.scenario.shipped import PAPER_SCARA

    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source", "robot"})
    # the shipped scenario's arm, rotor inertia included, passed as a pinocchio model
    model = Scenario.from_toml(PAPER_SCARA).robot_model().pinocchio_model()
    robot = Robot.from_pinocchio(model, "tool_flange")
    scenario = Scenario.from_dict(copy.deepcopy(document), robot=robot)
    assert scenario.robot_model() is robot
    reference = simulate(Scenario.from_toml(PAPER_SCARA), "pid").metrics["E_A"]
    assert simulate(scenario, "pid").metrics["E_A"] == pytest.approx(reference, rel=1e-12)
    with pytest.raises(ValueError, match="not both"):
        Scenario.from_dict({**document, "robot": {"name": "scara"}}, robot=robot)
    with pytest.raises(ValueError, match="apfc.Robot"):
        Scenario.from_dict(document, robot=robot.pinocchio_model())


def test_scenario_lock_by_value_and_unknown_lock(tmp_path):
    from apfc.scenario.shipped import PAPER_SCARA

    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"})
    document["robot"]["lock"] = {"joint3": 0.05}
    # joint3 is gone from the model, so the file's friction for it is now unknown.
    with pytest.raises(ValueError, match=r"unknown joint\(s\) joint3; the robot's joints are "
                                         r"joint1, joint2, joint4"):
        Scenario.from_dict(copy.deepcopy(document))
    document["robot"]["lock"] = ["joint9"]
    with pytest.raises(ValueError, match="unknown joint 'joint9'"):
        Scenario.from_dict(document)


def test_friction_estimate_integrates_the_error_as_fast_as_the_pid_integral(written):
    """The rule Gamma_FS = K_S / T_i (apfc.gains): held at a constant error e (v = v_d = 0,
    the low-speed regime), the adaptive controller's friction estimate tau^_FS = a1 moves
    by Gamma_FS Lambda e per second (docs/method.md (18), S = Lambda e), and the PID's torque
    by K_I e. Both measured by stepping the C++ controllers with the written gains; equal on
    every joint where neither gain was halved for its sampled loop's margin."""
    from apfc.simulation import build_controller

    _, path = written
    scenario = Scenario.from_toml(path)
    c = scenario.controllers
    n = scenario.robot_model().nv
    dt = scenario.timing.control_period
    q_d = scenario.reference_samples().q[0]
    e = np.full(n, 1e-3)
    zero = np.zeros(n)
    pid, adaptive = build_controller(scenario, "pid"), build_controller(scenario, "adaptive_paper")
    taus, estimates = [], []
    for k in range(4):
        taus.append(np.asarray(pid.step(k * dt, q_d + e, zero, q_d, zero, zero)[0]))
        adaptive.step(k * dt, q_d + e, zero, q_d, zero, zero)
        theta_FS = np.asarray(adaptive.estimates_vector())[2:2 + 8 * n].reshape(n, 8)
        estimates.append(theta_FS[:, 0] + theta_FS[:, 4])  # a1+ or a1-: the one active at v = 0
    pid_rate = np.diff(taus, axis=0) / dt
    friction_rate = np.diff(estimates, axis=0) / dt
    np.testing.assert_allclose(pid_rate, np.tile(pid_rate[0], (3, 1)), rtol=1e-9)  # steady integration
    np.testing.assert_allclose(friction_rate, np.tile(friction_rate[0], (3, 1)), rtol=1e-9)
    Kp, Ki, K_S = (np.asarray(x, dtype=float) for x in (c.pid.Kp, c.pid.Ki, c.K_S))
    Gamma_FS = np.asarray(c.adaptive.Gamma_FS, dtype=float)
    full = (np.isclose(Ki, Kp / gains.INTEGRAL_TIME, rtol=2e-3)
            & np.isclose(Gamma_FS, K_S / gains.INTEGRAL_TIME, rtol=2e-3))
    assert full.sum() >= n - 1, (Ki, Kp, Gamma_FS, K_S)
    np.testing.assert_allclose(friction_rate[0][full], pid_rate[0][full], rtol=5e-3)
    assert (pid_rate[0] < 0).all()  # the integral pushes against a positive error


def test_init_writes_a_rotor_inertia_placeholder_from_the_effort_limits(written):
    """A robot without known rotor inertia gets ARMATURE_PER_EFFORT x the URDF's effort limit
    (read here with pinocchio), marked as a placeholder; --armature 0 gives none."""
    from apfc.scenario.init import ARMATURE_PER_EFFORT

    arm, path = written
    scenario = Scenario.from_toml(path)
    robot = scenario.robot_model()
    urdf = pin.buildModelFromUrdf(str(robots.urdf_path(arm)))
    effort = {urdf.names[j]: urdf.effortLimit[urdf.joints[j].idx_v]
              for j in range(1, urdf.njoints)}
    expected = [ARMATURE_PER_EFFORT * effort[name] for name in robot.joint_names]
    np.testing.assert_allclose(robot.armature, expected, rtol=5e-3)
    assert re.search(r"# PLACEHOLDER rotor inertia", path.read_text())


@pytest.mark.slow
def test_init_with_rotor_inertia_gives_the_light_wrist_larger_safe_gains(tmp_path):
    """--armature goes into the scenario (plant and model) and into suggest(): the wrist's
    safe K_S grows with its smallest inertia. --armature 0 is the bare URDF."""
    bare, loaded = tmp_path / "bare.toml", tmp_path / "armature.toml"
    assert main(["init", "--robot", "ur3", "--armature", "0", "-o", str(bare)]) == 0
    assert main(["init", "--robot", "ur3", "--armature", "0.05", "-o", str(loaded)]) == 0
    without, with_armature = Scenario.from_toml(bare), Scenario.from_toml(loaded)
    np.testing.assert_array_equal(with_armature.robot_model().armature, np.full(6, 0.05))
    assert not any(without.robot_model().armature)
    assert with_armature.controllers.K_S[5] > 3 * without.controllers.K_S[5]
    assert not gains.check_scenario(with_armature, 2.0).unsafe


def test_built_in_armature_follows_locked_joints():
    from apfc.scenario.shipped import PAPER_SCARA

    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"})
    document["robot"].update(lock=["joint3"], armature=None)
    document["friction"] = [f for f in document["friction"] if f["joint"] != "joint3"]
    document["reference"]["start"] = [-0.5, 0.6, -1.0]
    document["reference"]["amplitude"] = [1.0, -1.2, 2.0]
    controllers = document["controllers"]
    for table, keys in ((controllers, ("K_S",)), (controllers["pid"], ("Kp", "Kd", "Ki",
                        "integral_limit")), (controllers["adaptive"], ("D_FM", "Phi",
                                                                       "Gamma_FS", "Gamma_FD"))):
        for key in keys:
            table[key] = [table[key][i] for i in (0, 1, 3)]
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    np.testing.assert_array_equal(scenario.robot_model().armature,
                                  [robots.ARMATURE["scara"][i] for i in (0, 1, 3)])


def test_own_robot_tables_are_generated_from_the_committed_json():
    """docs/own-robot.md's tables are apfc.studies.own_robot_table's output for the JSON in
    docs/results/own-robot/ (regenerate: python -m apfc.studies.own_robot_table --from-json)."""
    import json

    from apfc.studies import own_robot_table as tool

    repo = Path(__file__).resolve().parent.parent
    text = (repo / "docs" / "own-robot.md").read_text()
    for name in ("own_robot.json", "own_robot_no_armature.json", "own_robot_armature.json"):
        results = json.loads((repo / "docs" / "results" / "own-robot" / name).read_text())
        assert len(results["results"]) >= 5
        assert tool.table(results["results"]) in text


def test_written_plant_step_meets_the_accuracy_goal(written):
    """The plant step `apfc init` writes (rosenbrock2 over the control period, split by
    its error estimate, docs/method.md §2.1) keeps e(t) within 1 % and tau(t) within 2 %
    of the same run converged (rosenbrock2 at 1/50 of the period, no tolerance): issue
    21's accuracy goal, on arms no shipped scenario was tuned on."""
    from apfc.studies import convergence

    arm, path = written
    scenario = Scenario.from_toml(path)
    assert (scenario.timing.plant_method, scenario.timing.plant_tolerance) == \
        ("rosenbrock2", 1e-3)
    assert scenario.timing.plant_step == scenario.timing.control_period
    written_run = simulate(scenario, "adaptive")
    converged = simulate(convergence.scenario_variant(path, "rosenbrock2", 50), "adaptive")
    e_error = np.abs(written_run.e - converged.e).max() / np.abs(converged.e).max()
    tau_error = np.abs(written_run.tau - converged.tau).max() / np.abs(converged.tau).max()
    assert e_error <= 0.01 and tau_error <= 0.02, (arm, e_error, tau_error)
