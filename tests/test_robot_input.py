"""Robot model: attributes, construction and input validation (api-draft "Robot model")."""

import re
import sysconfig
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import apfc

# api-draft: per robot, nv and payload frame
EXPECTED = {
    "scara": {"nv": 4, "payload_frame": "tool_flange"},
    "panda": {"nv": 7, "payload_frame": "panda_hand_tcp"},
    "ur5": {"nv": 6, "payload_frame": "tool0"},
}

ERD_ROBOTS = (
    Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
)
UR5_URDF = ERD_ROBOTS / "ur_description" / "urdf" / "ur5_robot.urdf"
needs_ur5_urdf = pytest.mark.skipif(not UR5_URDF.is_file(), reason="example-robot-data UR5 URDF not found")


def names(*args):
    """Regex: every one of the words, anywhere in the message (word-bounded)."""
    return "(?s)" + "".join(rf"(?=.*\b{re.escape(str(a))}\b)" for a in args)


def call(robot, fn, args):
    if fn == "terms":
        return robot.terms(args["q"], args["v"])
    return robot.regressors(args["q"], args["v"], args["vr"], args["ar"])


def valid_args(robot, draw_state):
    q, v, a = draw_state(robot.pinocchio_model())
    return {"q": q, "v": v, "vr": v[::-1].copy(), "ar": a}


CALLS = [("terms", "q"), ("terms", "v"),
         ("regressors", "q"), ("regressors", "v"), ("regressors", "vr"), ("regressors", "ar")]


# --------------------------------------------------------------------------- attributes


def test_attributes_consistent_with_pinocchio_model(robot):
    model = robot.pinocchio_model()
    assert isinstance(model, pin.Model)
    assert isinstance(robot.nq, int) and isinstance(robot.nv, int)
    assert (model.nq, model.nv) == (robot.nq, robot.nv)
    assert isinstance(robot.payload_frame, str)
    assert model.existFrame(robot.payload_frame)
    offset = robot.payload_offset
    assert isinstance(offset, np.ndarray) and offset.shape == (3,)
    assert np.all(np.isfinite(offset))
    assert isinstance(robot.name, str) and robot.name


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_load_gives_the_documented_robots(name):
    r = apfc.robot.builtin.load(name)
    assert r.nv == EXPECTED[name]["nv"]
    assert r.payload_frame == EXPECTED[name]["payload_frame"]
    np.testing.assert_array_equal(np.array(r.pinocchio_model().gravity.linear), [0.0, 0.0, -9.81])


@pytest.mark.parametrize("attr", ["nq", "nv", "payload_frame", "payload_offset", "name"])
def test_attributes_are_read_only(robot, attr):
    with pytest.raises(AttributeError):
        setattr(robot, attr, getattr(robot, attr))


def test_terms_shapes(robot, draw_state):
    args = valid_args(robot, draw_state)
    t = robot.terms(args["q"], args["v"])
    n = robot.nv
    for name in ("H_R", "C_R", "H_m", "C_m", "H_I", "C_I"):
        assert np.shape(getattr(t, name)) == (n, n), name
    for name in ("D_R", "D_m"):
        assert np.shape(getattr(t, name)) == (n,), name
    Y = robot.regressors(args["q"], args["v"], args["vr"], args["ar"])
    assert len(Y) == 3 and all(np.shape(y) == (n,) for y in Y)


def test_pinocchio_model_is_a_fresh_copy(robot, draw_state):
    """Changing the returned model must not change the robot (nor later copies)."""
    q, v, _ = draw_state(robot.pinocchio_model())
    before = robot.terms(q, v)
    model = robot.pinocchio_model()
    last_mass = model.inertias[model.njoints - 1].mass
    model.appendBodyToJoint(model.njoints - 1, pin.Inertia.Random(), pin.SE3.Identity())
    model.gravity = pin.Motion(np.array([1.0, 2.0, 3.0]), np.zeros(3))
    after = robot.terms(q, v)
    for name in ("H_R", "D_R", "H_m", "D_m"):
        np.testing.assert_array_equal(getattr(after, name), getattr(before, name))
    fresh = robot.pinocchio_model()
    np.testing.assert_array_equal(np.array(fresh.gravity.linear), [0.0, 0.0, -9.81])
    assert fresh.inertias[fresh.njoints - 1].mass == last_mass


