"""The sensing stage (cpp/src/sim/sensing.cpp, docs/method.md §9): quantization, noise,
velocity estimate, low-pass filter, and its input checks. Expectations are independent:
arithmetic on the counts, sample statistics, scipy's bilinear transform."""

import math
import tomllib

import numpy as np
import pytest
from scipy import signal

from apfc import _core
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA

DT = 1e-3


def settings(**fields) -> _core.SensingSettings:
    s = _core.SensingSettings()
    for name, value in fields.items():
        setattr(s, name, value)
    return s


def measure_all(sensing, q, v):
    """Measures each row of q, v in turn; returns the measured (q, v) rows."""
    out_q, out_v = [], []
    for qk, vk in zip(q, v):
        mq, mv = sensing.measure(qk, vk)
        out_q.append(np.array(mq))
        out_v.append(np.array(mv))
    return np.array(out_q), np.array(out_v)


def test_quantization_error_is_at_most_half_a_count_and_q_is_whole_counts():
    rng = np.random.default_rng(1)
    resolution = np.array([2 * math.pi / 2**14, 2 * math.pi / 2**17 / 50, 20e-6, 1e-3])
    sensing = _core.Sensing(settings(encoder_resolution=resolution), 4, DT)
    q = rng.uniform(-3.0, 3.0, size=(5000, 4))
    measured, _ = measure_all(sensing, q, np.zeros_like(q))
    error = np.abs(measured - q)
    assert np.all(error <= 0.5 * resolution * (1 + 1e-9) + 1e-15)
    # both signs of error occur and the error uses the whole half-count
    assert np.all(error.max(axis=0) > 0.45 * resolution)
    counts = measured / resolution
    assert np.allclose(counts, np.round(counts), atol=1e-6)


def test_noise_sample_std_is_within_5_percent_and_the_seed_reproduces_it():
    sigma = np.array([1e-4, 1e-3, 1e-5])

    def make(seed):
        return _core.Sensing(settings(position_noise=sigma, seed=seed), 3, DT)

    q = np.tile([0.3, -1.0, 0.05], (20000, 1))
    measured, _ = measure_all(make(7), q, np.zeros_like(q))
    noise = measured - q
    assert np.all(np.abs(noise.std(axis=0) / sigma - 1) < 0.05)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * sigma / math.sqrt(len(q)))
    # uncorrelated between joints and in time
    assert abs(np.corrcoef(noise[:, 0], noise[:, 1])[0, 1]) < 0.03
    assert abs(np.corrcoef(noise[1:, 0], noise[:-1, 0])[0, 1]) < 0.03
    again, _ = measure_all(make(7), q, np.zeros_like(q))
    other, _ = measure_all(make(8), q, np.zeros_like(q))
    assert np.array_equal(again, measured)
    assert not np.array_equal(other, measured)


def test_reset_restarts_the_noise_sequence():
    sensing = _core.Sensing(settings(position_noise=np.array([1e-3])), 1, DT)
    first = [float(sensing.measure(np.zeros(1), np.zeros(1))[0][0]) for _ in range(5)]
    sensing.reset()
    second = [float(sensing.measure(np.zeros(1), np.zeros(1))[0][0]) for _ in range(5)]
    assert first == second


def test_difference_velocity_is_the_backward_difference_of_the_measured_q():
    rng = np.random.default_rng(2)
    resolution = np.array([1e-3, 2e-4])
    sensing = _core.Sensing(settings(encoder_resolution=resolution,
                                     velocity=_core.VelocityEstimate.difference), 2, DT)
    q = np.cumsum(rng.normal(0, 2e-3, size=(300, 2)), axis=0)
    measured_q, measured_v = measure_all(sensing, q, np.full_like(q, 99.0))
    assert np.all(measured_v[0] == 0.0)  # the first sample: at rest
    np.testing.assert_allclose(measured_v[1:], np.diff(measured_q, axis=0) / DT, rtol=1e-12,
                               atol=1e-9)


