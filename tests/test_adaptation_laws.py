"""The adaptation modifications of docs/method.md §9 (desired compensation, dead zone,
projection, sigma- and e-modification, composite adaptation) against the numpy
reimplementation of tests/controller_reference.py, their invariants (the box, the Lyapunov
bounds) on the closed loop, and their bad input."""

import copy
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import apfc
from apfc import _core, controllers
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from controller_reference import (
    Estimates, ModifiedAdaptiveReference, Modifications,
)
from test_controllers import assert_close, random_gains, random_sample

OK = apfc._core.StepStatus.ok
PAPER = tomllib.loads(PAPER_SCARA.read_text())


def tight_box(n):
    """A box that the random steps below hit on every side."""
    return dict(m_bounds=(-0.05, 0.04), I_bounds=(0.0, 0.03),
                theta_FS_bounds=(-0.02, np.linspace(0.01, 0.03, n)),
                theta_FD_bounds=(np.zeros((n, 2)), np.full((n, 2), 0.02)))


# composite_gate_memory of the event-gate cases: at T_f = 0.03 s and the steps' dt = 0.01 s,
# 0.027 s, so that the rows are off for steps 6-8 after the change (0, 0.01 and 0.02 s after
# it) and count again from step 9 (0.03 s), away from a rounding tie.
GATE_MEMORY = 0.9


