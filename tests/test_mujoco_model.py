"""apfc.simulation.mujoco_model: the MuJoCo plant of a robot with its payload against pinocchio.

The reference is pinocchio on `robot.augmented_model(m, I)`; MuJoCo computes the same
quantities with its own algorithms (CRB, RNE, sparse LDL). Both ways of building the arm
are checked: from the pinocchio model (default) and through MuJoCo's URDF importer.
"""

import re
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import mujoco  # noqa: E402  (a dependency: never skipped)

import apfc  # noqa: E402
from apfc.simulation import mujoco_model as mm  # noqa: E402
from apfc.robot.builtin import SCARA_URDF, _EXAMPLE_ROBOTS, example_robot_data_dir  # noqa: E402
from conftest import ROBOT_NAMES, SEED, UNPHYSICAL_PAYLOADS, random_configuration  # noqa: E402

OFFSET = (0.03, -0.02, 0.05)
N_STATES = 5
SOURCES = ("pinocchio", "urdf")


def urdf_of(name):
    return SCARA_URDF if name == "scara" else example_robot_data_dir() / _EXAMPLE_ROBOTS[name][0]


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def robot(request):
    """A built-in robot with a nonzero payload offset."""
    return apfc.robot.builtin.load(request.param, payload_offset=OFFSET)


@pytest.fixture(params=SOURCES)
def source(request):
    return request.param


def random_payload(rng):
    return float(rng.uniform(0.5, 3.0)), float(rng.uniform(1e-3, 5e-2))


def plant(robot, source, mass, inertia, **options):
    urdf_path = urdf_of(robot.name) if source == "urdf" else None
    return mm.load_mujoco(robot, mass, inertia, urdf_path=urdf_path, **options)


def states(robot, rng):
    """(q, v, tau) draws: q within limits, v ~ N(0, 1), tau ~ N(0, 10)."""
    model = robot.pinocchio_model()
    for _ in range(N_STATES):
        yield (random_configuration(model, rng), rng.normal(size=model.nv),
               10.0 * rng.normal(size=model.nv))


def set_state(m, d, robot, q, v, tau=None):
    idx = mm.joint_map(robot, m)
    d.qpos[:] = 0.0
    d.qvel[:] = 0.0
    d.qpos[idx] = mm.mujoco_qpos(robot, q)
    d.qvel[idx] = v
    d.ctrl[:] = 0.0 if tau is None else tau
    mujoco.mj_forward(m, d)
    return idx


def relative_error(actual, expected):
    return np.max(np.abs(actual - expected)) / max(np.max(np.abs(expected)), 1.0)


def full_mass_matrix(m, d):
    """MuJoCo 4 has no MjData.qM: mj_fullM(m, d, dst) reads the sparse M from d."""
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return M


def test_mass_matrix_matches_crba(robot, source, rng):
    mass, inertia = random_payload(rng)
    m, d = plant(robot, source, mass, inertia)
    model = robot.augmented_model(mass, inertia)
    data = model.createData()
    for q, v, _ in states(robot, rng):
        idx = set_state(m, d, robot, q, v)
        H = pin.crba(model, data, q)
        H = np.triu(H) + np.triu(H, 1).T
        M = full_mass_matrix(m, d)[np.ix_(idx, idx)]
        assert relative_error(M, H) < 1e-10
        np.testing.assert_array_equal(mm.mass_matrix(m, d)[np.ix_(idx, idx)], M)


def test_bias_forces_match_rnea(robot, source, rng):
    mass, inertia = random_payload(rng)
    m, d = plant(robot, source, mass, inertia)
    model = robot.augmented_model(mass, inertia)
    data = model.createData()
    for q, v, _ in states(robot, rng):
        idx = set_state(m, d, robot, q, v)
        expected = pin.rnea(model, data, q, v, np.zeros(model.nv))
        assert relative_error(d.qfrc_bias[idx], expected) < 1e-10
        # gravity alone, for a sharper diagnosis if the above ever fails
        set_state(m, d, robot, q, np.zeros(model.nv))
        expected = pin.computeGeneralizedGravity(model, data, q)
        assert relative_error(d.qfrc_bias[idx], expected) < 1e-10


def test_forward_dynamics_match_aba(robot, source, rng):
    mass, inertia = random_payload(rng)
    m, d = plant(robot, source, mass, inertia)
    model = robot.augmented_model(mass, inertia)
    data = model.createData()
    for q, v, tau in states(robot, rng):
        idx = set_state(m, d, robot, q, v, tau)
        np.testing.assert_array_equal(d.qfrc_actuator[idx], tau)
        expected = pin.aba(model, data, q, v, tau)
        assert relative_error(d.qacc[idx], expected) < 1e-8
        assert d.nefc == 0 and d.ncon == 0


