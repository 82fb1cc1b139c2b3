"""The three controllers (docs/method.md §4-§7) against the plain numpy reference of
tests/controller_reference.py, which uses only robot.terms(q, v) from apfc.

All checks are to 1e-10 relative to the magnitude of the quantities involved.
"""

import math
import re

import numpy as np
import pytest

import apfc
from apfc import controllers
from conftest import random_configuration
from controller_reference import (
    AdaptiveGains, Estimates, PidReference, adaptive_step, model_based_tau, tracking,
)

OK = apfc._core.StepStatus.ok
NON_FINITE = apfc._core.StepStatus.non_finite_measurement
RTOL = 1e-10


def assert_close(actual, expected, scale, what=""):
    actual = np.asarray(actual, float)
    expected = np.asarray(expected, float)
    assert actual.shape == expected.shape, what
    np.testing.assert_allclose(actual, expected, rtol=RTOL, atol=RTOL * max(scale, 1e-300),
                               err_msg=what)


def assert_estimates_close(controller, expected: Estimates, old: Estimates, what=""):
    got = Estimates.of(controller)
    scale = max(np.max(np.abs(expected.flat())), np.max(np.abs(old.flat())), 1e-300)
    assert_close(got.flat(), expected.flat(), scale, what)


# ---------------------------------------------------------------- random inputs

def region_velocity(rng, region, v_sw_pos, v_sw_neg):
    """A velocity in one of the four regions of (13): 0 mu1+, 1 mu2+, 2 mu1-, 3 mu2-."""
    if region == 0:
        return rng.uniform(0.0, v_sw_pos)
    if region == 1:
        return v_sw_pos + rng.uniform(0.05, 1.5)
    if region == 2:
        return -rng.uniform(1e-3, v_sw_neg)
    return -(v_sw_neg + rng.uniform(0.05, 1.5))


def random_sample(robot, rng, v_sw, k, outside=True):
    """(q, v, q_d, v_d, a_d) at step k. Over 4 consecutive steps every joint's measured
    and desired velocities each visit the four regions of (13), in different orders.

    outside: e has the sign of e' and |e| >= 0.1, so that |S_i| >= 0.1 for Lambda >= 1,
    outside the boundary layer of random_gains (Phi in [0.02, 0.09]). Otherwise the even
    joints get |S_i| < 0.02 (inside the layer), the odd ones stay mostly outside.
    """
    n = robot.nv
    q = random_configuration(robot.pinocchio_model(), rng)
    v = np.array([region_velocity(rng, (k + i) % 4, *v_sw[i]) for i in range(n)])
    v_d = np.array([region_velocity(rng, (k + i + 1) % 4, *v_sw[i]) for i in range(n)])
    if outside:
        e = np.sign(v - v_d) * rng.uniform(0.1, 0.3, n)
    else:
        even = np.arange(n) % 2 == 0
        v_d = np.where(even, v - rng.uniform(-0.009, 0.009, n), v_d)
        e = np.where(even, rng.uniform(-1e-3, 1e-3, n), np.sign(v - v_d) * 0.1)
    q_d = q - e
    a_d = rng.normal(size=n)
    return q, v, q_d, v_d, a_d


def random_gains(robot, rng, adaptation="paper", friction_velocity="measured"):
    n = robot.nv
    return AdaptiveGains(
        Lambda=rng.uniform(1.0, 10.0, n), K_S=rng.uniform(1.0, 10.0, n),
        Phi=rng.uniform(0.02, 0.09, n), D_FM=rng.uniform(0.0, 1.0, n),
        gamma_m=float(rng.uniform(1.0, 5.0)), gamma_I=float(rng.uniform(1.0, 5.0)),
        Gamma_FS=rng.uniform(0.5, 3.0, (n, 8)), Gamma_FD=rng.uniform(0.5, 3.0, (n, 2)),
        v_sw=rng.uniform(0.3, 1.0, (n, 2)), adaptation=adaptation,
        friction_velocity=friction_velocity, dt=0.01)


def make_adaptive(robot, gains: AdaptiveGains):
    return controllers.adaptive(robot, **gains.factory_kwargs())