def variants(n, rng):
    zone = rng.uniform(0.05, 0.3, n)
    composite = dict(composite=True, composite_time_constant=0.03,
                     composite_weight=rng.uniform(0.5, 2.0, n))
    return {
        "desired": Modifications(regressor="desired"),
        "desired+feedback": Modifications(regressor="desired", desired_feedback=3.0),
        "dead_zone": Modifications(dead_zone=zone),
        "projection": Modifications(**tight_box(n)),
        "sigma": Modifications(leakage="sigma", sigma=(0.3, 0.5, 0.2, 0.4), m_nominal=0.7,
                               I_nominal=0.1),
        "e_mod": Modifications(leakage="e", sigma=(0.3, 0.5, 0.2, 0.4), m_nominal=0.7,
                               I_nominal=0.1),
        "composite": Modifications(**composite),
        "composite_implicit": Modifications(**composite, composite_step="implicit"),
        "everything": Modifications(regressor="desired", desired_feedback=1.0, dead_zone=zone,
                                    leakage="e", sigma=(0.1, 0.2, 0.3, 0.1), **tight_box(n),
                                    **composite),
        "composite_friction": Modifications(**composite, composite_friction=True),
        "composite_friction_implicit": Modifications(**composite, composite_friction=True,
                                                     composite_step="implicit"),
        # T_f short enough for the gate (3 T_f of sliding) to open within the twelve steps
        "composite_gate": Modifications(**{**composite, "composite_time_constant": 0.002},
                                        composite_friction=True, composite_step="implicit",
                                        composite_min_speed=rng.uniform(0.05, 0.5, n)),
        "least_squares": Modifications(**composite, composite_friction=True,
                                       composite_gain="least_squares", composite_forgetting=0.7),
        "least_squares_box": Modifications(**composite, composite_friction=True, **tight_box(n),
                                composite_gain="least_squares"),
        "least_squares_leakage": Modifications(**composite, composite_friction=True, leakage="e",
                                 sigma=(0.1, 0.2, 0.3, 0.1), composite_gain="least_squares"),
        # The target's input as applied: the test clips the torque before reporting it.
        "composite_applied": Modifications(**composite, composite_step="implicit",
                                           composite_input="applied"),
        "least_squares_applied": Modifications(**composite, composite_friction=True,
                                               composite_gain="least_squares",
                                               composite_input="applied"),
        "least_squares_everything": Modifications(
            regressor="desired", leakage="e", sigma=(0.1, 0.2, 0.3, 0.1), **tight_box(n),
            **{**composite, "composite_time_constant": 0.002}, composite_friction=True,
            composite_gain="least_squares", composite_forgetting=2.0,
            composite_min_speed=rng.uniform(0.05, 0.5, n)),
        "everything_implicit": Modifications(
            regressor="desired", desired_feedback=1.0, dead_zone=zone, leakage="e",
            sigma=(0.1, 0.2, 0.3, 0.1), **tight_box(n), **composite, composite_step="implicit"),
        # The information form (Omega = P^-1), with the least-squares cases' options.
        "information": Modifications(**composite, composite_friction=True,
                                     composite_gain="information", composite_forgetting=0.7),
        "information_box": Modifications(**composite, composite_friction=True, **tight_box(n),
                                         composite_gain="information"),
        # ... forgetting at lambda_0 max_j Omega_jj P0_jj (the covariance form's rate on the
        # most informed coordinate)
        "information_scaled": Modifications(**composite, composite_friction=True, **tight_box(n),
                                            composite_gain="information", composite_forgetting=0.7,
                                            composite_forgetting_scaled=True),
        # ... the friction's blocks forgetting slower than the payload's head (time-scale
        # separation), plain and scaled, and the head alone forgetting (lambda_F = 0)
        "information_separated": Modifications(**composite, composite_friction=True,
                                               composite_gain="information",
                                               composite_forgetting=3.0,
                                               composite_friction_forgetting=0.2),
        "information_separated_scaled": Modifications(
            **composite, composite_friction=True, **tight_box(n), composite_gain="information",
            composite_forgetting=0.7, composite_forgetting_scaled=True,
            composite_friction_forgetting=0.05),
        "information_friction_kept": Modifications(**composite, composite_friction=True,
                                                   composite_gain="information",
                                                   composite_forgetting=3.0,
                                                   composite_friction_forgetting=0.0),
        "information_leakage": Modifications(**composite, composite_friction=True, leakage="e",
                                             sigma=(0.1, 0.2, 0.3, 0.1),
                                             composite_gain="information"),
        "information_applied": Modifications(**composite, composite_friction=True,
                                             composite_gain="information",
                                             composite_input="applied"),
        # The filter's signals linear between samples (first-order hold), in the
        # gradient, implicit and information forms
        "composite_first_order": Modifications(**composite,
                                               composite_signal_hold="first_order"),
        "composite_friction_first_order": Modifications(
            **composite, composite_friction=True, composite_step="implicit",
            composite_signal_hold="first_order"),
        "information_first_order": Modifications(**composite, composite_friction=True,
                                                 composite_gain="information",
                                                 composite_forgetting=0.7,
                                                 composite_signal_hold="first_order"),
        # ... with the payload's information restarted at step 6 (a grasp the program knows)
        "information_restart": Modifications(**composite, composite_friction=True,
                                             composite_gain="information",
                                             composite_forgetting=0.7,
                                             composite_forgetting_scaled=True,
                                             composite_payload_restart=True),
        # The second-order filter 1/(T_f s + 1)^2 ((9.3b)), in the gradient, implicit and
        # information forms, and the event gate (every row off for composite_gate_memory
        # T_f after step 6's payload change), alone and with the restart and the speed gate
        "composite_second_order": Modifications(**composite, composite_filter="second_order"),
        "composite_friction_second_order": Modifications(
            **composite, composite_friction=True, composite_step="implicit",
            composite_signal_hold="first_order", composite_filter="second_order"),
        "information_second_order": Modifications(**composite, composite_friction=True,
                                                  composite_gain="information",
                                                  composite_forgetting=0.7,
                                                  composite_filter="second_order"),
        "composite_event_gate": Modifications(**composite, composite_event_gate=True,
                                              composite_gate_memory=GATE_MEMORY),
        "information_event_gate": Modifications(
            **composite, composite_friction=True, composite_gain="information",
            composite_forgetting=0.7, composite_payload_restart=True,
            composite_event_gate=True, composite_gate_memory=GATE_MEMORY,
            composite_min_speed=rng.uniform(0.05, 0.5, n), composite_filter="second_order"),
        # The instrument Z on (q_d, v_d) ((9.5e); the samples' q_d is far from q, so Z is far
        # from W): the payload's gradient, its implicit step, the whole implicit system, the
        # covariance and the information forms
        "composite_instrument": Modifications(**composite, composite_regression="instrument"),
        "composite_instrument_implicit": Modifications(**composite, composite_step="implicit",
                                                       composite_regression="instrument"),
        "composite_friction_instrument": Modifications(
            regressor="desired", **composite, composite_friction=True,
            composite_regression="instrument"),
        "composite_friction_instrument_implicit": Modifications(
            regressor="desired", **composite, composite_friction=True,
            composite_step="implicit", composite_signal_hold="first_order",
            composite_regression="instrument"),
        "least_squares_instrument": Modifications(
            regressor="desired", **composite, composite_friction=True,
            composite_gain="least_squares", composite_forgetting=0.7,
            composite_regression="instrument"),
        "information_instrument": Modifications(
            regressor="desired", leakage="e", sigma=(0.1, 0.2, 0.3, 0.1), **composite,
            composite_friction=True, composite_gain="information", composite_forgetting=0.7,
            composite_forgetting_scaled=True, composite_payload_restart=True,
            composite_signal_hold="first_order", composite_regression="instrument"),
        "information_instrument_second_order": Modifications(
            regressor="desired", **composite, composite_friction=True,
            composite_gain="information", composite_forgetting=0.7,
            composite_filter="second_order", composite_event_gate=True,
            composite_gate_memory=GATE_MEMORY, composite_regression="instrument"),
        # ... and W, y on (q_d, v_d): the gradient, the implicit system, the information form
        "composite_desired": Modifications(**composite, composite_regression="desired"),
        "composite_friction_desired_implicit": Modifications(
            regressor="desired", **composite, composite_friction=True,
            composite_step="implicit", composite_regression="desired"),
        "information_desired": Modifications(
            regressor="desired", **{**composite, "composite_time_constant": 0.002},
            composite_friction=True, composite_gain="information", composite_forgetting=0.7,
            composite_signal_hold="first_order", composite_min_speed=rng.uniform(0.05, 0.5, n),
            composite_regression="desired"),
        "information_everything": Modifications(
            regressor="desired", leakage="e", sigma=(0.1, 0.2, 0.3, 0.1), **tight_box(n),
            **{**composite, "composite_time_constant": 0.002}, composite_friction=True,
            composite_gain="information", composite_forgetting=2.0,
            composite_min_speed=rng.uniform(0.05, 0.5, n)),
    }