def test_one_step_is_semi_implicit_euler(robot, rng):
    """With nothing velocity dependent, implicitfast is v1 = v0 + h a(q0, v0), q1 = q0 + h v1."""
    mass, inertia = random_payload(rng)
    h = 1e-4
    m, d = mm.load_mujoco(robot, mass, inertia, timestep=h)
    model = robot.augmented_model(mass, inertia)
    data = model.createData()
    q, v, tau = next(states(robot, rng))
    idx = set_state(m, d, robot, q, v, tau)
    mujoco.mj_step(m, d)
    v1 = v + h * pin.aba(model, data, q, v, tau)
    np.testing.assert_allclose(d.qvel[idx], v1, rtol=0, atol=1e-12 * max(1.0, np.abs(v1).max()))
    np.testing.assert_allclose(d.qpos[idx], mm.mujoco_qpos(robot, q) + h * v1, rtol=0, atol=1e-12)


def test_model_structure(robot, source, rng):
    mass, inertia = random_payload(rng)
    m, d = plant(robot, source, mass, inertia, timestep=2e-4)
    nv = robot.nv
    idx = mm.joint_map(robot, m)
    # one unlimited motor of gear 1 per joint, in the robot's joint order
    assert m.nu == nv == m.nv == m.njnt
    np.testing.assert_array_equal(idx, np.arange(nv))
    assert [m.actuator(i).trntype for i in range(m.nu)] == [mujoco.mjtTrn.mjTRN_JOINT] * nv
    joint_ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in robot.joint_names]
    np.testing.assert_array_equal(m.actuator_trnid[:, 0], joint_ids)
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.actuator_gear[:, 1:], 0.0)
    assert not m.actuator_ctrllimited.any() and not m.actuator_forcelimited.any()
    assert not m.jnt_actfrclimited.any()
    # no limits, damping, armature, friction loss, springs
    assert not m.jnt_limited.any()
    for name in ("dof_damping", "dof_armature", "dof_frictionloss", "jnt_stiffness"):
        np.testing.assert_array_equal(getattr(m, name), 0.0)
    # no contacts: disabled, and nothing that could collide
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not (m.geom_contype.any() or m.geom_conaffinity.any())
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    # options
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -9.81])
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == 2e-4
    # the payload: exactly the given mass and inertia, at the payload point
    body = m.body(mm.PAYLOAD_BODY)
    assert body.mass[0] == mass
    np.testing.assert_array_equal(body.inertia, [inertia] * 3)
    model = robot.pinocchio_model()
    data = model.createData()
    q = random_configuration(model, rng)
    set_state(m, d, robot, q, np.zeros(nv))
    pin.framesForwardKinematics(model, data, q)
    point = data.oMf[model.getFrameId(robot.payload_frame)].act(np.array(OFFSET))
    np.testing.assert_allclose(d.xipos[body.id], point, rtol=0, atol=1e-12)


def test_mjcf_text(robot, source, rng):
    mass, inertia = random_payload(rng)
    urdf_path = urdf_of(robot.name) if source == "urdf" else None
    root = ET.fromstring(mm.build_mjcf(robot, mass, inertia, urdf_path))
    assert root.tag == "mujoco"
    motors = root.findall("actuator/motor")
    assert [motor.get("joint") for motor in motors] == robot.joint_names
    assert root.find("option/flag").get("contact") == "disable"
    assert root.find("compiler").get("inertiafromgeom") == "false"
    assert not root.findall("worldbody//geom") and not root.findall(".//mesh")
    (payload,) = [b for b in root.iter("body") if b.get("name") == mm.PAYLOAD_BODY]
    inertial = payload.find("inertial")
    assert float(inertial.get("mass")) == mass
    assert [float(x) for x in inertial.get("diaginertia").split()] == [inertia] * 3
    # the payload hangs from the body of the payload frame's parent joint (or below it)
    model = robot.pinocchio_model()
    frame = model.frames[model.getFrameId(robot.payload_frame)]
    parent_joint = model.names[frame.parentJoint]
    ancestors = {id(b): b for b in root.iter("body")}
    holders = [b for b in ancestors.values() if payload in b.iter("body") and b is not payload]
    assert any(b.find("joint") is not None and b.find("joint").get("name") == parent_joint
               for b in holders)


def test_massless_payload_is_the_bare_arm(robot):
    m, d = mm.load_mujoco(robot, 0.0, 0.0)
    model = robot.pinocchio_model()
    data = model.createData()
    rng = np.random.default_rng(SEED)
    q, v, tau = next(states(robot, rng))
    idx = set_state(m, d, robot, q, v, tau)
    assert relative_error(d.qacc[idx], pin.aba(model, data, q, v, tau)) < 1e-8


