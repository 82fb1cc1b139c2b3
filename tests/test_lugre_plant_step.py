"""The LuGre step as the plant uses it: friction linearized in the end-of-step velocity
(LuGre::linearizeStep) so that the joint velocity is solved implicitly, then z advanced
with the exact frozen-velocity solution (LuGre::stepZ).

The closed systems here are integrated in the test with that scheme, and compared with
scipy's Radau on the same ODE written independently (friction_reference.py)."""

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))
import friction_reference as ref  # noqa: E402

import apfc  # noqa: E402

H_DEFAULT = 1e-4


def spring_pulled_mass(lugre, t_end, h, m=1.0, k=2.0, v_pull=0.1):
    """m x'' = k (v_pull t - x) - tau_F, advanced with the plant's implicit scheme."""
    core = lugre.core
    n = int(round(t_end / h))
    x = v = z = 0.0
    xs, vs, taus = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    xs[0] = vs[0] = taus[0] = 0.0
    for i in range(n):
        c0, c1 = core.linearize_step(z, v, h)
        spring = k * (v_pull * i * h - x)
        # m (v1 - v)/h = spring - (c0 + c1 v1)
        v_next = (m * v + h * (spring - c0)) / (m + h * c1)
        z = core.step_z(z, v_next, h)
        x += h * v_next
        v = v_next
        xs[i + 1], vs[i + 1], taus[i + 1] = x, v, c0 + c1 * v_next
    return np.arange(n + 1) * h, xs, vs, taus


def slip_times(t, v, level=0.05):
    return t[1:][(v[:-1] < level) & (v[1:] >= level)]


@pytest.fixture(scope="module")
def stick_slip_runs():
    lugre = apfc.LuGre.canudas_de_wit_1995()
    t_end = 20.0
    t_ref = np.arange(int(t_end / H_DEFAULT) + 1) * H_DEFAULT
    _, v_ref, _, tau_ref = ref.stick_slip(ref.TABLE_I, t_ref)
    return {
        "reference": (t_ref, v_ref, tau_ref),
        "plant": spring_pulled_mass(lugre, t_end, H_DEFAULT),
    }


def test_plant_scheme_reproduces_stick_slip(stick_slip_runs):
    """Same slip instants (within 1 % of the period over three cycles; the scheme is first
    order, and measured 0.7 % at h = 1e-4 by the third slip), an error that shrinks with
    the step, and the same break-away peak."""
    t_ref, v_ref, tau_ref = stick_slip_runs["reference"]
    t, _, v, tau = stick_slip_runs["plant"]
    slips_ref, slips = slip_times(t_ref, v_ref), slip_times(t, v)
    assert len(slips_ref) >= 3 and len(slips) == len(slips_ref)
    period = np.diff(slips_ref).mean()
    np.testing.assert_allclose(slips, slips_ref, atol=0.01 * period)
    t_half, _, v_half, _ = spring_pulled_mass(apfc.LuGre.canudas_de_wit_1995(), 20.0,
                                              H_DEFAULT / 2)
    slips_half = slip_times(t_half, v_half)
    assert np.all(np.abs(slips_half - slips_ref) < np.abs(slips - slips_ref))
    Fs = ref.TABLE_I.Fs[0]
    assert tau.max() == pytest.approx(tau_ref.max(), abs=0.01 * Fs)
    # It sticks: the velocity returns to about zero between slips.
    between = (t > slips[0] + 0.5 * period) & (t < slips[1] - 0.1 * period)
    assert np.abs(v[between]).min() < 1e-3


@pytest.mark.parametrize("h", [1e-4, 1e-3, 5e-3])
def test_plant_scheme_is_stable_where_explicit_euler_is_not(h):
    """A light joint (10 g) on stiff bristles (sigma0 = 1e5): the bristle spring has an
    eigenfrequency of sqrt(sigma0/m) ~ 3.2e3 rad/s and a damping rate sigma1/m ~ 3e4 1/s,
    so explicit Euler needs h < ~7e-5. The implicit scheme stays bounded at any step, and
    its friction never exceeds the static break-away level by more than the damping term."""
    lugre = apfc.LuGre.canudas_de_wit_1995()
    t, x, v, tau = spring_pulled_mass(lugre, t_end=4.0, h=h, m=0.01)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(tau))
    assert np.abs(v).max() < 1.0  # the pulled end moves at 0.1 m/s
    assert np.abs(tau).max() < 2 * max(lugre.Fs)

    # The same system with explicit Euler on (x, v, z) diverges at these steps.
    core, m, k = lugre.core, 0.01, 2.0
    xe = ve = ze = 0.0
    diverged = False
    for i in range(int(0.05 / h)):
        F = core.torque(ze, ve)
        g = lugre.g(ve)
        ze, xe, ve = (ze + h * (ve - lugre.sigma0 * abs(ve) * ze / g), xe + h * ve,
                      ve + h * (k * (0.1 * i * h - xe) - F) / m)
        if not np.isfinite(ve) or abs(ve) > 1e3:
            diverged = True
            break
    assert diverged