@pytest.mark.parametrize("name", ["desired", "desired+feedback", "dead_zone", "projection",
                                  "sigma", "e_mod", "composite", "composite_implicit",
                                  "composite_friction", "composite_friction_implicit",
                                  "composite_gate", "least_squares", "least_squares_box",
                                  "least_squares_leakage",
                                  "composite_applied", "least_squares_applied",
                                  "least_squares_everything", "everything",
                                  "everything_implicit", "information", "information_box",
                                  "information_scaled", "information_separated",
                                  "information_separated_scaled", "information_friction_kept",
                                  "information_leakage", "information_applied",
                                  "information_everything", "composite_first_order",
                                  "composite_friction_first_order",
                                  "information_first_order", "information_restart",
                                  "composite_second_order", "composite_friction_second_order",
                                  "information_second_order", "composite_event_gate",
                                  "information_event_gate", "composite_instrument",
                                  "composite_instrument_implicit",
                                  "composite_friction_instrument",
                                  "composite_friction_instrument_implicit",
                                  "least_squares_instrument", "information_instrument",
                                  "information_instrument_second_order", "composite_desired",
                                  "composite_friction_desired_implicit",
                                  "information_desired"])
@pytest.mark.parametrize("adaptation", ["paper", "robust"])
def test_modified_law_equals_numpy_reference(robot, rng, name, adaptation):
    """Twelve chained steps: tau, S and every estimate to 1e-10 of their magnitude."""
    n = robot.nv
    gains = random_gains(robot, rng, adaptation=adaptation)
    mods = variants(n, rng)[name]
    controller = controllers.adaptive(robot, **gains.factory_kwargs(), **mods.factory_kwargs())
    reference = ModifiedAdaptiveReference(robot, gains, mods, Estimates.zeros(n))
    for k in range(12):
        sample = random_sample(robot, rng, gains.v_sw, k, outside=k % 3 != 0)
        if k == 6:  # a payload change the program knows of (nothing unless restarted)
            controller.payload_changed()
            reference.payload_changed()
        old = reference.est
        expected = reference.step(*sample)
        tau, status = controller.step(0.01 * k, *sample)
        assert status == OK
        if mods.composite_input == "applied":  # an actuator limit at half the peak
            applied = np.clip(tau, -0.5 * np.abs(tau).max(), 0.5 * np.abs(tau).max())
            controller.observe_applied_torque(applied)
            reference.observe(applied)
        assert_close(tau, expected.tau, expected.scale, f"{name}: tau at step {k}")
        got = Estimates.of(controller).flat()
        scale = max(np.abs(expected.estimates_next.flat()).max(), np.abs(old.flat()).max(), 1e-12)
        assert_close(got, expected.estimates_next.flat(), scale, f"{name}: estimates at {k}")
        if mods.composite:
            W, eps = expected.parts["W"], expected.parts["eps"]
            assert_close(controller.composite_regressor, W, np.abs(W).max(), f"W at {k}")
            assert_close(controller.prediction_error, eps,
                         max(np.abs(eps).max(), 1e-12), f"eps at {k}")


def test_the_event_gate_holds_the_prediction_rows_off_for_its_memory_after_a_change(robot, rng):
    """composite_event_gate, against the same law without it and with a gate that never
    reopens (memory 100 T_f): all three the same until the change at step 6; over steps 6-8
    (GATE_MEMORY T_f = 0.027 s) the gated law is the never-reopening one, bit for bit, and not the
    ungated one; from step 9 its rows count again and it parts from the never-reopening law."""
    n = robot.nv
    gains = random_gains(robot, rng)
    base = dict(composite=True, composite_time_constant=0.03, composite_friction=True,
                composite_gain="information", composite_forgetting=0.7,
                composite_weight=rng.uniform(0.5, 2.0, n))
    gated, ungated, closed = (
        controllers.adaptive(robot, **gains.factory_kwargs(), **Modifications(
            **base, **extra).factory_kwargs())
        for extra in ({"composite_event_gate": True, "composite_gate_memory": GATE_MEMORY}, {},
                      {"composite_event_gate": True, "composite_gate_memory": 100.0}))
    for k in range(12):
        sample = random_sample(robot, rng, gains.v_sw, k)
        if k == 6:
            for law in (gated, ungated, closed):
                law.payload_changed()
        for law in (gated, ungated, closed):
            law.step(0.01 * k, *sample)
        x, x_ungated, x_closed = (law.estimates_vector() for law in (gated, ungated, closed))
        if k < 6:
            assert np.array_equal(x, x_ungated) and np.array_equal(x, x_closed)
        elif k < 9:
            assert np.array_equal(x, x_closed), f"step {k}"
            assert not np.allclose(x, x_ungated, rtol=1e-12, atol=0.0), f"step {k}"
        else:
            assert not np.allclose(x, x_closed, rtol=1e-12, atol=0.0), f"step {k}"