def drive(robot, controller, gains, rng, steps, check=True):
    """Step the controller at random samples (checking each step against the reference)
    so that its estimates become random and nonzero."""
    for k in range(steps):
        sample = random_sample(robot, rng, gains.v_sw, k)
        old = Estimates.of(controller)
        ref = adaptive_step(robot, gains, old, *sample)
        tau, status = controller.step(0.01 * k, *sample)
        if check:
            assert status == OK
            assert_close(tau, ref.tau, ref.scale, f"tau at step {k}")
            assert_estimates_close(controller, ref.estimates_next, old, f"estimates at step {k}")


# ---------------------------------------------------------------- model-based, docs/method.md §7

def test_model_based_torque_and_S(robot, rng):
    n = robot.nv
    Lambda, K_S = rng.uniform(1.0, 10.0, n), rng.uniform(1.0, 10.0, n)
    controller = controllers.model_based(robot, Lambda, K_S)
    for k in range(5):
        q, v, q_d, v_d, a_d = random_sample(robot, rng, np.full((n, 2), 0.5), k)
        expected, tr = model_based_tau(robot, Lambda, K_S, q, v, q_d, v_d, a_d)
        tau, status = controller.step(0.0, q, v, q_d, v_d, a_d)
        assert status == OK
        scale = max(np.max(np.abs(expected)), np.max(np.abs(K_S * tr.S)))
        assert_close(tau, expected, scale, f"tau at step {k}")
        assert_close(controller.S, tr.S, np.max(np.abs(tr.S)), "S")


# ---------------------------------------------------------------- PID, docs/method.md §7

def test_pid_torque_and_anti_windup_recursion(rng):
    n = 5
    Kp, Kd = rng.uniform(10.0, 100.0, n), rng.uniform(1.0, 10.0, n)
    Ki = rng.uniform(5.0, 50.0, n)
    Ki[3] = 0.0  # no integral action: the clamp must not divide by zero
    limit = np.array([0.05, 0.1, 1e6, 0.02, 0.1])  # joint 2: never reached
    dt = 0.01
    controller = controllers.pid(n, Kp, Ki, Kd, integral_limit=limit, dt=dt)
    reference = PidReference(Kp, Ki, Kd, limit, dt)
    clamped = np.zeros(n, dtype=bool)
    # A constant-sign error for a while (winds the integral up to the clamp), then a sign
    # change (the clamped integral must unwind from the bound).
    for k in range(40):
        q = rng.normal(size=n)
        sign = 1.0 if k < 25 else -1.0
        q_d = q - sign * rng.uniform(0.2, 1.0, n)
        v, v_d, a_d = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        before = reference.integral.copy()
        expected = reference.step(q, v, q_d, v_d)
        tau, status = controller.step(dt * k, q, v, q_d, v_d, a_d)
        assert status == OK
        scale = max(np.max(np.abs(Kp * (q - q_d))), np.max(np.abs(Kd * (v - v_d))),
                    np.max(np.abs(Ki * before)))
        assert_close(tau, expected, scale, f"tau at step {k}")
        assert_close(controller.integral, reference.integral,
                     max(np.max(np.abs(reference.integral)), dt), f"integral at step {k}")
        with np.errstate(divide="ignore", invalid="ignore"):
            clamped |= np.isclose(np.abs(Ki * reference.integral), limit)
        assert np.all(np.abs(Ki * np.asarray(controller.integral)) <= limit * (1 + 1e-12))
    # the test exercised the clamp on the finite-limit joints with integral action
    assert clamped[[0, 1, 4]].all(), clamped


def test_pid_default_integral_limit_is_no_limit(rng):
    """The factory's default integral_limit=inf ("no anti-windup") must be accepted, and
    then the integral is the plain sum of dt e."""
    n, dt = 3, 0.01
    controller = controllers.pid(n, Kp=20.0, Ki=5.0, Kd=2.0, dt=dt)
    reference = PidReference(np.full(n, 20.0), np.full(n, 5.0), np.full(n, 2.0),
                             np.full(n, np.inf), dt)
    for k in range(5):
        q, q_d, v, v_d = (rng.normal(size=n) for _ in range(4))
        expected = reference.step(q, v, q_d, v_d)
        tau, status = controller.step(dt * k, q, v, q_d, v_d, np.zeros(n))
        assert status == OK
        assert_close(tau, expected, np.max(np.abs(expected)) + 20.0, f"tau at step {k}")