def test_linearization_is_the_end_of_step_torque():
    """c0 + c1 v1 equals tau_F evaluated with z advanced at the frozen start rate, for
    any v1 (a property of the affine form, checked against a numpy evaluation)."""
    lugre = apfc.LuGre(sigma0=2e4, sigma1=150.0, Fv=(0.5, 0.3), Fc=(1.0, 1.2),
                       Fs=(1.5, 1.9), vs=(0.01, 0.02))
    rng = np.random.default_rng(7)
    for _ in range(50):
        z = rng.uniform(-1, 1) * lugre.z_max
        v0 = rng.normal(scale=0.05)
        h = 10 ** rng.uniform(-5, -2)
        c0, c1 = lugre.core.linearize_step(z, v0, h)
        Fv = lugre.Fv[0] if v0 >= 0 else lugre.Fv[1]
        a = lugre.sigma0 * abs(v0) / lugre.g(v0)
        for v1 in rng.normal(scale=0.05, size=3):
            # z1 from the frozen-rate ODE z' = v1 - a z, solved exactly.
            z1 = z * np.exp(-a * h) + (v1 * h if a == 0 else v1 * (1 - np.exp(-a * h)) / a)
            expected = lugre.sigma0 * z1 + lugre.sigma1 * (v1 - a * z1) + Fv * v1
            assert c0 + c1 * v1 == pytest.approx(expected, rel=1e-9, abs=1e-12)
        assert c1 > 0


@pytest.mark.parametrize("name", ["scara", "panda"])
def test_a_plant_substep_is_aba_with_the_friction_damping_added_to_the_armature(name):
    """docs/method.md §2: the substep's implicit solve (M + h diag(c1)) v1 = M v0 +
    h (tau - b - c0) is the forward dynamics of the arm under tau - c0 - c1 v0 with h c1
    added to its armature. The C++ plant's v1 (CRBA, bias pass, Cholesky) equals
    pinocchio's ABA on such a model, and the same solve in numpy, to rounding."""
    import pinocchio

    from apfc.scenario import Scenario
    from apfc.scenario.shipped import SCENARIOS

    scenario = Scenario.from_toml(SCENARIOS[name])
    robot, payload, h = scenario.robot_model(), scenario.payload, scenario.timing.plant_step
    lugres = [lugre.core for lugre in scenario.friction_models()]
    plant = apfc._core.PinocchioPlant(robot.core, payload.mass, payload.inertia, lugres, h)
    rng = np.random.default_rng(7)
    model = robot.augmented_model(payload.mass, payload.inertia)
    assert np.any(model.armature > 0)  # the rotor inertia is in the model
    data = model.createData()
    for _ in range(5):
        q0 = scenario.reference_samples().q[0] + rng.normal(scale=0.3, size=robot.nv)
        v0 = rng.normal(scale=0.5, size=robot.nv)
        z0 = rng.uniform(-0.9, 0.9, robot.nv) * np.array([l.z_bound for l in lugres])
        tau = rng.normal(scale=5.0, size=robot.nv)
        plant.reset(q0, v0, z0)
        plant.substep(tau)
        lin = [lugre.linearize_step(z, v, h) for lugre, z, v in zip(lugres, z0, v0)]
        c0, c1 = np.array([c for c, _ in lin]), np.array([c for _, c in lin])

        M = pinocchio.crba(model, data, q0)
        M = np.triu(M) + np.triu(M, 1).T
        b = pinocchio.rnea(model, data, q0, v0, np.zeros(robot.nv))
        v1_solve = np.linalg.solve(M + h * np.diag(c1), M @ v0 + h * (tau - b - c0))
        damped = model.copy()
        damped.armature = model.armature + h * c1
        v1_aba = v0 + h * pinocchio.aba(damped, damped.createData(), q0, v0, tau - c0 - c1 * v0)
        scale = np.abs(v1_solve).max()
        np.testing.assert_allclose(plant.v, v1_solve, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(v1_aba, v1_solve, rtol=0, atol=1e-12 * scale)