@pytest.mark.parametrize("gain", ["gradient", "least_squares", "information"])
def test_the_instrument_is_w_itself_while_the_arm_is_on_its_reference(robot, rng, gain):
    """composite_regression = "instrument" ((9.5e)): on (q, v) = (q_d, v_d) at every step, Z is
    W (the same signals through the same filter), so the law is the plain law to rounding;
    off the reference (the same steps with q = q_d + e) it is not."""
    n = robot.nv
    gains = random_gains(robot, rng)
    base = dict(regressor="desired", composite=True, composite_time_constant=0.03,
                composite_friction=True, composite_step="implicit", composite_gain=gain,
                composite_forgetting=0.7, composite_signal_hold="first_order",
                composite_weight=rng.uniform(0.5, 2.0, n))
    samples = [random_sample(robot, rng, gains.v_sw, k) for k in range(12)]
    runs = {}
    for on_reference in (True, False):
        for instrument in ("measured", "instrument"):
            law = controllers.adaptive(robot, **gains.factory_kwargs(), **Modifications(
                **base, composite_regression=instrument).factory_kwargs())
            for k, (q, v, q_d, v_d, a_d) in enumerate(samples):
                if on_reference:
                    q, v = q_d, v_d
                law.step(0.01 * k, q, v, q_d, v_d, a_d)
            runs[on_reference, instrument] = law.estimates_vector()
    scale = np.abs(runs[True, "measured"]).max()
    np.testing.assert_allclose(runs[True, "instrument"], runs[True, "measured"], rtol=0,
                               atol=1e-12 * scale, err_msg="on the reference")
    assert not np.allclose(runs[False, "instrument"], runs[False, "measured"], rtol=1e-6, atol=0)


def test_defaults_leave_the_paper_law_bit_for_bit(robot, rng):
    """Every modification at its default: the same bits as the law without the options."""
    gains = random_gains(robot, rng)
    plain = controllers.adaptive(robot, **gains.factory_kwargs())
    explicit = controllers.adaptive(robot, **gains.factory_kwargs(),
                                    **Modifications().factory_kwargs())
    for k in range(6):
        sample = random_sample(robot, rng, gains.v_sw, k)
        a, _ = plain.step(0.0, *sample)
        b, _ = explicit.step(0.0, *sample)
        assert np.array_equal(a, b)
    assert np.array_equal(plain.estimates_vector(), explicit.estimates_vector())


def test_leakage_pulls_toward_the_nominal_without_excitation(rng):
    """S = 0 (perfect tracking at rest): sigma-modification alone moves m^ and I^ toward
    (m_0, I_0) as x_{k+1} - x_0 = (1 - dt sigma gamma)(x_k - x_0); e-modification, scaled
    by |S| = 0, leaves them."""
    robot = apfc.robot.builtin.scara()
    n = robot.nv
    gains = random_gains(robot, rng)
    q = np.array([0.2, 0.5, 0.1, 0.3])
    zero = np.zeros(n)
    for leakage, expect_move in (("sigma", True), ("e", False)):
        c = controllers.adaptive(robot, **gains.factory_kwargs(), leakage=leakage, sigma_m=0.5,
                                 sigma_I=0.25, m_nominal=2.0, I_nominal=0.1)
        for _ in range(10):
            c.step(0.0, q, zero, q, zero, zero)
        m, I = c.estimates[0], c.estimates[1]
        if expect_move:
            assert m == pytest.approx(2.0 * (1 - (1 - gains.dt * 0.5 * gains.gamma_m) ** 10))
            assert I == pytest.approx(0.1 * (1 - (1 - gains.dt * 0.25 * gains.gamma_I) ** 10))
        else:
            assert m == 0.0 and I == 0.0


# ------------------------------------------------------------------- projection: the box


@pytest.mark.parametrize("gain_kind", ["gradient", "least_squares", "information"])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), width=st.floats(1e-4, 0.5),
       centre=st.floats(-0.5, 0.5), gain=st.floats(0.1, 1e3))
def test_projection_never_leaves_its_box(gain_kind, seed, width, centre, gain):
    """Also with the least-squares gain, whose projection in P^-1's metric moves the other
    estimates too (and ends with the clip)."""
    robot = apfc.robot.builtin.scara()
    rng = np.random.default_rng(seed)
    gains = random_gains(robot, rng)
    gains = gains.with_(gamma_m=gain, gamma_I=gain, Gamma_FS=gains.Gamma_FS * gain,
                        Gamma_FD=gains.Gamma_FD * gain)
    low, high = centre - width, centre + width
    box = dict(m_bounds=(max(low, 0.0), max(high, 0.0) + 1e-3), I_bounds=(0.0, width),
               theta_FS_bounds=(low, high), theta_FD_bounds=(0.0, width))
    least_squares = dict(composite=True, composite_time_constant=0.01, composite_friction=True,
                         composite_gain="least_squares", composite_forgetting=1.0)
    if gain_kind == "information":
        least_squares["composite_gain"] = "information"
    c = controllers.adaptive(robot, **gains.factory_kwargs(), **box,
                             **(least_squares if gain_kind != "gradient" else {}))
    for k in range(20):
        c.step(0.0, *random_sample(robot, rng, gains.v_sw, k))
        m, I, fs, fd = c.estimates
        assert box["m_bounds"][0] <= m <= box["m_bounds"][1]
        assert 0.0 <= I <= width
        assert np.all((low <= fs) & (fs <= high))
        assert np.all((0.0 <= fd) & (fd <= width))


