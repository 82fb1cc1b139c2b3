"""MuJoCo as the plant (apfc.simulation.mujoco_plant: the C++ _core.MujocoPlant on MuJoCo's C API)
against the Pinocchio plant of the C++ core.

Four levels:
- one step with LuGre friction: MuJoCo's implicit damping (dof_damping = c1,
  qfrc_applied = -c0, implicitfast) is the Pinocchio plant's implicit friction step;
- open loop without friction: the same scheme agrees to round-off, and MuJoCo's RK4 (an
  independent, 4th-order integrator) differs from the Pinocchio plant by that plant's own
  first-order discretization error, which halves with the step;
- closed loop with friction on the paper scenario: the same E_A for every controller;
- payload events: MuJoCo's H changes by exactly dm H_m + dI H_I, as the Pinocchio plant's.
(The mass matrix and bias of the MuJoCo model are checked in tests/test_mujoco_model.py.)
"""

import copy
import re
import tomllib

import numpy as np
import pytest

import mujoco  # noqa: E402  (a dependency: never skipped)

import apfc  # noqa: E402
from apfc import _core  # noqa: E402
from apfc.simulation import mujoco_model as mm  # noqa: E402
from apfc.simulation.mujoco_plant import build_plant  # noqa: E402
from apfc.scenario import Scenario  # noqa: E402
from apfc.scenario.shipped import PAPER_SCARA, PICK_AND_PLACE, SCENARIOS  # noqa: E402
from apfc.simulation import CONTROLLERS, SimulationDiverged, simulate  # noqa: E402
from conftest import ROBOT_NAMES, SEED  # noqa: E402

OFFSET = (0.02, -0.01, 0.04)
MASS, INERTIA = 2.0, 0.02
LOG_KEYS = ("t", "q", "v", "q_d", "tau", "tau_F", "S", "V", "estimates")


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def arm(request):
    """(robot, its shipped scenario's start posture, its LuGre friction cores)."""
    scenario = Scenario.from_toml(SCENARIOS[request.param])
    robot = apfc.robot.builtin.load(request.param, payload_offset=OFFSET)
    return robot, np.array(scenario.reference.start), [f.core for f in scenario.friction_models()]


# ------------------------------------------------------------------- one friction step


def test_one_friction_step_is_the_pinocchio_plant_step(arm):
    """From identical states (sliding and sticking velocities, bristles anywhere in their
    bound), one MuJoCo step gives the Pinocchio plant's v1, q1, z1 and tau_F."""
    robot, q0, friction = arm
    rng = np.random.default_rng(SEED)
    h = 1e-4
    mj = build_plant(robot, MASS, INERTIA, friction, h)
    for trial in range(6):
        q = q0 + 0.2 * rng.normal(size=robot.nv)
        v = rng.normal(size=robot.nv) * (1e-3 if trial % 2 else 1.0)  # sticking / sliding
        z = np.array([rng.uniform(-1, 1) * f.z_bound for f in friction])
        tau = 5.0 * rng.normal(size=robot.nv)
        pin = _core.PinocchioPlant(robot.core, MASS, INERTIA, friction, h)
        pin.reset(q, v, z)
        pin.substep(tau)
        mj.reset(q, v, z)
        mj.substep(tau)
        scale = max(1.0, np.abs(pin.v).max())
        np.testing.assert_allclose(mj.v, pin.v, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(mj.q, pin.q, rtol=0, atol=1e-13)
        np.testing.assert_allclose(mj.z, pin.z, rtol=0, atol=1e-10 * max(f.z_bound for f in friction))
        np.testing.assert_allclose(mj.friction_torque, pin.friction_torque, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(pin.friction_torque).max()))


def test_the_friction_is_implicit_in_mujoco_too():
    """sigma0 = 1e5 on the SCARA's light joint 4 (J = 9e-5 kg m^2) at h = 1e-4 s, which
    spins at 0.2 rad/s and must stick within milliseconds. h^2 sigma0 / J = 11 > 4: the
    bristle spring applied as an explicit force (qfrc_applied = -tau_F(z, v), the state
    advanced alike) chatters and never sticks; the plant's implicit step does."""
    robot = apfc.robot.builtin.scara()
    stiff = apfc.LuGre(sigma0=1e5, sigma1=316.0, Fv=0.4, Fc=1.0, Fs=1.5, vs=1e-3).core
    q0, v0 = np.array([0.0, 0.5, 0.1, 0.0]), np.array([0.0, 0.0, 0.0, 0.2])
    gravity = robot.terms(q0, np.zeros(4)).D_R  # holds the quill (joint 3) up
    steps, h = 2000, 1e-4

    plant = build_plant(robot, 0.0, 0.0, [stiff] * 4, h)
    plant.reset(q0, v0)
    for _ in range(steps):
        plant.substep(gravity)
    assert np.all(np.abs(plant.v) < 1e-6)
    assert np.all(np.abs(plant.z) <= stiff.z_bound * (1 + 1e-12))

    m, d = mm.load_mujoco(robot, 0.0, 0.0, timestep=h)
    d.qpos[:], d.qvel[:], d.ctrl[:] = q0, v0, gravity
    z = np.zeros(4)
    for _ in range(steps):
        d.qfrc_applied[:] = [-stiff.torque(zi, vi) for zi, vi in zip(z, d.qvel)]
        mujoco.mj_step(m, d)
        z = np.array([stiff.step_z(zi, vi, h) for zi, vi in zip(z, d.qvel)])
    assert abs(d.qvel[3]) > 0.1