# ---------------------------------------------------------------- adaptive, docs/method.md §5-§6

@pytest.mark.parametrize("friction_velocity", ["measured", "desired"])
@pytest.mark.parametrize("adaptation", ["paper", "robust"])
def test_adaptive_control_and_adaptation_laws(robot, rng, adaptation, friction_velocity):
    gains = random_gains(robot, rng, adaptation, friction_velocity)
    controller = make_adaptive(robot, gains)
    n = robot.nv
    chained = Estimates.zeros(n)  # the reference's own recursion, never resynchronised
    nonzero_checks = 0
    mixed = False  # some joints inside the layer, some outside, at one step
    for k in range(12):
        sample = random_sample(robot, rng, gains.v_sw, k, outside=k < 8)
        old = Estimates.of(controller)
        if k >= 4:
            # by now the estimates are random and nonzero, in every region of (13)
            assert old.m != 0.0 and old.I != 0.0
            assert np.all(old.theta_FS != 0.0) and np.all(old.theta_FD > 0.0)
            nonzero_checks += 1
        ref = adaptive_step(robot, gains, old, *sample)
        tau, status = controller.step(0.01 * k, *sample)
        assert status == OK
        assert_close(tau, ref.tau, ref.scale, f"tau (17) at step {k}")
        assert_close(controller.S, ref.S, np.max(np.abs(ref.S)), f"S at step {k}")
        assert_estimates_close(controller, ref.estimates_next, old, f"estimates (18) at step {k}")
        inside = np.abs(ref.S) < gains.Phi
        mixed |= inside.any() and not inside.all()
        chained = adaptive_step(robot, gains, chained, *sample).estimates_next
    assert nonzero_checks == 8
    assert mixed, "the test never had joints on both sides of the boundary layer"
    got = Estimates.of(controller)
    assert_close(got.flat(), chained.flat(), np.max(np.abs(chained.flat())), "chained recursion")
    if adaptation == "robust":
        assert got.m >= 0.0 and got.I >= 0.0 and np.all(got.theta_FD >= 0.0)


def uncorrelated_sample(robot, rng):
    """A sample with e, e' of random, unrelated signs (S^T Y_m takes either sign)."""
    n = robot.nv
    q = random_configuration(robot.pinocchio_model(), rng)
    v, v_d = rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n)
    return q, v, q - rng.uniform(-0.5, 0.5, n), v_d, rng.normal(scale=3.0, size=n)


def find_sample(robot, rng, gains, est, wanted, tries=2000):
    for _ in range(tries):
        sample = uncorrelated_sample(robot, rng)
        ref = adaptive_step(robot, gains, est, *sample)
        if wanted(ref):
            return sample, ref
    pytest.fail("no sample found for the projection test")


