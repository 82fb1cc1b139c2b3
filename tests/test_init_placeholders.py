"""apfc init's placeholder rules, on the values (init_scenario.placeholders), not on the text
build() renders from them. Independent expectations: the URDF's limits and inertias read
with pinocchio, the reference's peak speed from numpy differences of its samples."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from apfc.scenario import init as init_scenario
from apfc.robot import builtin as robots

from apfc import trajectory
from apfc.robot import Robot
from apfc.scenario import Scenario


@pytest.fixture(scope="module")
def ur3():
    """The UR3 from its URDF (no rotor inertia): every placeholder rule applies."""
    path = robots.urdf_path("ur3")
    robot = Robot.from_urdf(path, "tool0")
    return robot, pin.buildModelFromUrdf(str(path)), init_scenario.placeholders(
        robot, {"urdf": str(path), "payload_frame": "tool0"}, 1e-3)


def test_payload_is_a_fifth_of_the_links(ur3):
    _, model, p = ur3
    links = sum(model.inertias[i].mass for i in range(1, model.njoints))
    assert p.mass == pytest.approx(0.2 * links, rel=1e-12)
    mean_inertia = sum(np.trace(model.inertias[i].inertia) / 3 for i in range(1, model.njoints))
    assert p.inertia == pytest.approx(0.2 * mean_inertia, rel=1e-12)


def test_friction_follows_the_effort_limits(ur3):
    _, model, p = ur3
    for f, effort in zip(p.friction, model.effortLimit):
        assert f.effort == effort and f.effort_note == "URDF effort limit"
        assert f.Fc == pytest.approx((0.015 * effort, 1.1 * 0.015 * effort), rel=1e-12)
        assert f.Fs == pytest.approx((1.5 * f.Fc[0], 1.5 * f.Fc[1]), rel=1e-12)
        assert f.Fv == pytest.approx((0.2 * f.Fc[0], 0.2 * f.Fc[1]), rel=1e-12)
        assert f.sigma0 == pytest.approx(f.Fs[1] / 2e-4, rel=1e-12)  # break-away at 0.2 mrad
        assert f.sigma1 > 0


def test_the_armature_placeholder_is_a_thousandth_of_a_second_squared_per_effort(ur3):
    _, model, p = ur3
    assert p.armature_kind == "placeholder"
    expected = [float(f"{1e-3 * e:.3g}") for e in model.effortLimit]
    assert p.source["armature"] == expected
    np.testing.assert_array_equal(p.robot.armature, expected)


def test_v_max_is_the_peak_speed_rounded_up(ur3):
    _, _, p = ur3
    reference = trajectory.back_and_forth(p.start, p.amplitude, duration=init_scenario.DURATION,
                                          dt=p.control_period)
    peak = np.abs(np.diff(reference.q, axis=0)).max(axis=0) / p.control_period
    for f, speed in zip(p.friction, peak):
        assert speed - 1e-3 <= f.v_max <= speed + 0.1 + 1e-9
        assert math.isclose(round(f.v_max / 0.1) * 0.1, f.v_max, abs_tol=1e-9)


def test_the_reference_keeps_inside_the_limits(ur3):
    _, model, p = ur3
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    margin = np.maximum(0.1 * (upper - lower), 0.1)
    unbounded = (upper - lower) > init_scenario.UNBOUNDED_RANGE
    low = np.where(unbounded, -math.pi + 0.1 * 2 * math.pi, lower + margin)
    high = np.where(unbounded, math.pi - 0.1 * 2 * math.pi, upper - margin)
    assert (p.start >= low - 1e-9).all() and (p.start + p.amplitude <= high + 1e-9).all()


def test_a_urdf_without_effort_limits_gets_twice_its_peak_gravity(tmp_path):
    text = robots.SCARA_URDF.read_text()
    import re

    path = tmp_path / "no_effort.urdf"
    path.write_text(re.sub(r'effort="[^"]*"', 'effort="0"', text))
    robot = Robot.from_urdf(path, "tool_flange")
    p = init_scenario.placeholders(robot, {"urdf": str(path), "payload_frame": "tool_flange"})
    reference = trajectory.back_and_forth(p.start, p.amplitude, duration=init_scenario.DURATION,
                                          dt=p.control_period)
    gravity = np.max([np.abs(robot.terms(q, np.zeros(robot.nv)).D_R)
                      for q in reference.q[::50]], axis=0)
    for f, g in zip(p.friction, gravity):
        assert f.effort == pytest.approx(2 * g + 1.0, rel=1e-12)
        assert f.effort_note.startswith("no effort limit in the URDF")


def test_build_renders_the_values(ur3, tmp_path):
    robot, _, p = ur3
    text = init_scenario.render(p, "ur3_mine")
    path = tmp_path / "ur3_mine.toml"
    path.write_text(text)
    scenario = Scenario.from_toml(path)
    assert scenario.payload.mass == pytest.approx(p.mass, rel=1e-3)
    by_joint = {f.joint: f for f in scenario.friction}
    for f in p.friction:
        assert by_joint[f.joint].Fc == pytest.approx(list(f.Fc), rel=1e-3)