# ------------------------------------------------------- open loop, no friction

CONTROL_PERIOD, DURATION = 1e-3, 0.4


def open_loop_torques(robot, q0):
    """A torque sequence, held over 1 ms periods: gravity at q0 plus H(q0) times the
    acceleration of q0 + A (1 - cos wt), so that every joint moves a bounded 0.2-0.9 rad
    (A = 0.1 rad, 2 Hz) instead of falling away."""
    terms = robot.terms(q0, np.zeros(robot.nv))
    gravity = terms.D_R + MASS * terms.D_m
    H = terms.H_R + MASS * terms.H_m + INERTIA * terms.H_I
    w = 2 * np.pi * 2.0
    t = np.arange(int(round(DURATION / CONTROL_PERIOD))) * CONTROL_PERIOD
    return gravity + np.outer(0.1 * w**2 * np.cos(w * t), H @ np.ones(robot.nv))


def pinocchio_open_loop(robot, q0, torques, h):
    plant = _core.PinocchioPlant(robot.core, MASS, INERTIA, [], h)
    plant.reset(q0, np.zeros(robot.nv))
    substeps = int(round(CONTROL_PERIOD / h))
    q = []
    for tau in torques:
        for _ in range(substeps):
            plant.substep(tau)
        q.append(plant.q.copy())
    return np.array(q)


def mujoco_open_loop(robot, q0, torques, h, integrator=None):
    """The MuJoCo plant (implicitfast, one substep at a time), or a bare MuJoCo model with
    another integrator."""
    substeps = int(round(CONTROL_PERIOD / h))
    q = []
    if integrator is None:
        plant = build_plant(robot, MASS, INERTIA, [], h)
        plant.reset(q0, np.zeros(robot.nv))
        for tau in torques:
            for _ in range(substeps):
                plant.substep(tau)
            q.append(plant.q.copy())
        return np.array(q)
    m, d = mm.load_mujoco(robot, MASS, INERTIA, timestep=h, integrator=integrator)
    idx = mm.joint_map(robot, m)
    d.qpos[idx] = q0
    for tau in torques:
        d.ctrl[:] = tau
        mujoco.mj_step(m, d, substeps)
        q.append(d.qpos[idx].copy())
    return np.array(q)


def test_open_loop_same_scheme_agrees_to_round_off(arm):
    """Without friction both plants take the semi-implicit Euler step M v1 = M v +
    h (tau - bias), q1 = q + h v1, with their own rigid-body algorithms: 400 periods
    (4000 steps) of a 0.2-0.9 rad motion agree to 1e-9 rad."""
    robot, q0, _ = arm
    torques = open_loop_torques(robot, q0)
    pin = pinocchio_open_loop(robot, q0, torques, 1e-4)
    mj = mujoco_open_loop(robot, q0, torques, 1e-4)
    assert 0.2 < np.abs(pin - q0).max() < 1.0  # it does move, boundedly
    assert np.abs(mj - pin).max() < 1e-9


def test_open_loop_against_mujoco_rk4_shows_the_first_order_step_error(arm):
    """MuJoCo's RK4 (error O(h^4), negligible here) against the Pinocchio plant. The
    plant's scheme is first order: its global error is e(h) = C h + O(h^2), and
    Richardson's estimate of it from the plant alone is C h ~ 2 (q_h - q_h/2). So the
    tolerance follows from the step: |q_RK4 - q_h| must equal that estimate within 5 %,
    and halve when h halves (ratio 0.45-0.55)."""
    robot, q0, _ = arm
    torques = open_loop_torques(robot, q0)
    differences = []
    for h in (1e-4, 5e-5):
        q_h = pinocchio_open_loop(robot, q0, torques, h)
        q_half = pinocchio_open_loop(robot, q0, torques, h / 2)
        q_rk4 = mujoco_open_loop(robot, q0, torques, h, integrator="RK4")
        difference = np.abs(q_rk4 - q_h).max()
        richardson = 2 * np.abs(q_h - q_half).max()
        assert difference == pytest.approx(richardson, rel=0.05)
        # the extrapolated 2 q_h/2 - q_h is second order: far closer to RK4
        assert np.abs(q_rk4 - (2 * q_half - q_h)).max() < 0.01 * difference
        differences.append(difference)
    assert differences[0] < 1e-3  # rad, at the default step
    assert 0.45 < differences[1] / differences[0] < 0.55


