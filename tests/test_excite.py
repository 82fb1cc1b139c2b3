"""The identification motion: inside the joint limits with the margin, within the speed
limits, with the friction runs the issue asks for, and a payload regressor better
conditioned than random motions'; `apfc excite` writes a scenario that loads."""

import math

import numpy as np
import pytest

from apfc import Scenario
from apfc.cli import main
from apfc.identify import excitation
from apfc.scenario.shipped import PAPER_SCARA


@pytest.fixture(scope="module")
def scara():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def motion(scara):
    return excitation.design(scara)


def test_motion_stays_inside_limits_and_speed_limits(scara, motion):
    model = scara.robot_model().pinocchio_model()
    reference = motion.reference
    for j in range(model.nv):
        kind = "prismatic" if "P" in model.joints[j + 1].shortname() else "revolute"
        lo, hi = model.lowerPositionLimit[j], model.upperPositionLimit[j]
        margin = excitation.MARGIN[kind]
        if math.isfinite(lo) and hi - lo < excitation.UNBOUNDED:
            assert reference.q[:, j].min() >= lo + margin - 1e-12
            assert reference.q[:, j].max() <= hi - margin + 1e-12
        speed = model.velocityLimit[j]
        if math.isfinite(speed) and speed > 0:
            assert np.abs(reference.v[:, j]).max() <= excitation.SPEED_FRACTION * speed + 1e-9
    # q, v, a agree with each other (a trackable reference): v = dq/dt, a = dv/dt
    dt = reference.dt
    np.testing.assert_allclose(np.gradient(reference.q, dt, axis=0)[1:-1], reference.v[1:-1],
                               atol=5e-3)


def test_friction_runs_cover_the_speeds_the_issue_asks(scara, motion):
    peak = np.abs(scara.reference_samples().v).max(axis=0)
    for j, spec in enumerate(scara.friction):
        speeds = motion.speeds[spec.joint]
        assert len(speeds) == excitation.SPEEDS
        assert speeds[0] < min(spec.vs)  # below the Stribeck velocity
        assert speeds[-1] <= peak[j] + 1e-12
        assert np.all(np.diff(np.log(speeds)) > 0)
        # each speed is held, positive then negative, while the other joints rest
        for speed in speeds:
            held = np.isclose(motion.reference.v[:, j], speed, rtol=1e-9)
            back = np.isclose(motion.reference.v[:, j], -speed, rtol=1e-9)
            assert held.sum() * motion.reference.dt >= excitation.MIN_CRUISE * 0.9
            assert back.sum() * motion.reference.dt >= excitation.MIN_CRUISE * 0.9
            others = np.delete(motion.reference.v[held], j, axis=1)
            assert np.abs(others).max() == 0.0


def test_exciting_trajectory_is_better_conditioned_than_random_motions(scara, motion):
    robot = scara.robot_model()
    limits = excitation.joint_limits(robot)
    design = excitation.PayloadDesign(robot, limits, scara.timing.control_period,
                                      (scara.payload.mass, scara.payload.inertia))
    rng = np.random.default_rng(2024)
    shape = (robot.nv, 2 * excitation.HARMONICS)
    random = [design.condition_number(rng.normal(size=shape)) for _ in range(10)]
    assert motion.condition_number < min(random)
    # the number reported is the one of [m0 Y_m, I0 Y_I] over the period's samples
    assert motion.condition_number >= 1.0


@pytest.mark.slow
def test_excite_command_writes_a_scenario_that_loads(tmp_path, capsys):
    out = tmp_path / "excite.toml"
    assert main(["excite", str(PAPER_SCARA), "-o", str(out), "--sensing", "coarse"]) == 0
    text = capsys.readouterr().out
    assert "condition number" in text and "identification motion" in text
    scenario = Scenario.from_toml(out)
    assert scenario.reference.kind == "csv"
    assert (tmp_path / "excite_reference.csv").exists()
    assert scenario.sensing is not None and scenario.sensing.velocity == "difference"
    assert scenario.timing.duration == pytest.approx(scenario.reference_samples().duration)


def test_presliding_segments_are_small_sinusoids_sized_on_the_linearised_loop(scara):
    """apfc excite --presliding-only: after the settle hold, one segment per joint in which
    only that joint moves, about the start posture, a 2 Hz sinusoid of 12 cycles; its
    reference amplitude times the PID loop's gain on the linearised LuGre spring
    (scipy.signal.freqresp of (Kd s^2 + Kp s + Ki) / (J s^3 + (sigma1 + Fv + Kd) s^2 +
    (sigma0 + Kp) s + Ki)) is 0.3 of the prior break-away displacement max Fs / sigma0."""
    from scipy import signal

    motion = excitation.design(scara, presliding="only")
    reference, robot = motion.reference, scara.robot_model()
    labels = [label for label, *_ in motion.segments]
    assert labels == ["settle"] + [f"presliding {n}" for n in robot.joint_names]
    assert math.isnan(motion.condition_number)
    pid = scara.controllers.pid
    H = robot.terms(motion.home, np.zeros(robot.nv)).H(scara.payload.mass, scara.payload.inertia)
    for j, (spec, (_, t0, t1)) in enumerate(zip(scara.friction, motion.segments[1:])):
        inside = (reference.t >= t0) & (reference.t <= t1)
        q = reference.q[inside]
        others = np.delete(q - motion.home, j, axis=1)
        assert np.all(others == 0)
        amplitude = np.max(np.abs(q[:, j] - motion.home[j]))
        assert t1 - t0 == pytest.approx(2 * excitation.PRESLIDING_HOLD + 12 / 2.0, abs=2e-3)
        Kp, Kd, Ki = (np.broadcast_to(np.asarray(g, float), (robot.nv,))[j]
                      for g in (pid.Kp, pid.Kd, pid.Ki))
        loop = signal.TransferFunction(
            [Kd, Kp, Ki], [H[j, j], spec.sigma1 + max(spec.Fv) + Kd, spec.sigma0 + Kp, Ki])
        _, response = signal.freqresp(loop, [2 * np.pi * 2.0])
        assert amplitude * abs(response[0]) == pytest.approx(
            0.3 * max(spec.Fs) / spec.sigma0, rel=1e-3)
        assert amplitude < 1e-3  # micro-motion: far inside the limits