# ------------------------------------------------------------------- Lyapunov, closed loop


def lyapunov_run(control_period, **modifications):
    """The frictionless paper SCARA with the exact arm model and no friction adaptation
    (docs/method.md §6: there V' = -S^T K_S S), the controller at every plant step."""
    adaptive = {**PAPER["controllers"]["adaptive"], "D_FM": 0.0, "Gamma_FS": 0.0,
                "Gamma_FD": 0.0, **modifications}
    document = copy.deepcopy(PAPER)
    document["friction"] = []
    document["timing"] = {"duration": 2.2, "control_period": control_period,
                          "plant_step": control_period}
    document["controllers"] = {**PAPER["controllers"], "adaptive": adaptive}
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    return scenario, simulate(scenario, "adaptive_paper")


def excess_rises(result, allowance):
    """The per-step rises of V beyond dt x the allowed V' (an array per step)."""
    dt = np.diff(result.t)
    return np.clip(np.diff(result.V) - dt * allowance[:-1], 0.0, None)


@pytest.mark.parametrize("name", ["projection", "sigma", "e_mod", "composite",
                                  "composite_implicit", "composite_friction",
                                  "least_squares", "least_squares_projection",
                                  "information", "information_projection",
                                  "information_scaled"])
def test_lyapunov_function_does_not_rise_beyond_the_discretisation(name):
    """No noise, no dead zone: V rises per step by at most the leakage's allowance
    (sigma/2 sum (x - x_0)^2 per group, times |S| for e-mod; 0 otherwise) plus the
    sampling error, which is O(dt^2): it shrinks about fourfold when dt halves."""
    mass, inertia = PAPER["payload"]["mass"], PAPER["payload"]["inertia"]
    sigma = dict(sigma_m=0.02, sigma_I=0.5, m_nominal=1.0, I_nominal=0.01)
    modifications = {
        # A box around the truth that excludes the start (0): the first step projects.
        "projection": dict(m_bounds=[2.0, 2.6], I_bounds=[0.02, 0.03]),
        "sigma": dict(leakage="sigma", **sigma),
        "e_mod": dict(leakage="e", **sigma),
        "composite": dict(composite=True, composite_time_constant=0.02,
                          composite_weight=[0.01, 0.06, 0.006, 1.0]),
        "composite_implicit": dict(composite=True, composite_time_constant=0.02,
                                   composite_weight=[0.01, 0.06, 0.006, 1.0],
                                   composite_step="implicit"),
        # theta^_FS adapts too (the truth is 0: no friction), and is in the composite rows.
        "composite_friction": dict(composite=True, composite_time_constant=0.02,
                                   composite_weight=[0.01, 0.06, 0.006, 1.0],
                                   composite_step="implicit", composite_friction=True,
                                   Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
        # V = 1/2 s^T H s + 1/2 x~^T P^-1 x~: forgetting toward P_0 keeps P <= P_0, V' <= 0.
        "least_squares": dict(composite=True, composite_time_constant=0.02,
                              composite_weight=[0.01, 0.06, 0.006, 1.0],
                              composite_friction=True, composite_gain="least_squares",
                              composite_forgetting=0.5,
                              Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
        # ... and the projection in P^-1's metric: the box excludes the start.
        "least_squares_projection": dict(composite=True, composite_time_constant=0.02,
                                         composite_weight=[0.01, 0.06, 0.006, 1.0],
                                         composite_friction=True, composite_gain="least_squares",
                                         composite_forgetting=0.5, m_bounds=[2.0, 2.6],
                                         I_bounds=[0.02, 0.03],
                                         Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
        # The information form: V = 1/2 x~^T Omega x~, Omega >= Omega_0 (so P <= P_0).
        "information": dict(composite=True, composite_time_constant=0.02,
                            composite_weight=[0.01, 0.06, 0.006, 1.0],
                            composite_friction=True, composite_gain="information",
                            composite_forgetting=0.5,
                            Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
        # ... forgetting at lambda_0 rho, rho = max_j Omega_jj P0_jj >= 1: still Omega >= Omega_0
        "information_scaled": dict(composite=True, composite_time_constant=0.02,
                                   composite_weight=[0.01, 0.06, 0.006, 1.0],
                                   composite_friction=True, composite_gain="information",
                                   composite_forgetting=0.5, composite_forgetting_scaled=True,
                                   Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
        "information_projection": dict(composite=True, composite_time_constant=0.02,
                                       composite_weight=[0.01, 0.06, 0.006, 1.0],
                                       composite_friction=True, composite_gain="information",
                                       composite_forgetting=0.5, m_bounds=[2.0, 2.6],
                                       I_bounds=[0.02, 0.03],
                                       Gamma_FS=PAPER["controllers"]["adaptive"]["Gamma_FS"]),
    }[name]
    worst = []
    for control_period in (1e-4, 5e-5):
        _, result = lyapunov_run(control_period, **modifications)
        V = result.V
        allowance = np.zeros_like(V)
        if name in ("sigma", "e_mod"):
            allowance[:] = 0.5 * (sigma["sigma_m"] * (mass - sigma["m_nominal"]) ** 2
                                  + sigma["sigma_I"] * (inertia - sigma["I_nominal"]) ** 2)
            if name == "e_mod":
                allowance *= np.linalg.norm(result.S, axis=1)
        rises = excess_rises(result, allowance)
        assert rises.sum() < 1e-3 * V[0], (name, rises.sum() / V[0])
        worst.append(rises.max() / V[0])
    assert worst[0] < 1e-4, worst
    assert worst[1] < worst[0] / 3 or worst[1] < 1e-12, worst


def test_projection_lowers_V_when_it_acts():
    """With the box excluding the start, the first step's projection takes m^ from 0 to the
    face 2.0: V drops by the projection's share, far more than any later rise."""
    _, boxed = lyapunov_run(1e-4, m_bounds=[2.0, 2.6], I_bounds=[0.02, 0.03])
    _, free = lyapunov_run(1e-4)
    assert boxed.V[1] < 0.5 * free.V[1]
    assert boxed.estimates[1:, 0].min() >= 2.0 and boxed.estimates[1:, 0].max() <= 2.6


# ------------------------------------------------------------------- the dead-zone rule


def test_dead_zone_rule_matches_a_monte_carlo_of_the_sensing():
    """The rule's std of the noise on S (k = 1) against the loop's own sensing
    (_core.Sensing: a sine quantized at 14 bits, backward-differenced and filtered at
    200 Hz), 100 k samples. Moving several counts per sample, the quantization error is
    white and the rule is exact to 2 %; at a fraction of a count per sample the error is
    correlated from sample to sample, and the measured std is up to 10 % above the rule
    (0.25 counts per sample at the peak: 1.10) or well below it (0.03 counts: 0.53), as
    docs/method.md §9 says."""
    dt, cutoff, res = 1e-3, 200.0, 2 * np.pi / 2**14
    Lambda = np.array([5.0, 25.0])
    k = np.arange(100_000)
    rules = controllers.dead_zone_width(res, Lambda, dt, cutoff, k=1.0)

    def sense(q, resolution):
        """(q_m, v_m) of the loop's sensing for the true positions q (one joint)."""
        settings = _core.SensingSettings()
        settings.encoder_resolution = np.array([resolution]) if resolution else np.zeros(0)
        settings.velocity = _core.VelocityEstimate.difference
        settings.velocity_filter = np.array([cutoff])
        sensing = _core.Sensing(settings, 1, dt)
        seen = np.array([np.concatenate(sensing.measure(np.array([x]), np.zeros(1))) for x in q])
        return seen[:, 0], seen[:, 1]

    # (amplitude, frequency, the band of measured / rule)
    for amplitude, frequency, band in ((1.0, 0.5, (0.98, 1.02)), (0.3, 0.05, (1.0, 1.15)),
                                       (0.1, 0.02, (0.3, 0.8))):
        q = amplitude * np.sin(2 * np.pi * frequency * k * dt) + 0.1234
        # The noise is what quantization adds to the same chain without it.
        (q_m, v_m), (q_x, v_x) = sense(q, res), sense(q, 0.0)
        for lam, rule in zip(Lambda, rules):
            noise = (v_m - v_x) + lam * (q_m - q_x)
            ratio = noise[1000:].std() / rule
            assert band[0] <= ratio <= band[1], (amplitude, lam, ratio)
    assert np.all(np.diff(controllers.dead_zone_width(res, [1, 10, 100], dt, cutoff)) > 0)


# ------------------------------------------------------------------- bad input


@pytest.mark.parametrize("options, field", [
    (dict(m_bounds=[1.0, 0.5]), "m_bounds"),
    (dict(I_bounds=[0.1, 0.0]), "I_bounds"),
    (dict(theta_FD_bounds=[0.5, 0.1]), "theta_FD_bounds"),
    (dict(theta_FS_bounds=[[0.0] * 4, [-1.0, 1.0, 1.0, 1.0]]), "theta_FS_bounds"),
    (dict(leakage="sigma", sigma_m=-0.1), "sigma_m"),
    (dict(leakage="e", sigma_FD=-1.0), "sigma_FD"),
    (dict(composite=True, composite_time_constant=0.0), "composite_time_constant"),
    (dict(composite=True, composite_time_constant=-0.1), "composite_time_constant"),
    (dict(dead_zone=-0.1), "dead_zone"),
    (dict(composite=True, composite_time_constant=0.05, composite_weight=[1.0, -1.0, 1.0, 1.0]),
     "composite_weight"),
    (dict(leakage="sideways"), "leakage"),
    (dict(regressor="guessed"), "regressor"),
    (dict(composite=True, composite_step="sideways"), "composite_step"),
    (dict(composite_friction=True), "composite_friction needs composite"),
    (dict(composite=True, composite_gain="least_squares"), "composite_friction"),
    (dict(composite=True, composite_gain="information"), "composite_friction"),
    (dict(composite=True, composite_friction=True, composite_gain="information",
          composite_forgetting=-0.1), "composite_forgetting"),
    (dict(composite=True, composite_gain="newton"), "composite_gain"),
    (dict(composite=True, composite_friction=True, composite_gain="least_squares",
          composite_forgetting_scaled=True), "composite_forgetting_scaled"),
    (dict(composite=True, composite_friction=True, composite_gain="least_squares",
          composite_forgetting=-0.1), "composite_forgetting"),
    # the friction blocks' own forgetting (9.5c): >= 0, finite, and the information form's
    (dict(composite=True, composite_friction=True, composite_gain="information",
          composite_friction_forgetting=-1e-3), "composite_friction_forgetting"),
    (dict(composite=True, composite_friction=True, composite_gain="information",
          composite_friction_forgetting=float("nan")), "composite_friction_forgetting"),
    (dict(composite=True, composite_friction=True, composite_gain="information",
          composite_friction_forgetting=float("inf")), "composite_friction_forgetting"),
    (dict(composite=True, composite_friction=True, composite_gain="least_squares",
          composite_friction_forgetting=1e-3), "composite_friction_forgetting needs"),
    (dict(composite=True, composite_friction_forgetting=1e-3), "composite_friction_forgetting needs"),
    # the payload's restart (9.5d): the information form's
    (dict(composite=True, composite_friction=True, composite_gain="least_squares",
          composite_payload_restart=True), "composite_payload_restart needs"),
    (dict(composite=True, composite_payload_restart=True), "composite_payload_restart needs"),
    (dict(composite=True, composite_min_speed=[0.1, -0.1, 0.1, 0.1]), "composite_min_speed"),
    (dict(composite=True, composite_min_speed=[0.1, 0.1]), "composite_min_speed"),
    (dict(composite=True, composite_input="measured"), "composite_input"),
    # the instrument (9.5e): composite adaptation's, and phi must be an instrument too
    (dict(composite_regression="instrument"), "composite_regression"),
    (dict(composite=True, composite_friction=True, composite_regression="instrument"),
     "composite_regression"),
    (dict(composite=True, composite_regression="reference"), "composite_regression"),
    (dict(composite=True, composite_friction=True, composite_regression="desired"),
     "composite_regression"),
])
def test_bad_modification_is_a_value_error_naming_the_field(rng, options, field):
    robot = apfc.robot.builtin.scara()
    gains = random_gains(robot, rng)
    with pytest.raises(ValueError, match=field):
        controllers.adaptive(robot, **gains.factory_kwargs(), **options)


def test_bad_modification_in_a_scenario_names_the_field():
    """The scenario's load builds the controllers: the core's check names the field."""
    document = copy.deepcopy(PAPER)
    document["controllers"]["adaptive"]["m_bounds"] = [3.0, 1.0]
    with pytest.raises(ValueError, match=r"controllers\.adaptive: m_bounds: min \(3\) must be"):
        Scenario.from_dict(document, source=PAPER_SCARA)
    document["controllers"]["adaptive"]["m_bounds"] = [0.0, "big"]
    with pytest.raises(ValueError, match="m_bounds"):
        Scenario.from_dict(document, source=PAPER_SCARA)
    document["controllers"]["adaptive"]["m_bounds"] = [0.0, 3.0]
    document["controllers"]["adaptive"]["composite_gain"] = "least_squares"
    with pytest.raises(ValueError, match="composite_friction"):
        Scenario.from_dict(document, source=PAPER_SCARA)


def test_the_loop_reports_the_applied_torque_to_the_composite_law():
    """composite_input = "applied": ClosedLoop hands the law the torque after [actuation]'s
    limits. Limits that never bind leave the run bit for bit that of "commanded"; limits that
    bind (40 % of the peak on every joint) change the estimates."""
    document = copy.deepcopy(PAPER)
    adaptive = {**PAPER["controllers"]["adaptive"], "composite": True,
                "composite_time_constant": 0.1, "composite_step": "implicit"}
    run = simulate(Scenario.from_dict(document, source=PAPER_SCARA), "adaptive_paper")
    peak = np.abs(run.tau).max(axis=0)
    runs = {}
    for limit in (10.0, 0.4):
        for source in ("commanded", "applied"):
            document["controllers"] = {**PAPER["controllers"],
                                       "adaptive": {**adaptive, "composite_input": source}}
            document["actuation"] = {"torque_limit": (limit * peak).tolist()}
            runs[limit, source] = simulate(Scenario.from_dict(document, source=PAPER_SCARA),
                                           "adaptive_paper")
    np.testing.assert_array_equal(runs[10.0, "applied"].estimates, runs[10.0, "commanded"].estimates)
    assert np.any(runs[0.4, "applied"].tau != runs[0.4, "applied"].tau_applied)
    assert np.abs(runs[0.4, "applied"].estimates - runs[0.4, "commanded"].estimates).max() > 1e-6


def test_the_default_law_is_the_scaled_information_form_and_takes_the_covariance_form():
    """The recommended variant (and so the default law "adaptive") keeps its least-squares
    gain as Omega = P^-1 with the scaled forgetting (docs/method.md §9.5, (9.5b)); a table
    that asks for the covariance form of the same gain gets it, without the scaled
    forgetting (a field of the information form), or with it named, a one-line error;
    the paper's law's gradient gain is still refused."""
    from apfc.controllers import variants

    plain = Scenario.from_toml(PAPER_SCARA)
    law = variants.default_modifications(plain)
    assert law["composite_gain"] == "information" and law["composite_forgetting_scaled"] is True
    document = copy.deepcopy(PAPER)
    document["controllers"]["adaptive"].update(composite=True, composite_friction=True,
                                               composite_step="implicit",
                                               composite_gain="least_squares")
    covariance = Scenario.from_dict(document, source=PAPER_SCARA)
    law = variants.default_modifications(covariance)
    assert law["composite_gain"] == "least_squares" and law["composite_forgetting_scaled"] is False
    covariance.build().controller("adaptive")  # the core takes it
    document["controllers"]["adaptive"]["composite_forgetting_scaled"] = True
    with pytest.raises(ValueError, match="composite_forgetting_scaled"):
        Scenario.from_dict(document, source=PAPER_SCARA).build().controller("adaptive")
    document["controllers"]["adaptive"]["composite_forgetting_scaled"] = False
    document["controllers"]["adaptive"]["composite_gain"] = "gradient"
    with pytest.raises(variants.DefaultLawFieldError, match="composite_gain"):
        variants.default_modifications(Scenario.from_dict(document, source=PAPER_SCARA))


@pytest.mark.parametrize("field, value", [("composite_friction_forgetting", 2e-3),
                                          ("composite_payload_restart", True),
                                          ("composite_regression", "instrument")])
def test_a_table_may_set_an_information_field_for_the_default_law(capsys, tmp_path, field,
                                                                   value):
    """composite_friction_forgetting (docs/method.md (9.5c)), composite_payload_restart
    ((9.5d)) and composite_regression ((9.5e)) are tunable fields of the default law: a
    table that keeps the paper's gradient gain (or, for the last, composite = false) and
    sets one loads, the default law takes it, and running the paper's law on it is
    the one-line PaperLawFieldError naming the field, at the CLI too; with the covariance
    form asked for, loading is the core's one-line error."""
    import tomli_w

    from apfc.cli import main
    from apfc.controllers import variants

    document = copy.deepcopy(PAPER)
    document["controllers"]["adaptive"][field] = value
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    assert variants.default_modifications(scenario)[field] == value
    scenario.build().controller("adaptive")
    with pytest.raises(variants.PaperLawFieldError, match=field):
        scenario.build().controller("adaptive_paper")
    with pytest.raises(variants.PaperLawFieldError):
        scenario.build().controller("adaptive_robust")
    path = tmp_path / "separated.toml"
    path.write_text(tomli_w.dumps(document))
    assert main(["simulate", str(path), "--controller", "adaptive_paper"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err
    document["controllers"]["adaptive"].update(composite=True, composite_friction=True,
                                               composite_step="implicit",
                                               composite_gain="least_squares")
    with pytest.raises(ValueError, match=f"{field}.* needs"):
        Scenario.from_dict(document, source=PAPER_SCARA)


def test_the_two_forms_of_the_least_squares_gain_run_the_same_loop_without_forgetting():
    """lambda_0 = 0: the covariance and the information form are the same recursive least
    squares (the matrix inversion lemma, docs/method.md §9.5). The recommended variant's
    closed loop on the paper's SCARA (2.2 s, box and projection included) with each: the
    estimates agree to 1e-11 of their size over the whole run (6e-15 measured)."""
    from apfc.controllers import variants

    scenario = Scenario.from_toml(PAPER_SCARA)
    runs = {}
    for form in ("least_squares", "information"):
        document = variants.scenario_with(scenario, "recommended", "ideal").model_dump(
            exclude={"source"})
        document["controllers"]["adaptive"].update(composite_gain=form, composite_forgetting=0.0,
                                                   composite_forgetting_scaled=False)
        runs[form] = simulate(Scenario.from_dict(document, source=PAPER_SCARA), "adaptive_paper")
    covariance, information = runs["least_squares"].estimates, runs["information"].estimates
    assert np.abs(information - covariance).max() <= 1e-11 * np.abs(covariance).max()
    assert np.abs(runs["least_squares"].q - runs["information"].q).max() <= 1e-12
