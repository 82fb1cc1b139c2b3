"""The shipped Panda and UR5 scenarios follow the paper's experiment (docs/method.md §8) and the
SCARA file's rules, and the C_I ablation runs (apfc.studies.ablation)."""

import numpy as np
import pinocchio as pin
import pytest

from apfc.studies import ablation
from apfc.controllers import per_joint
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, SCENARIOS
from apfc.simulation import CONTROLLERS, simulate

ARMS = {"panda": "panda_hand_tcp", "ur5": "tool0"}


@pytest.fixture(scope="module", params=sorted(ARMS))
def arm(request):
    return Scenario.from_toml(SCENARIOS[request.param])


@pytest.fixture(scope="module")
def runs(arm):
    return {name: simulate(arm, name) for name in CONTROLLERS}


def test_the_mapping_names_every_shipped_robot():
    assert SCENARIOS["scara"] == PAPER_SCARA
    assert set(SCENARIOS) == {"scara", "panda", "ur5"}
    for name, path in SCENARIOS.items():
        assert Scenario.from_toml(path).robot.name == name


def test_payload_is_a_fifth_of_the_links_at_the_flange_with_an_offset(arm):
    robot = arm.robot_model()
    assert robot.payload_frame == ARMS[arm.robot.name]
    assert np.linalg.norm(arm.robot.payload_offset) > 0.01
    model = robot.pinocchio_model()
    link_mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    link_inertia = sum(np.trace(model.inertias[i].inertia) / 3 for i in range(1, model.njoints))
    assert arm.payload.mass / link_mass == pytest.approx(0.20, abs=0.01)
    assert arm.payload.inertia / link_inertia == pytest.approx(0.20, abs=0.01)


def test_reference_moves_every_joint_both_ways_within_limits_and_away_from_singularities(arm):
    robot = arm.robot_model()
    model, data = robot.pinocchio_model(), robot.pinocchio_model().createData()
    reference = arm.reference_samples()
    margin = 0.2
    assert np.all(reference.q >= model.lowerPositionLimit + margin)
    assert np.all(reference.q <= model.upperPositionLimit - margin)
    assert np.all(reference.v.max(axis=0) > 0.5) and np.all(reference.v.min(axis=0) < -0.5)
    peak = np.abs(reference.v).max(axis=0)
    assert np.all(peak < 0.9 * model.velocityLimit)
    for spec, speed in zip(arm.friction, peak):  # v_max: the peak speed, rounded up
        assert speed <= min(spec.v_max) < speed + 0.15
    frame = model.getFrameId(robot.payload_frame)
    for q in reference.q[::20]:
        pin.framesForwardKinematics(model, data, q)
        position = data.oMf[frame].translation
        assert position[2] > 0.25 and np.hypot(position[0], position[1]) > 0.3
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.linalg.svd(J, compute_uv=False)[5] > 0.1


def test_gains_follow_the_scara_rules(arm):
    n = arm.robot_model().nv
    c = arm.controllers
    K_S = per_joint(c.K_S, n, "K_S")
    np.testing.assert_allclose(per_joint(c.pid.Kp, n, "Kp"), K_S * c.Lambda)
    np.testing.assert_allclose(per_joint(c.pid.Kd, n, "Kd"), K_S)
    D_FM = per_joint(c.adaptive.D_FM, n, "D_FM")
    np.testing.assert_allclose(per_joint(c.adaptive.Phi, n, "Phi"), 2 * D_FM / K_S, rtol=0.03)
    largest_Fs = np.array([max(spec.Fs) for spec in arm.friction])
    np.testing.assert_allclose(D_FM, largest_Fs, rtol=0.03)
    # K_S = 40 rad/s x the mean loaded joint inertia of the bare arm (without its rotor
    # inertia, which only adds margin) along the reference
    robot, reference = arm.robot_model(), arm.reference_samples()
    H = np.mean([np.diag(t.H_R + arm.payload.mass * t.H_m + arm.payload.inertia * t.H_I)
                 for t in (robot.terms(q, np.zeros(n)) for q in reference.q[::100])], axis=0)
    H -= robot.armature
    np.testing.assert_allclose(K_S / H, 40.0, rtol=0.05)


def test_friction_takes_ten_to_fifteen_percent_of_the_effort(runs):
    for result in runs.values():
        assert 0.10 <= result.metrics["friction_share"] <= 0.15


def test_adaptive_controller_beats_both_baselines(runs):
    E = {name: result.metrics["E_A"] for name, result in runs.items()}
    for law in ("adaptive_paper", "adaptive"):  # the paper's law and the default
        assert E[law] < 0.5 * E["pid"] and E[law] < 0.5 * E["model_based"], law
    assert E["adaptive_robust"] < E["pid"]


# ----------------------------------------------------------------------- ablation


def test_c_i_ablation_runs_and_shows_the_missing_term():
    """Panda without friction, one cycle: only the payload model differs. Without C_I the
    tracking error is several times larger and I^ settles later."""
    scenario = Scenario.from_toml(SCENARIOS["panda"])
    document = ablation.include_C_I(scenario, friction=False)
    assert document["setup"]["friction"] is False
    with_C_I, without_C_I = document["with_C_I"], document["without_C_I"]
    assert without_C_I["E_A"] > 3 * with_C_I["E_A"]
    assert with_C_I["I"]["last_cycle_relative_error"] < 0.05
    assert with_C_I["I"]["settled_within_10pct_at"] < 0.5
    assert (without_C_I["I"]["settled_within_10pct_at"] or np.inf) > 1.0
    table = ablation.format_ablation(document)
    assert "with_C_I" in table and "without_C_I" in table


def test_c_i_ablation_variant_edits_only_what_it_says():
    scenario = Scenario.from_toml(SCENARIOS["panda"])
    two = ablation.variant(scenario, include_C_I=False, cycles=2)
    assert two.controllers.adaptive.include_C_I is False
    assert two.timing.duration == pytest.approx(2 * scenario.timing.duration)
    assert two.reference_samples().q.shape[0] == 2 * scenario.reference_samples().q.shape[0] - 1
    assert two.friction == scenario.friction
    assert two.controllers.K_S == scenario.controllers.K_S
    with pytest.raises(ValueError, match="cycles"):
        ablation.variant(scenario, True, cycles=0)