def test_robust_projection_onto_nonnegative(robot, rng):
    """"robust": m^, I^, theta^_FD are projected onto >= 0 after the Euler step (from a
    positive estimate that the step would make negative, and from zero); theta^_FS is not
    projected; "paper" at the same step goes negative."""
    gains = random_gains(robot, rng, "robust")
    paper_gains = gains.with_(adaptation="paper")
    controller = make_adaptive(robot, gains)
    zero = Estimates.zeros(robot.nv)
    # step 1: from zero, m^ and I^ would both go negative
    sample, ref = find_sample(robot, rng, gains, zero,
                              lambda r: r.raw_next.m < 0.0 and r.raw_next.I < 0.0)
    paper = make_adaptive(robot, paper_gains)
    paper.step(0.0, *sample)
    assert Estimates.of(paper).m < 0.0 and Estimates.of(paper).I < 0.0
    controller.step(0.0, *sample)
    got = Estimates.of(controller)
    assert got.m == 0.0 and got.I == 0.0
    assert_estimates_close(controller, ref.estimates_next, zero, "projection from zero")
    assert np.any(got.theta_FS < 0.0), "theta^_FS is not projected"
    # typical size of one step's change of m^ and I^ (their rates do not depend on the estimates)
    changes = [adaptive_step(robot, gains, zero, *uncorrelated_sample(robot, rng)).raw_next
               for _ in range(100)]
    typical = {w: np.median([abs(getattr(c, w)) for c in changes]) for w in ("m", "I")}
    for which in ("m", "I"):
        # a small positive estimate (from zero, on a fresh controller) ...
        controller = make_adaptive(robot, gains)
        est = zero
        sample, ref = find_sample(
            robot, rng, gains, est,
            lambda r: 0.0 < getattr(r.raw_next, which) < 0.5 * typical[which])
        controller.step(0.0, *sample)
        assert_estimates_close(controller, ref.estimates_next, est, f"small positive {which}^")
        # ... then a step that would overshoot below zero: clipped at 0 after the Euler step
        est = Estimates.of(controller)
        assert getattr(est, which) > 0.0
        sample, ref = find_sample(robot, rng, gains, est,
                                  lambda r: getattr(r.raw_next, which) < 0.0)
        controller.step(0.0, *sample)
        assert getattr(Estimates.of(controller), which) == 0.0, f"{which}^ clipped at 0"
        assert_estimates_close(controller, ref.estimates_next, est, f"clip of {which}^")
    assert np.all(Estimates.of(controller).theta_FD >= 0.0)


def test_measured_and_desired_friction_velocity_differ(robot, rng):
    """The option changes the torque (the test above would not see a no-op option)."""
    gains = random_gains(robot, rng)
    a = make_adaptive(robot, gains)
    b = make_adaptive(robot, gains.with_(friction_velocity="desired"))
    for k in range(3):
        sample = random_sample(robot, rng, gains.v_sw, k)
        tau_a, _ = a.step(0.0, *sample)
        tau_b, _ = b.step(0.0, *sample)
    assert not np.allclose(tau_a, tau_b)


def test_friction_regressor_switching_points(robot, rng):
    """Velocities exactly at 0, v_sw+ and -v_sw- (the closed ends of (13))."""
    gains = random_gains(robot, rng)
    controller = make_adaptive(robot, gains)
    drive(robot, controller, gains, rng, steps=8)
    n = robot.nv
    for k, pick in enumerate((lambda i: 0.0, lambda i: gains.v_sw[i, 0],
                              lambda i: -gains.v_sw[i, 1],
                              lambda i: math.nextafter(gains.v_sw[i, 0], math.inf),
                              lambda i: math.nextafter(-gains.v_sw[i, 1], -math.inf))):
        q, _, q_d, v_d, a_d = random_sample(robot, rng, gains.v_sw, k)
        v = np.array([pick(i) for i in range(n)])
        old = Estimates.of(controller)
        ref = adaptive_step(robot, gains, old, q, v, q_d, v_d, a_d)
        tau, status = controller.step(0.0, q, v, q_d, v_d, a_d)
        assert status == OK
        assert_close(tau, ref.tau, ref.scale, f"tau at switching point {k}")
        assert_estimates_close(controller, ref.estimates_next, old, f"estimates at point {k}")


def inside_layer_sample(robot, rng, gains):
    """A sample with |S_i| < Phi_i for every joint."""
    n = robot.nv
    q = random_configuration(robot.pinocchio_model(), rng)
    e = rng.normal(scale=0.05, size=n)
    S = gains.Phi * rng.uniform(-0.9, 0.9, n)
    e_dot = S - gains.Lambda * e
    v_d = rng.uniform(-1.5, 1.5, n)
    sample = (q, v_d + e_dot, q - e, v_d, rng.normal(size=n))
    assert np.all(np.abs(tracking(gains.Lambda, *sample).S) < gains.Phi)
    return sample


