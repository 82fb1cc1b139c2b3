"""composite_signal_hold (docs/method.md (9.3a)): how the composite filter sees the measured
signals between two samples. Held at each sample ("zero_order"), F[p] runs half a period early
and the inertial rows come out scaled by ~(1 - dt/(2 T_f)): a payload bias of order dt.
Linear between the samples ("first_order"), the filter's step is exact for a ramp."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from apfc.controllers import registry
from apfc.errors import ScenarioError
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import build_plant, closed_loop
from apfc.studies import soak

from controller_reference import first_order_hold_step


@pytest.mark.parametrize("dt_over_T", [1e-3, 0.01, 0.3, 2.0])
def test_first_order_hold_step_is_the_filter_s_exact_response_to_a_piecewise_linear_input(
        dt_over_T):
    # scipy's lsim interpolates its input linearly between the samples: the continuous
    # filter 1/(T s + 1) driven by that input, against the reference's step (9.3a).
    T, rng = 0.1, np.random.default_rng(7)
    dt = dt_over_T * T
    u = np.cumsum(rng.normal(size=60))
    filter_ = signal.StateSpace([[-1.0 / T]], [[1.0 / T]], [[1.0]], [[0.0]])  # y = x
    _, expected, _ = signal.lsim(filter_, u, dt * np.arange(u.size), X0=[u[0]])
    y = [u[0]]
    for k in range(1, u.size):
        y.append(first_order_hold_step(y[-1], u[k], u[k - 1], dt, T))
    np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-9 * np.abs(u).max())


def _payload_estimate(hold: str, control_period: float, minutes: float = 2.0) -> float:
    """m^ / m - 1 at the end of a soak run of the recommended law: ideal sensing, the payload
    constant, no torque limits, on the paper's SCARA."""
    scara = Scenario.from_toml(PAPER_SCARA)
    n = scara.build().robot.nv
    base = soak.soak_scenario(scara, "recommended", "ideal", minutes / 60.0,
                              np.full(n, np.inf), payload_events=False)
    document = base.model_dump(exclude_none=True)
    document["timing"].update(control_period=control_period, plant_step=control_period)
    document["controllers"]["adaptive"]["composite_signal_hold"] = hold
    experiment = Scenario.from_dict(document).build()
    law = experiment.controller(registry.PAPER)
    log = closed_loop(experiment, law, build_plant(experiment),
                      log_every=int(round(1.0 / control_period)))
    return float(np.asarray(log["estimates"])[-1, 0] / scara.payload.mass - 1.0)


def test_zero_order_hold_biases_the_payload_by_order_dt_and_first_order_removes_it():
    # Measured 2026-12-18 (5-min runs): the held signals give m^ +1.24 % at 1 ms, +0.67 %
    # at 0.5 ms, +0.39 % at 0.25 ms (first order in dt, as (9.3a)'s derivation says); linear
    # between the samples, +0.28 % at 1 ms, which changes little with dt (what is left is not
    # the filter's: the friction model's floor and the tracking term).
    held_1ms, held_half = _payload_estimate("zero_order", 1e-3), _payload_estimate("zero_order", 5e-4)
    linear_1ms = _payload_estimate("first_order", 1e-3)
    assert held_1ms > 0 and 0.4 < held_half / held_1ms < 0.75  # halves with dt
    assert abs(linear_1ms) < 0.5 * abs(held_1ms)


def test_an_unknown_hold_is_a_one_line_error_naming_the_field(tmp_path):
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude_none=True)
    document["controllers"]["adaptive"]["composite_signal_hold"] = "cubic"
    with pytest.raises(ScenarioError) as error:
        Scenario.from_dict(document)
    message = str(error.value)
    assert "composite_signal_hold" in message and "\n" not in message


def test_the_second_order_filter_s_derivative_is_the_continuous_filter_s_response():
    # (9.3b): with F = F1 F1, F[d/dt p] = (F1[p] - F[p]) / T_f. Each stage stepped as the
    # law steps it (linear between samples), against scipy's lsim of s / (T s + 1)^2 on the
    # same piecewise-linear p from rest; the second stage's input F1[p] is not linear between
    # samples, so the match is to O((dt/T)^2), not to rounding.
    T, dt = 0.05, 1e-3
    t = dt * np.arange(2000)
    p = np.sin(2 * np.pi * 2.0 * t) + 0.3 * np.sin(2 * np.pi * 7.0 * t)
    first, second = np.zeros_like(p), np.zeros_like(p)
    for k in range(1, p.size):
        first[k] = first_order_hold_step(first[k - 1], p[k], p[k - 1], dt, T)
        second[k] = first_order_hold_step(second[k - 1], first[k], first[k - 1], dt, T)
    derivative = (first - second) / T
    _, expected, _ = signal.lsim(signal.TransferFunction([1.0, 0.0], [T * T, 2 * T, 1.0]), p, t)
    scale = np.abs(expected).max()
    np.testing.assert_allclose(derivative, expected, atol=2 * (dt / T) ** 2 * scale)
    assert np.abs(derivative - expected).max() > 1e-3 * (dt / T) ** 2 * scale  # not exact


def _coarse_payload_bias(robot: str, composite_filter: str, sensing: str) -> tuple:
    """(m^/m - 1, I^/I - 1) after two minutes of the recommended law on a shipped arm, its
    payload constant, no torque limits, the composite signals linear between samples."""
    from apfc.scenario.shipped import SCENARIOS

    arm = Scenario.from_toml(SCENARIOS[robot])
    n = arm.build().robot.nv
    base = soak.soak_scenario(arm, "recommended", sensing, 2.0 / 60.0, np.full(n, np.inf),
                              payload_events=False)
    document = base.model_dump(exclude_none=True)
    document["controllers"]["adaptive"].update(composite_signal_hold="first_order",
                                               composite_filter=composite_filter)
    experiment = Scenario.from_dict(document).build()
    log = closed_loop(experiment, experiment.controller(registry.PAPER), build_plant(experiment),
                      log_every=1000)
    m, inertia = np.asarray(log["estimates"])[-1, :2]
    return m / arm.payload.mass - 1.0, inertia / arm.payload.inertia - 1.0


def test_the_second_order_filter_keeps_the_coarse_velocity_s_noise_out_of_the_payload():
    # Under coarse sensing (14-bit link encoders differenced at 1 kHz) the first-order
    # filter's (p - F[p]) / T_f passes the velocity's noise into W and y at 1/T_f: errors in
    # the variables, which bias the payload. Measured 2026-12-18 (stop 38, the preset's lag
    # compensated to second order) on the SCARA over these two minutes: m^ -5.1 % under
    # coarse_compensated against +0.9 % under ideal sensing. The second-order filter's
    # (F1[p] - F[p]) / T_f rolls the noise off: m^ +1.5 %, 0.7 points from its ideal run's
    # +0.7 % against the first order's 5.9. (On the Panda over the same two minutes the
    # noise's share is small: I^ -3.9 % and -2.9 % under coarse sensing, against -2.4 % and
    # -3.0 % under ideal sensing; docs/drift.md has the warm-up hour.)
    first = [_coarse_payload_bias("scara", "first_order", s)[0]
             for s in ("ideal", "coarse_compensated")]
    second = [_coarse_payload_bias("scara", "second_order", s)[0]
              for s in ("ideal", "coarse_compensated")]
    assert abs(second[1] - second[0]) < 0.5 * abs(first[1] - first[0])