def test_general_pinocchio_joints():
    """Unaligned axes, an unbounded (cos, sin) revolute joint and a prismatic joint."""
    model = pin.Model()
    rng = np.random.default_rng(SEED)
    pin.seed(SEED)
    joints = [pin.JointModelRevoluteUnaligned(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)),
              pin.JointModelRUBZ(), pin.JointModelPrismaticUnaligned(np.array([0.0, 0.6, 0.8])),
              pin.JointModelRY()]
    parent = 0
    for i, joint in enumerate(joints):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{i}")
        box = pin.Inertia.FromBox(float(rng.uniform(0.5, 3.0)), *rng.uniform(0.05, 0.3, 3))
        model.appendBodyToJoint(parent, pin.SE3.Random().act(box), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    robot = apfc.Robot.from_pinocchio(model, "tool", OFFSET)
    mass, inertia = random_payload(rng)
    m, d = mm.load_mujoco(robot, mass, inertia)
    augmented = robot.augmented_model(mass, inertia)
    data = augmented.createData()
    q = pin.randomConfiguration(augmented, -np.ones(model.nq), np.ones(model.nq))
    v, tau = rng.normal(size=model.nv), rng.normal(size=model.nv)
    idx = set_state(m, d, robot, q, v, tau)
    H = pin.crba(augmented, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    assert relative_error(full_mass_matrix(m, d)[np.ix_(idx, idx)], H) < 1e-10
    assert relative_error(d.qfrc_bias[idx],
                          pin.rnea(augmented, data, q, v, np.zeros(model.nv))) < 1e-10
    assert relative_error(d.qacc[idx], pin.aba(augmented, data, q, v, tau)) < 1e-8


def test_armature_is_pinocchios(robot, source, rng):
    """A rotor inertia per joint (MuJoCo's joint armature) adds to M's diagonal exactly as
    pinocchio's model.armature does in crba."""
    mass, inertia = random_payload(rng)
    armature = rng.uniform(1e-4, 0.5, size=robot.nv)
    m, d = plant(robot, source, mass, inertia, armature=armature)
    np.testing.assert_array_equal(m.dof_armature[mm.joint_map(robot, m)], armature)
    model = robot.augmented_model(mass, inertia)
    model.armature = armature
    data = model.createData()
    for q, v, _ in states(robot, rng):
        idx = set_state(m, d, robot, q, v)
        H = pin.crba(model, data, q)
        H = np.triu(H) + np.triu(H, 1).T
        assert relative_error(full_mass_matrix(m, d)[np.ix_(idx, idx)], H) < 1e-10
    # without the argument, the pinocchio model's armature (zero for the built-in robots)
    default, _ = plant(robot, source, mass, inertia)
    np.testing.assert_array_equal(default.dof_armature, robot.pinocchio_model().armature)


@pytest.mark.parametrize("make, problem", [
    (lambda n: [-0.1] * n, "finite and >= 0"),
    (lambda n: [np.nan] * n, "finite and >= 0"),
    (lambda n: "heavy", "list of numbers"),
    (lambda n: [0.1] * (n + 1), "one value per joint"),
])
def test_bad_armature_is_rejected(robot, make, problem):
    with pytest.raises(ValueError, match=f"armature .*{re.escape(problem)}"):
        mm.build_mjcf(robot, 1.0, 0.01, armature=make(robot.nv))


@pytest.mark.parametrize("mass, inertia, name", UNPHYSICAL_PAYLOADS)
def test_unphysical_payload_is_rejected(robot, mass, inertia, name):
    with pytest.raises(ValueError, match=name):
        mm.build_mjcf(robot, mass, inertia)
    with pytest.raises(ValueError, match=name):
        mm.load_mujoco(robot, mass, inertia)
    with pytest.raises(ValueError, match=name):
        mm.build_mjcf(robot, mass, inertia, urdf_of(robot.name))


def test_bad_options_are_rejected(robot, tmp_path):
    with pytest.raises(ValueError, match="timestep"):
        mm.load_mujoco(robot, 1.0, 0.01, timestep=0.0)
    with pytest.raises(ValueError, match="timestep"):
        mm.load_mujoco(robot, 1.0, 0.01, timestep=np.nan)
    with pytest.raises(ValueError, match="integrator"):
        mm.load_mujoco(robot, 1.0, 0.01, integrator="leapfrog")
    with pytest.raises(ValueError, match="apfc.Robot"):
        mm.build_mjcf(robot.pinocchio_model(), 1.0, 0.01)
    with pytest.raises(ValueError, match="does not exist"):
        mm.build_mjcf(robot, 1.0, 0.01, tmp_path / "missing.urdf")
    other = SCARA_URDF if robot.name != "scara" else urdf_of("ur5")
    with pytest.raises(ValueError, match="no movable joint"):
        mm.build_mjcf(robot, 1.0, 0.01, other)


def test_joint_map_rejects_a_foreign_model(robot):
    other = apfc.robot.builtin.load("scara" if robot.name != "scara" else "ur5")
    m, _ = mm.load_mujoco(other, 1.0, 0.01)
    with pytest.raises(ValueError, match="no joint"):
        mm.joint_map(robot, m)