@pytest.mark.parametrize("adaptation", ["paper", "robust"])
def test_adaptation_inside_boundary_layer(robot, rng, adaptation):
    gains = random_gains(robot, rng, adaptation)
    controller = make_adaptive(robot, gains)
    drive(robot, controller, gains, rng, steps=8)
    for _ in range(3):
        sample = inside_layer_sample(robot, rng, gains)
        old = Estimates.of(controller)
        ref = adaptive_step(robot, gains, old, *sample)
        tau, status = controller.step(0.0, *sample)
        assert status == OK
        assert_close(tau, ref.tau, ref.scale, "tau inside the layer (sat is linear)")
        new = Estimates.of(controller)
        if adaptation == "robust":
            # dead zone: S_delta = 0, no estimate moves
            np.testing.assert_allclose(new.flat(), old.flat(), rtol=1e-13, atol=1e-15)
        else:
            # the paper's law keeps adapting (theta^_FD strictly grows)
            assert_estimates_close(controller, ref.estimates_next, old, "paper inside layer")
            assert np.all(new.theta_FD > old.theta_FD)
            change = np.abs(new.flat() - old.flat())
            assert np.max(change) > 1e-6 * np.max(np.abs(old.flat()))


# ---------------------------------------------------------------- non-finite measurements

def make_controller(kind, robot, rng):
    n = robot.nv
    if kind == "pid":
        return controllers.pid(n, rng.uniform(10, 50, n), rng.uniform(1, 5, n),
                               rng.uniform(1, 5, n), integral_limit=1.0, dt=0.01)
    if kind == "model_based":
        return controllers.model_based(robot, rng.uniform(1, 10, n), rng.uniform(1, 10, n))
    return make_adaptive(robot, random_gains(robot, rng))


def controller_state(kind, c):
    state = [np.array(c.S)]
    if kind == "pid":
        state.append(np.array(c.integral))
    if kind == "adaptive":
        state.append(Estimates.of(c).flat())
    return state