@pytest.mark.parametrize("robot", ["scara"], indirect=True)
def test_scara_joints_are_RRPR_vertical(robot, draw_state):
    """docs/method.md §8: joints 1, 2, 4 revolute about vertical axes, joint 3 prismatic vertical
    (world-frame Jacobian columns of the payload frame at a random configuration)."""
    model = robot.pinocchio_model()
    data = model.createData()
    q, _, _ = draw_state(model)
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId(robot.payload_frame),
                                 pin.LOCAL_WORLD_ALIGNED)
    lin, ang = J[:3], J[3:]
    for j in (0, 1, 3):
        np.testing.assert_allclose(np.abs(ang[:, j]), [0, 0, 1], atol=1e-12)
        assert abs(lin[2, j]) < 1e-12  # horizontal motion only
    np.testing.assert_allclose(ang[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(lin[:, 2]), [0, 0, 1], atol=1e-12)


def test_scara_function_equals_load(draw_state):
    a, b = apfc.robot.builtin.scara(), apfc.robot.builtin.load("scara")
    assert (a.nq, a.nv, a.payload_frame) == (b.nq, b.nv, b.payload_frame)
    q, v, _ = draw_state(a.pinocchio_model())
    ta, tb = a.terms(q, v), b.terms(q, v)
    for name in ("H_R", "C_R", "D_R", "H_m", "C_m", "D_m", "H_I", "C_I"):
        np.testing.assert_array_equal(getattr(ta, name), getattr(tb, name))


@needs_ur5_urdf
def test_from_urdf_matches_pinocchio(rng, draw_state):
    """from_urdf: same model as pin.buildModelFromUrdf, gravity (0, 0, -9.81), offset kept."""
    offset = rng.uniform(-0.1, 0.1, size=3)
    r = apfc.Robot.from_urdf(str(UR5_URDF), "tool0", offset)
    model = pin.buildModelFromUrdf(str(UR5_URDF))
    assert (r.nq, r.nv, r.payload_frame) == (model.nq, model.nv, "tool0")
    np.testing.assert_array_equal(r.payload_offset, offset)
    data = model.createData()
    q, v, _ = draw_state(model)
    t = r.terms(q, v)
    H = pin.crba(model, data, q)
    np.testing.assert_allclose(t.H_R, np.triu(H) + np.triu(H, 1).T, rtol=0, atol=1e-10)
    np.testing.assert_allclose(t.D_R, pin.computeGeneralizedGravity(model, data, q), rtol=0, atol=1e-10)
    np.testing.assert_array_equal(np.array(model.gravity.linear), [0.0, 0.0, -9.81])


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("delta", [-1, +1])
@pytest.mark.parametrize("fn,arg", CALLS)
def test_wrong_size_names_argument_and_expected_size(robot, draw_state, fn, arg, delta):
    args = valid_args(robot, draw_state)
    expected = robot.nq if arg == "q" else robot.nv
    args[arg] = np.zeros(expected + delta)
    with pytest.raises(ValueError, match=names(arg, expected)):
        call(robot, fn, args)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("fn,arg", CALLS)
def test_non_finite_input_names_argument(robot, rng, draw_state, fn, arg, value):
    args = valid_args(robot, draw_state)
    bad = np.array(args[arg], dtype=float)
    bad[rng.integers(bad.size)] = value
    args[arg] = bad
    with pytest.raises(ValueError, match=names(arg)):
        call(robot, fn, args)


def test_unknown_payload_frame_is_named(robot):
    with pytest.raises(ValueError, match=names("no_such_frame_xyz")):
        apfc.Robot.from_pinocchio(robot.pinocchio_model(), "no_such_frame_xyz")


@pytest.mark.parametrize(
    "offset",
    [(0.0, 0.1), (0.0, 0.1, 0.2, 0.3), (np.nan, 0.0, 0.0), (0.0, np.inf, 0.0), (0.0, 0.0, -np.inf)],
    ids=["len2", "len4", "nan", "inf", "-inf"],
)
def test_bad_payload_offset_is_named(robot, offset):
    with pytest.raises(ValueError, match=names("payload_offset")):
        apfc.Robot.from_pinocchio(robot.pinocchio_model(), robot.payload_frame, offset)


def test_negative_payload_offset_entries_are_valid(robot, rng, draw_state):
    """An offset with negative entries is a legitimate point of the payload frame."""
    offset = -rng.uniform(0.01, 0.1, size=3)
    r = apfc.Robot.from_pinocchio(robot.pinocchio_model(), robot.payload_frame, offset)
    np.testing.assert_array_equal(r.payload_offset, offset)


def test_missing_urdf_file_is_named(tmp_path):
    path = tmp_path / "does_not_exist_robot.urdf"
    with pytest.raises(ValueError, match=re.escape("does_not_exist_robot.urdf")):
        apfc.Robot.from_urdf(str(path), "tool0")


@pytest.mark.parametrize(
    "content",
    ["this is not a robot description\n", "", "<?xml version='1.0'?>\n<notarobot/>\n",
     "<robot name='broken'><link name='a'>"],
    ids=["text", "empty", "other-xml", "truncated-xml"],
)
def test_file_that_is_not_a_urdf_is_named(tmp_path, content):
    path = tmp_path / "junk_description.urdf"
    path.write_text(content)
    with pytest.raises(ValueError, match=re.escape("junk_description.urdf")):
        apfc.Robot.from_urdf(str(path), "tool0")


def test_unknown_robot_name_lists_known_names():
    with pytest.raises(ValueError, match="kuka_lbr_xyz") as excinfo:
        apfc.robot.builtin.load("kuka_lbr_xyz")
    for name in EXPECTED:
        assert name in str(excinfo.value)