def test_filter_is_scipys_prewarped_bilinear_first_order_low_pass():
    cutoff = np.array([200.0, 50.0])
    sensing = _core.Sensing(settings(velocity_filter=cutoff), 2, DT)
    rng = np.random.default_rng(3)
    v = rng.normal(size=(400, 2))
    _, filtered = measure_all(sensing, np.zeros_like(v), v)
    fs = 1 / DT
    for j, fc in enumerate(cutoff):
        wa = 2 * fs * math.tan(math.pi * fc / fs)  # prewarped analog cutoff
        b, a = signal.bilinear([wa], [1.0, wa], fs)
        # primed at its input: the state of a constant input v[0] held since t = -inf
        zi = signal.lfilter_zi(b, a) * v[0, j]
        expected, _ = signal.lfilter(b, a, v[:, j], zi=zi)
        np.testing.assert_allclose(filtered[:, j], expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("velocity, cutoff", [("difference", 200.0), ("difference", 0.0),
                                               ("exact", 200.0), ("exact", 0.0)])
def test_the_lag_compensation_adds_back_the_estimates_own_lag(velocity, cutoff):
    """velocity_lag_compensation (docs/method.md §9.2): under a constant acceleration a the
    estimate is a ramp late by its DC group delay, half a period for the backward
    difference and 1/2 + p/(1 - p) periods for the filter of pole p. Measured here from the
    uncompensated estimate in steady state, v(t) = a (t - lag), it equals Sensing.lag; with
    the compensation and a_ref = a, the estimate is the true velocity a t to rounding;
    without the flag a_ref changes nothing, bit for bit."""
    a, steps = np.array([2.0, -0.5]), 400
    t = DT * np.arange(steps)
    q, v = 0.5 * a * t[:, None] ** 2, a * t[:, None]
    fields = dict(velocity=getattr(_core.VelocityEstimate, velocity),
                  velocity_filter=np.full(2, cutoff))
    plain = _core.Sensing(settings(**fields), 2, DT)
    _, late = measure_all(plain, q, v)
    measured_lag = t[-1] - late[-1] / a
    pole = plain.filter_coefficients(0)[0] if cutoff > 0 else 0.0
    expected = DT * ((0.5 if velocity == "difference" else 0.0)
                     + (0.5 + pole / (1 - pole) if cutoff > 0 else 0.0))
    np.testing.assert_allclose(measured_lag, expected, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(plain.lag, expected, rtol=1e-12, atol=1e-18)
    compensated = _core.Sensing(settings(**fields, velocity_lag_compensation=True), 2, DT)
    out = np.array([compensated.measure(qk, vk, a)[1] for qk, vk in zip(q, v)])
    np.testing.assert_allclose(out[-1], v[-1], rtol=1e-9)
    unflagged = _core.Sensing(settings(**fields), 2, DT)
    same = np.array([unflagged.measure(qk, vk, a)[1] for qk, vk in zip(q, v)])
    np.testing.assert_array_equal(same, late)


@pytest.mark.parametrize("velocity, cutoff", [("difference", 50.0), ("difference", 0.0),
                                               ("exact", 50.0)])
def test_the_second_order_compensation_takes_out_the_jerk_term(velocity, cutoff):
    """velocity_lag_order = 2 (docs/method.md §9.2): under a constant jerk j (q = j t^3/6)
    the first-order compensation's steady error is the estimate's second-order term,
    measured here as v^ + lag a - v, and it equals Sensing.lag2 times j; the second order,
    with the jerk from a_ref's backward difference, leaves the true velocity to rounding."""
    j, steps = np.array([30.0, -4.0]), 3000
    t = DT * np.arange(steps)
    q, v, a = j * t[:, None] ** 3 / 6, j * t[:, None] ** 2 / 2, j * t[:, None]
    fields = dict(velocity=getattr(_core.VelocityEstimate, velocity),
                  velocity_filter=np.full(2, cutoff), velocity_lag_compensation=True)
    runs = {}
    for order in (1, 2):
        sensing = _core.Sensing(settings(**fields, velocity_lag_order=order), 2, DT)
        runs[order] = np.array([sensing.measure(qk, vk, ak)[1] for qk, vk, ak in zip(q, v, a)])
    # the difference of q ~ 1e2 rounds at ~1e-11 rad/s
    np.testing.assert_allclose(runs[1][-1] - v[-1], np.asarray(sensing.lag2) * j, rtol=1e-6,
                               atol=1e-10)
    assert np.all(np.asarray(sensing.lag2) > 0)
    np.testing.assert_allclose(runs[2][-1], v[-1], rtol=1e-9)


def test_the_lag_compensation_is_a_field_of_the_sensing_table():
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["sensing"] = {"encoder_resolution": 1e-5, "velocity": "difference",
                           "velocity_filter": 200.0, "velocity_lag_compensation": True}
    experiment = Scenario.from_dict(document, source=PAPER_SCARA).build()
    assert experiment.sensing.velocity_lag_compensation is True
    document["sensing"]["velocity_lag_compensation"] = "yes"
    with pytest.raises(ValueError, match="velocity_lag_compensation"):
        Scenario.from_dict(document, source=PAPER_SCARA)


@pytest.mark.parametrize("cutoff", [20.0, 200.0, 400.0])
def test_filter_gain_at_the_cutoff_is_minus_3_dB_within_5_percent(cutoff):
    sensing = _core.Sensing(settings(velocity_filter=np.array([cutoff])), 1, DT)
    t = np.arange(20000) * DT
    v = np.sin(2 * np.pi * cutoff * t)[:, None]
    _, filtered = measure_all(sensing, np.zeros_like(v), v)
    tail = slice(len(t) // 2, None)  # steady state
    basis = np.column_stack([np.sin(2 * np.pi * cutoff * t[tail]), np.cos(2 * np.pi * cutoff * t[tail])])
    coefficients, *_ = np.linalg.lstsq(basis, filtered[tail, 0], rcond=None)
    gain = np.hypot(*coefficients)
    assert abs(gain / 10 ** (-3 / 20) - 1) < 0.05
    assert 20 * math.log10(gain) == pytest.approx(-3.0, abs=0.15)


def test_ideal_settings_pass_the_state_through_unchanged():
    sensing = _core.Sensing(_core.SensingSettings(), 3, DT)
    assert _core.SensingSettings().ideal
    q, v = np.array([0.1, -0.2, 1e-17]), np.array([3.0, -4.0, 5e-300])
    mq, mv = sensing.measure(q, v)
    assert np.array_equal(mq, q) and np.array_equal(mv, v)


@pytest.mark.parametrize("field, value, match", [
    ("encoder_resolution", np.array([-1e-3, 1e-3]), r"sensing\.encoder_resolution\[0\].*>= 0"),
    ("position_noise", np.array([0.0, np.nan]), r"sensing\.position_noise\[1\]"),
    ("velocity_filter", np.array([500.0, 10.0]), r"sensing\.velocity_filter\[0\].*Nyquist"),
    ("velocity_filter", np.array([10.0, 900.0]), r"sensing\.velocity_filter\[1\].*Nyquist"),
    ("encoder_resolution", np.array([1e-3, 1e-3, 1e-3]), r"sensing\.encoder_resolution.*one per joint"),
    ("delay", -1, r"sensing\.delay"),
    ("velocity_lag_order", 3, r"sensing\.velocity_lag_order must be 1 or 2, got 3"),
])
def test_bad_sensing_settings_raise_a_value_error_naming_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        _core.Sensing(settings(**{field: value}), 2, DT)


def paper_document():
    return tomllib.loads(PAPER_SCARA.read_text())


@pytest.mark.parametrize("table, match", [
    ({"encoder_resolution": -1e-4}, r"sensing.*encoder_resolution\[0\].*>= 0"),
    ({"encoder_resolution": [1e-4, 1e-4, -1e-6, 1e-4]}, r"sensing.*encoder_resolution\[2\]"),
    ({"velocity_filter": 500.0}, r"sensing.*velocity_filter\[0\].*Nyquist"),
    ({"velocity_filter": [100.0, 100.0]}, r"sensing\.velocity_filter.*4 numbers"),
    ({"velocity": "kalman"}, r"sensing\.velocity"),
    ({"delay": 1.5}, r"sensing\.delay"),
    ({"delay": -2}, r"sensing.*delay"),
    ({"seed": -1}, r"sensing\.seed"),
    ({"velocity_lag_order": 3}, r"sensing\.velocity_lag_order"),
    ({"resolution": 1e-4}, r"sensing\.resolution.*Extra inputs"),
    ({"position_noise": "1e-4"}, r"sensing\.position_noise"),
])
def test_a_bad_sensing_table_is_a_value_error_naming_the_field(table, match):
    document = paper_document()
    document["sensing"] = table
    with pytest.raises(ValueError, match=match):
        Scenario.from_dict(document)


def test_the_scenario_table_reaches_the_core_settings():
    document = paper_document()
    document["sensing"] = {"encoder_resolution": [1e-4, 2e-4, 1e-6, 3e-4], "position_noise": 1e-5,
                           "seed": 11, "velocity": "difference", "velocity_filter": 150.0,
                           "delay": 2}
    s = Scenario.from_dict(document).build().sensing
    assert list(s.encoder_resolution) == [1e-4, 2e-4, 1e-6, 3e-4]
    assert list(s.position_noise) == [1e-5] * 4 and list(s.velocity_filter) == [150.0] * 4
    assert (s.seed, s.velocity, s.delay) == (11, _core.VelocityEstimate.difference, 2)
    assert not s.ideal


def test_the_presets_give_the_counts_of_their_encoders_per_joint_kind():
    from apfc.scenario.shipped import SENSING_PRESETS, with_sensing

    coarse = with_sensing(PAPER_SCARA, "coarse")
    assert coarse.name == "paper_scara_coarse"
    s = coarse.build().sensing
    # joints 1, 2, 4 revolute: 14-bit on the link; joint 3 prismatic: 20 um
    np.testing.assert_array_equal(s.encoder_resolution,
                                  [2 * math.pi / 2**14, 2 * math.pi / 2**14, 20e-6, 2 * math.pi / 2**14])
    good = with_sensing(PAPER_SCARA, "good").build().sensing
    assert good.encoder_resolution[0] == pytest.approx(2 * math.pi / (2**17 * 50))
    for settings_ in (s, good):
        assert settings_.velocity == _core.VelocityEstimate.difference
        assert list(settings_.velocity_filter) == [200.0] * 4
    assert with_sensing(PAPER_SCARA, None).sensing is None
    with pytest.raises(ValueError, match="unknown sensing preset 'fine'"):
        with_sensing(PAPER_SCARA, "fine")
    assert set(SENSING_PRESETS) == {"good", "coarse", "good_delay1", "coarse_delay1",
                                    "coarse_delay2", "good_compensated", "coarse_compensated"}
    delayed = with_sensing(PAPER_SCARA, "coarse_delay1").build().sensing
    assert delayed.delay == 1 and s.delay == 0
    np.testing.assert_array_equal(delayed.encoder_resolution, s.encoder_resolution)
    assert with_sensing(PAPER_SCARA, "coarse_delay2").build().sensing.delay == 2


def test_the_compensated_presets_are_their_encoders_with_the_lag_compensated():
    """good_compensated: good with the velocity's lag compensated to second order;
    coarse_compensated: coarse with it and a 50 Hz filter. Nothing else differs (resolution,
    velocity, delay)."""
    from apfc.scenario.shipped import with_sensing

    for base, cutoff in (("good", 200.0), ("coarse", 50.0)):
        plain = with_sensing(PAPER_SCARA, base).build().sensing
        compensated = with_sensing(PAPER_SCARA, f"{base}_compensated").build().sensing
        assert compensated.velocity_lag_compensation and not plain.velocity_lag_compensation
        assert (compensated.velocity_lag_order, plain.velocity_lag_order) == (2, 1)
        assert list(compensated.velocity_filter) == [cutoff] * 4
        np.testing.assert_array_equal(compensated.encoder_resolution, plain.encoder_resolution)
        assert (compensated.velocity, compensated.delay) == (plain.velocity, plain.delay)


def test_simulate_takes_the_experiment_or_the_scenario_alike():
    from apfc.simulation import simulate

    scenario = Scenario.from_toml(PAPER_SCARA)
    experiment = scenario.build()
    assert scenario.build() is experiment  # built once
    a, b = simulate(experiment, "pid"), simulate(scenario, "pid")
    assert a.metrics["E_A"] == b.metrics["E_A"]
    with pytest.raises(ValueError, match="needs an Experiment or a Scenario"):
        simulate("paper_scara.toml", "pid")


def test_both_plants_agree_with_sensing_actuation_events_and_armature():
    # The same C++ loop drives either plant: with coarse sensing, a delay, torque limits,
    # a payload event and the SCARA's class rotor inertia, the MuJoCo plant's run tracks
    # the Pinocchio plant's: they differ only in the rigid-body algorithms' round-off
    # (measured: E_A to 3e-11 relative, q to 5e-13 rad).
    from apfc.simulation import simulate

    document = paper_document()
    assert "armature" not in document["robot"]  # the built-in class values
    document["sensing"] = {"encoder_resolution": 2 * math.pi / 2**14, "velocity": "difference",
                           "velocity_filter": 200.0, "delay": 1, "seed": 3}
    document["actuation"] = {"torque_limit": 200.0, "torque_rate_limit": 1e5}
    document["payload_events"] = [{"t": 1.1, "mass": 0.0, "inertia": 0.0}]
    experiment = Scenario.from_dict(document).build()
    for controller in ("pid", "model_based"):
        pin = simulate(experiment, controller, plant="pinocchio")
        mj = simulate(experiment, controller, plant="mujoco")
        assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=1e-8)
        assert np.max(np.abs(mj.q - pin.q)) < 1e-9


def test_the_scenarios_velocity_lag_is_the_estimates_group_delay():
    """apfc.simulation.velocity_lag: the good preset (backward difference through 200 Hz at
    1 ms) lags by half a period plus the Tustin filter's 1/2 + p/(1 - p), p = (1 - K)/(1 + K),
    K = tan(pi f_c dt), on every joint; without a [sensing] table, by nothing."""
    from apfc.scenario.shipped import with_sensing
    from apfc.simulation import velocity_lag

    K = math.tan(math.pi * 200.0 * DT)
    pole = (1 - K) / (1 + K)
    np.testing.assert_allclose(velocity_lag(with_sensing(PAPER_SCARA, "good")),
                               DT * (1.0 + pole / (1 - pole)), rtol=1e-12)
    assert np.all(velocity_lag(Scenario.from_toml(PAPER_SCARA)) == 0.0)