# --------------------------------------------------- closed loop, with friction


@pytest.fixture(scope="module")
def paper_runs():
    scenario = Scenario.from_toml(PAPER_SCARA)
    return {plant: {c: simulate(scenario, c, plant) for c in CONTROLLERS}
            for plant in ("pinocchio", "mujoco")}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_paper_scenario_gives_the_same_E_A_on_both_plants(paper_runs, controller):
    """Within 10 % as the issue asks; in fact the same to ~1e-12, because both plants take
    the same discrete step and only their rigid-body round-off differs."""
    pin, mj = paper_runs["pinocchio"][controller], paper_runs["mujoco"][controller]
    assert mj.plant == "mujoco" and pin.plant == "pinocchio"
    assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=0.10)
    assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=1e-8)
    assert mj.metrics["friction_share"] == pytest.approx(pin.metrics["friction_share"], rel=1e-8)


def test_mujoco_logs_are_those_of_the_core_loop(paper_runs):
    """Same arrays, shapes and meaning (tau_F, V and the estimates included)."""
    for controller in ("pid", "adaptive_paper"):
        pin, mj = paper_runs["pinocchio"][controller], paper_runs["mujoco"][controller]
        for key in LOG_KEYS:
            a, b = getattr(pin, key), getattr(mj, key)
            assert a.shape == b.shape, key
            np.testing.assert_allclose(b, a, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(a).max(initial=0)),
                                       err_msg=key)
    assert paper_runs["mujoco"]["adaptive"].V[0] > 0
    assert not paper_runs["mujoco"]["pid"].V.any()


# ----------------------------------------------------------------- interface


def short_paper(**edits):
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["timing"]["duration"] = 0.2
    document["reference"]["amplitude"] = [0.0] * 4
    for key, value in edits.items():
        document[key] = {**document.get(key, {}), **value} if isinstance(value, dict) else value
    return Scenario.from_dict(copy.deepcopy(document), source=PAPER_SCARA)


def test_the_scenario_selects_the_plant():
    assert short_paper().plant == "pinocchio"
    scenario = short_paper(plant="mujoco")
    assert simulate(scenario, "pid").plant == "mujoco"
    assert simulate(scenario, "pid", "pinocchio").plant == "pinocchio"
    with pytest.raises(ValueError, match="plant"):
        short_paper(plant="bullet")


@pytest.mark.parametrize("friction", [True, False])
def test_a_diverging_mujoco_run_raises_simulation_diverged(friction):
    """K_S = 1e7 at 1 kHz: far beyond the sampled loop's stability limit."""
    edits = {"controllers": {**tomllib.loads(PAPER_SCARA.read_text())["controllers"],
                             "K_S": 1e7}}
    if not friction:
        edits["friction"] = []
    scenario = short_paper(**edits)
    with pytest.raises(SimulationDiverged) as caught:
        simulate(scenario, "model_based", "mujoco")
    assert issubclass(SimulationDiverged, RuntimeError)
    message = str(caught.value)
    time = re.search(r"t = ([0-9.eE+-]+) s", message)
    assert time is not None and 0.0 < float(time.group(1)) <= 0.2, message
    assert len(re.findall(r"joint 'joint[1-4]'", message)) == 1, message


def test_the_mujoco_plant_is_a_core_plant():
    """The same interface and the same loop as the Pinocchio plant: nothing in Python per
    substep."""
    robot = apfc.robot.builtin.scara()
    plant = build_plant(robot, MASS, INERTIA, [], 1e-4)
    assert isinstance(plant, _core.MujocoPlant) and isinstance(plant, _core.Plant)
    assert plant.joint_names == list(robot.joint_names)
    assert plant.nq == plant.nv == robot.nv and plant.step == 1e-4
    np.testing.assert_array_equal(plant.dofs, np.arange(robot.nv))