@pytest.mark.parametrize("where", ["q", "v"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("kind", ["pid", "model_based", "adaptive"])
def test_non_finite_measurement(robot, rng, kind, bad, where):
    n = robot.nv
    v_sw = np.full((n, 2), 0.5)

    def corrupt(sample):
        q, v, q_d, v_d, a_d = (np.array(x, float) for x in sample)
        (q if where == "q" else v)[n // 2] = bad
        return q, v, q_d, v_d, a_d

    seed = int(rng.integers(0, 2**31 - 1))
    c = make_controller(kind, robot, np.random.default_rng(seed))
    twin = make_controller(kind, robot, np.random.default_rng(seed))  # never sees bad samples
    # before any valid step: zeros, and the state stays initial
    initial = controller_state(kind, c)
    tau, status = c.step(0.0, *corrupt(random_sample(robot, rng, v_sw, 0)))
    assert status == NON_FINITE
    np.testing.assert_array_equal(tau, np.zeros(n))
    for x, y in zip(initial, controller_state(kind, c)):
        np.testing.assert_array_equal(x, y)
    samples = [random_sample(robot, rng, v_sw, k) for k in range(6)]
    for k, s in enumerate(samples):
        last, status = c.step(0.01 * k, *s)
        assert status == OK
        expected, _ = twin.step(0.01 * k, *s)
        np.testing.assert_array_equal(last, expected)
        if k in (2, 4):
            before = controller_state(kind, c)
            tau, status = c.step(0.01 * k, *corrupt(samples[k + 1]))
            assert status == NON_FINITE
            assert np.all(np.isfinite(tau))
            np.testing.assert_array_equal(tau, last)  # the last valid torque
            for x, y in zip(before, controller_state(kind, c)):
                np.testing.assert_array_equal(x, y)  # S, integral, estimates untouched
    for x, y in zip(controller_state(kind, twin), controller_state(kind, c)):
        np.testing.assert_array_equal(x, y)


# ---------------------------------------------------------------- bad gains

ADAPTIVE_OK = dict(Lambda=5.0, K_S=10.0, Phi=0.05, D_FM=0.1, gamma_m=1.0, gamma_I=1.0,
                   Gamma_FS=1.0, Gamma_FD=1.0, v_sw=0.01, dt=1e-3)


@pytest.mark.parametrize("name, value", [
    ("K_S", 0.0), ("K_S", -1.0), ("K_S", np.ones(3)), ("K_S", np.nan),
    ("Lambda", 0.0), ("Lambda", -2.0), ("Lambda", [1.0, 2.0]), ("Lambda", np.inf),
    ("Phi", 0.0), ("Phi", -0.05), ("Phi", np.ones(5)),
    ("D_FM", -0.1),
    ("gamma_m", -1.0), ("gamma_I", -1.0), ("gamma_m", np.nan),
    ("Gamma_FS", -1.0), ("Gamma_FS", np.ones((4, 7))), ("Gamma_FD", -1.0),
    ("Gamma_FD", np.ones((3, 2))),
    ("v_sw", 0.0), ("v_sw", -0.01),
    ("dt", 0.0), ("dt", -1e-3), ("dt", np.nan),
])
def test_adaptive_rejects_bad_gain(name, value):
    robot = apfc.robot.builtin.load("scara")
    kwargs = dict(ADAPTIVE_OK, **{name: value})
    with pytest.raises(ValueError, match=re.escape(name)):
        controllers.adaptive(robot, **kwargs)


@pytest.mark.parametrize("name, value", [("adaptation", "papers"), ("adaptation", "Robust"),
                                         ("friction_velocity", "commanded")])
def test_adaptive_rejects_unknown_option(name, value):
    robot = apfc.robot.builtin.load("scara")
    with pytest.raises(ValueError, match=name):
        controllers.adaptive(robot, **dict(ADAPTIVE_OK, **{name: value}))


def test_adaptive_good_gains_accepted():
    robot = apfc.robot.builtin.load("scara")
    controllers.adaptive(robot, **ADAPTIVE_OK)
    controllers.adaptive(robot, **dict(ADAPTIVE_OK, gamma_m=0.0, gamma_I=0.0, D_FM=0.0,
                                       Gamma_FS=0.0, Gamma_FD=0.0))  # 0 freezes estimates


@pytest.mark.parametrize("name, value", [
    ("K_S", 0.0), ("K_S", -1.0), ("K_S", [1.0, 2.0]),
    ("Lambda", 0.0), ("Lambda", -1.0), ("Lambda", np.ones(6)),
])
def test_model_based_rejects_bad_gain(name, value):
    robot = apfc.robot.builtin.load("scara")
    kwargs = dict(dict(Lambda=5.0, K_S=10.0), **{name: value})
    with pytest.raises(ValueError, match=re.escape(name)):
        controllers.model_based(robot, **kwargs)


@pytest.mark.parametrize("name, value", [
    ("Kp", 0.0), ("Kp", -1.0), ("Kp", [1.0, 2.0]), ("Kd", 0.0), ("Kd", -1.0),
    ("Ki", -1.0), ("Ki", np.ones(4)), ("integral_limit", -1.0), ("dt", 0.0), ("dt", -0.01),
])
def test_pid_rejects_bad_gain(name, value):
    kwargs = dict(dict(Kp=10.0, Ki=1.0, Kd=1.0, integral_limit=1.0, dt=1e-3), **{name: value})
    with pytest.raises(ValueError, match=re.escape(name)):
        controllers.pid(3, **kwargs)


def test_reference_friction_regressor_switching():
    """The reference's own (13), by hand: closed at 0 and at +-v_sw, open beyond."""
    from controller_reference import xi_FD, xi_FS
    np.testing.assert_array_equal(xi_FS(0.0, 0.2, 0.3), [1, 0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(xi_FS(0.2, 0.2, 0.3), [1, 0.2, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(xi_FS(0.5, 0.2, 0.3), [0, 0, 1, 0.5, 0, 0, 0, 0])
    np.testing.assert_array_equal(xi_FS(-0.3, 0.2, 0.3), [0, 0, 0, 0, 1, -0.3, 0, 0])
    np.testing.assert_array_equal(xi_FS(-0.1, 0.2, 0.3), [0, 0, 0, 0, 1, -0.1, 0, 0])
    np.testing.assert_array_equal(xi_FS(-0.4, 0.2, 0.3), [0, 0, 0, 0, 0, 0, 1, -0.4])
    np.testing.assert_array_equal(xi_FD(-0.4), [1, 0.4])
