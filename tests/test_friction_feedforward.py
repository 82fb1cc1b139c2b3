"""The friction-feedforward baseline (docs/method.md §7.1): tau = Y_R - K_S S + tau_FS(q_d')
of a fixed friction model, against a numpy reimplementation (Y_R from robot.terms, the
static curve (7) from tests/friction_reference.py) to 1e-10."""

import numpy as np
import pytest

import apfc
from apfc import _core
from apfc.friction import LuGre
from controller_reference import model_based_tau
from friction_reference import LuGreParams, static_torque
from test_controllers import assert_close, random_sample

OK = _core.StepStatus.ok


def random_friction(rng, n):
    """One asymmetric LuGre per joint: Fs > Fc, every directional value different."""
    models = []
    for _ in range(n):
        Fc = rng.uniform(0.2, 2.0, 2)
        models.append(LuGreParams.make(
            sigma0=rng.uniform(1e3, 1e5), sigma1=rng.uniform(1.0, 100.0),
            Fv=tuple(rng.uniform(0.05, 1.0, 2)), Fc=tuple(Fc),
            Fs=tuple(Fc * rng.uniform(1.1, 2.0, 2)), vs=tuple(rng.uniform(0.005, 0.1, 2))))
    return models


def feedforward_tau(robot, Lambda, K_S, friction, q, v, q_d, v_d, a_d):
    """docs/method.md (7.1), in numpy: the model-based torque plus (7) at q_d'."""
    tau, tr = model_based_tau(robot, Lambda, K_S, q, v, q_d, v_d, a_d)
    ff = np.array([static_torque(p, v_d[i]) for i, p in enumerate(friction)])
    return tau + ff, tr, ff


def core_controller(robot, Lambda, K_S, friction):
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = Lambda, K_S
    return _core.FrictionFeedforwardController(
        robot.core, gains, [LuGre(**p.kwargs()).core for p in friction])


def test_core_equals_the_numpy_reference(robot, rng):
    n = robot.nv
    Lambda, K_S = rng.uniform(1.0, 10.0, n), rng.uniform(1.0, 10.0, n)
    friction = random_friction(rng, n)
    controller = core_controller(robot, Lambda, K_S, friction)
    v_sw = np.array([[p.vs[0], p.vs[1]] for p in friction])
    for k in range(8):  # v_d visits both directions, below and above vs (random_sample)
        q, v, q_d, v_d, a_d = random_sample(robot, rng, v_sw, k)
        expected, tr, ff = feedforward_tau(robot, Lambda, K_S, friction, q, v, q_d, v_d, a_d)
        tau, status = controller.step(0.0, q, v, q_d, v_d, a_d)
        assert status == OK
        scale = max(np.max(np.abs(expected)), np.max(np.abs(K_S * tr.S)), np.max(np.abs(ff)))
        assert_close(tau, expected, scale, f"tau at step {k}")
        assert_close(controller.S, tr.S, np.max(np.abs(tr.S)), "S")


def test_feedforward_at_rest_is_the_model_based_law(robot, rng):
    """tau_FS(0) = 0: at q_d' = 0 the law is the model-based one, bit for bit, whatever the
    measured velocity (the curve is evaluated at the reference, not the measurement)."""
    n = robot.nv
    Lambda, K_S = rng.uniform(1.0, 10.0, n), rng.uniform(1.0, 10.0, n)
    ff = core_controller(robot, Lambda, K_S, random_friction(rng, n))
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = Lambda, K_S
    mb = _core.ModelBasedController(robot.core, gains)
    q, v, q_d, _, a_d = random_sample(robot, rng, np.full((n, 2), 0.05), 0)
    v_d = np.zeros(n)
    assert np.array_equal(ff.step(0.0, q, v, q_d, v_d, a_d)[0], mb.step(0.0, q, v, q_d, v_d, a_d)[0])


def test_frictionless_model_is_the_model_based_law(rng):
    robot = apfc.robots.load("scara")
    n = robot.nv
    gains = _core.SlidingGains()
    gains.Lambda, gains.K_S = np.full(n, 5.0), np.full(n, 3.0)
    ff = _core.FrictionFeedforwardController(robot.core, gains, [])
    mb = _core.ModelBasedController(robot.core, gains)
    sample = random_sample(robot, rng, np.full((n, 2), 0.05), 1)
    assert np.array_equal(ff.step(0.0, *sample)[0], mb.step(0.0, *sample)[0])


def test_core_rejects_a_model_per_joint_of_the_wrong_count(rng):
    robot = apfc.robots.load("scara")
    friction = random_friction(rng, robot.nv - 1)
    with pytest.raises(apfc.errors.CoreInputError,
                       match=r"^friction_model has 3 LuGre models, expected one per joint \(4\)"):
        core_controller(robot, np.ones(robot.nv), np.ones(robot.nv), friction)