def test_a_bad_acceleration_is_a_divergence_not_a_reset():
    """MuJoCo resets its state by itself on a NaN or huge acceleration; the plant turns that
    off and leaves NaN in the joint's velocity (a torque of 1e200 gives |qacc| > 1e10 while
    the integrated v, ~1e196, would still be finite)."""
    robot = apfc.robot.builtin.scara()
    q0 = np.array([0.3, -0.5, 0.1, 0.2])
    plant = build_plant(robot, MASS, INERTIA, [], 1e-4)
    plant.reset(q0, np.zeros(robot.nv))
    plant.substep(np.full(robot.nv, 1e200))
    assert np.isnan(plant.v).any()
    assert not np.array_equal(plant.q, np.zeros(robot.nv))  # not reset to qpos0
    plant.reset(q0, np.zeros(robot.nv))  # and a reset makes it usable again
    plant.substep(np.zeros(robot.nv))
    assert np.all(np.isfinite(plant.v))


# ------------------------------------------------------------------- payload events


@pytest.mark.parametrize("friction", [True, False])
def test_a_payload_event_changes_H_by_dm_H_m_plus_dI_H_I(arm, friction):
    """setPayload rewrites the payload body (mass, inertia, centre of mass) in MuJoCo's
    model. At a fixed q, H(m2, I2) - H(m1, I1) = (m2 - m1) H_m + (I2 - I1) H_I, with H_m,
    H_I the payload's own terms of the robot (docs/method.md (4)); and after an event that also
    moves the centre of mass, MuJoCo's H and a step equal the Pinocchio plant's."""
    robot, q0, lugre = arm
    lugre = lugre if friction else []
    rng = np.random.default_rng(SEED)
    q = q0 + 0.2 * rng.normal(size=robot.nv)
    terms = robot.terms(q, np.zeros(robot.nv))
    mj = build_plant(robot, MASS, INERTIA, lugre, 1e-4)
    pin = _core.PinocchioPlant(robot.core, MASS, INERTIA, lugre, 1e-4)
    for plant in (mj, pin):
        plant.reset(q, np.zeros(robot.nv))
    H1 = mj.mass_matrix()
    np.testing.assert_allclose(H1, pin.mass_matrix(), rtol=0, atol=1e-12 * np.abs(H1).max())
    scale = np.abs(H1).max()
    for mass, inertia in ((0.0, 0.0), (5.5, 0.07), (MASS, INERTIA)):
        mj.set_payload(mass, inertia, np.array(OFFSET))
        expected = H1 + (mass - MASS) * terms.H_m + (inertia - INERTIA) * terms.H_I
        np.testing.assert_allclose(mj.mass_matrix(), expected, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(mj.q, q)  # the state is kept
    np.testing.assert_array_equal(mj.v, np.zeros(robot.nv))

    offset = np.array([-0.03, 0.05, 0.01])
    tau = 3.0 * rng.normal(size=robot.nv)
    for plant in (mj, pin):
        plant.set_payload(4.0, 0.03, offset)
        plant.substep(tau)
    np.testing.assert_allclose(mj.mass_matrix(), pin.mass_matrix(), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(mj.v, pin.v, rtol=0, atol=1e-10 * max(1.0, np.abs(pin.v).max()))


def test_a_payload_event_changes_the_motion():
    """Dropping the payload mid-run on the SCARA changes the trajectory (gravity on the quill
    no longer holds it), and does so identically on both plants."""
    robot = apfc.robot.builtin.scara()
    q0 = np.array([0.0, 0.5, 0.1, 0.0])
    hold = robot.terms(q0, np.zeros(4))
    tau = hold.D_R + MASS * hold.D_m
    final = {}
    for name in ("mujoco", "pinocchio"):
        plant = (build_plant(robot, MASS, INERTIA, [], 1e-4) if name == "mujoco" else
                 _core.PinocchioPlant(robot.core, MASS, INERTIA, [], 1e-4))
        plant.reset(q0, np.zeros(4))
        for k in range(2000):
            if k == 1000:
                plant.set_payload(0.0, 0.0, np.array(OFFSET))
            plant.substep(tau)
        final[name] = plant.q.copy()
    assert np.abs(final["mujoco"] - q0).max() > 1e-3  # the quill moves once the load is gone
    np.testing.assert_allclose(final["mujoco"], final["pinocchio"], rtol=0, atol=1e-10)


# ------------------------------------------------------------------------ bad input


def test_bad_input_gives_a_value_error():
    robot = apfc.robot.builtin.scara()
    xml = mm.build_mjcf(robot, MASS, INERTIA)
    names = list(robot.joint_names)
    lugre = apfc.LuGre(sigma0=1e4, sigma1=100.0, Fv=0.4, Fc=1.0, Fs=1.5, vs=1e-3).core
    with pytest.raises(ValueError, match="one friction model per joint"):
        build_plant(robot, MASS, INERTIA, [lugre] * 3, 1e-4)
    with pytest.raises(ValueError, match="step"):
        _core.MujocoPlant(xml, names, [], 0.0, mm.PAYLOAD_BODY)
    with pytest.raises(ValueError, match="cannot parse"):
        _core.MujocoPlant("<mujoco><worldbody>", names, [], 1e-4, mm.PAYLOAD_BODY)
    with pytest.raises(ValueError, match="no joint 'elbow'"):
        _core.MujocoPlant(xml, names[:3] + ["elbow"], [], 1e-4, mm.PAYLOAD_BODY)
    with pytest.raises(ValueError, match="4 joints|has nq"):
        _core.MujocoPlant(xml, names[:3], [], 1e-4, mm.PAYLOAD_BODY)
    with pytest.raises(ValueError, match="no payload body 'tool'"):
        _core.MujocoPlant(xml, names, [], 1e-4, "tool")
    plant = build_plant(robot, MASS, INERTIA, [], 1e-4)
    with pytest.raises(ValueError, match="payload mass and inertia"):
        plant.set_payload(-1.0, 0.0, np.array(OFFSET))
    with pytest.raises(ValueError, match="payload offset"):
        plant.set_payload(1.0, 0.0, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        plant.reset(np.full(4, np.nan), np.zeros(4))


# ------------------------------------------------ the one loop: events, armature, sensing


@pytest.fixture(scope="module")
def pick_and_place_runs():
    """pick_and_place.toml (the SCARA with its built-in armature, seven payload events) on
    both plants, through the same C++ loop."""
    scenario = Scenario.from_toml(PICK_AND_PLACE)
    assert np.all(scenario.robot_model().armature > 0.0)  # rotor inertia on every joint
    assert len(scenario.payload_events) >= 4
    return {plant: {c: simulate(scenario, c, plant) for c in ("pid", "adaptive_paper")}
            for plant in ("pinocchio", "mujoco")}


@pytest.mark.parametrize("controller", ["pid", "adaptive_paper"])
def test_pick_and_place_is_the_same_on_both_plants(pick_and_place_runs, controller):
    """Payload events (MujocoPlant::setPayload inside the loop) and the robot's armature
    (MuJoCo's joint armature against pinocchio's model.armature) give the same run."""
    pin = pick_and_place_runs["pinocchio"][controller]
    mj = pick_and_place_runs["mujoco"][controller]
    assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=1e-8)
    scale = np.abs(pin.q).max()
    np.testing.assert_allclose(mj.q, pin.q, rtol=0, atol=1e-8 * scale)


def _paper_with_sensing(preset, bare=False):
    """paper_scara.toml under a sensing preset; bare: as shipped before issue 12 (no rotor
    inertia, the wrist's Gamma_FD at 1.0)."""
    from apfc.scenario.shipped import sensing_table

    document = tomllib.loads(PAPER_SCARA.read_text())
    document["sensing"] = sensing_table(preset, [False, False, True, False])
    if bare:
        document["robot"]["armature"] = 0.0
        document["controllers"]["adaptive"]["Gamma_FD"] = [10.0, 10.0, 100.0, 1.0]
    return Scenario.from_dict(document, source=PAPER_SCARA)


@pytest.mark.parametrize("controller", ["pid", "adaptive_paper"])
def test_good_sensing_is_the_same_on_both_plants(controller):
    """Encoders, difference velocity and its low-pass are the loop's, not the plant's: the
    "good" sensing preset gives the same E_A on both plants (quantization can turn a
    round-off difference into one count, so to 1e-6 rather than 1e-12; measured 2e-10)."""
    scenario = _paper_with_sensing("good")
    pin, mj = (simulate(scenario, controller, plant) for plant in ("pinocchio", "mujoco"))
    assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=1e-6)


def test_coarse_sensing_diverges_alike_on_both_plants():
    """The issue's coarse sensing makes the paper's adaptive law diverge on joint 4 of the
    bare SCARA; the MuJoCo plant reports the same divergence at the same time."""
    scenario = _paper_with_sensing("coarse", bare=True)
    messages = []
    for plant in ("pinocchio", "mujoco"):
        with pytest.raises(SimulationDiverged) as caught:
            simulate(scenario, "adaptive_paper", plant)
        messages.append(re.search(r"t = ([0-9.]+) s: joint '(\w+)'", str(caught.value)).groups())
    assert messages[0] == messages[1] and messages[0][1] == "joint4"
