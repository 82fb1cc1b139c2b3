"""Friction that drifts (docs/method.md §12): the joint thermal model, the parameters'
temperature functions, step events and wear, in the plants' shared friction step
(_core.JointFrictionCore, the plants' JointFriction) and through the scenario tables.

Expectations are independent: the closed-form solution of the thermal ODE under constant
power, numpy's evaluation of (12.2)-(12.3) and of the LuGre torque (3), the run without
drift (bit for bit), and the Pinocchio plant for the MuJoCo plant."""

import copy
import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apfc import _core
from apfc.scenario import Scenario, friction_drift
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

JOINTS = ["joint1", "joint2", "joint3", "joint4"]
PARAMETERS = ("Fc", "Fs", "Fv", "vs")


def lugre(Fc=1.0, Fs=1.5, vs=0.01, Fv=0.5, sigma0=1e4, sigma1=100.0):
    side = _core.DirectionalFriction()
    side.Fc, side.Fs, side.vs, side.Fv = Fc, Fs, vs, Fv
    negative = _core.DirectionalFriction()
    negative.Fc, negative.Fs, negative.vs, negative.Fv = 0.9 * Fc, 1.4 * Fs, 2 * vs, 0.8 * Fv
    return _core.LuGreCore(sigma0, sigma1, side, negative)


def thermal(time_constant=1.0, resistance=2.0, ambient=20.0, initial=20.0, copper_loss=0.0,
            reference=20.0, beta=(0.0112, 0.0112, 0.0347, 0.0)):
    j = _core.JointThermal()
    j.time_constant, j.resistance, j.ambient, j.initial = time_constant, resistance, ambient, initial
    j.copper_loss, j.reference = copper_loss, reference
    j.beta = _core.FrictionScales(*beta)
    return j


def numpy_torque(model, z, v):
    """(3): tau_F = sigma0 z + sigma1 z' + Fv v, z' = v - sigma0 |v| z / g(v)."""
    side = model.positive if v >= 0 else model.negative
    g = side.Fc + (side.Fs - side.Fc) * math.exp(-abs(v) / side.vs)
    dz = v - model.sigma0 * abs(v) * z / g
    return model.sigma0 * z + model.sigma1 * dz + side.Fv * v


def numpy_scales(drift, T, t):
    """(12.4) without events, joints x (Fc, Fs, Fv, vs): exp(-beta (T - T_ref)) (1 + w t / 3600)."""
    beta = np.array([[j.beta.Fc, j.beta.Fs, j.beta.Fv, j.beta.vs] for j in drift.thermal])
    wear = np.array([[w.Fc, w.Fs, w.Fv, w.vs] for w in drift.wear])
    reference = np.array([j.reference for j in drift.thermal])
    return np.exp(-beta * (np.asarray(T) - reference)[:, None]) * (1 + wear * t / 3600.0)


# ------------------------------------------------------------- the thermal ODE (12.1)


@pytest.mark.parametrize("copper_loss, v0", [(0.3, 0.0), (0.0, 0.7), (0.2, -0.4)])
def test_thermal_ode_under_constant_power_is_its_closed_form(copper_loss, v0):
    """P = |tau_F v| + k_cu tau^2 held constant (tau_F is the reset's, v and tau fixed):
    T(t) = T_inf + (T0 - T_inf) exp(-t / tau_th), T_inf = T_amb + R_th P, rtol 1e-9 at
    every substep over 5 time constants."""
    h, tau_th, R, T0, T_amb = 1e-3, 0.5, 3.0, 35.0, 20.0
    friction = _core.JointFrictionCore([lugre()], 1, h)
    drift = _core.FrictionDrift()
    drift.thermal = [thermal(tau_th, R, T_amb, T0, copper_loss)]
    friction.set_drift(drift)
    friction.reset(np.array([1e-5]), np.array([v0]))
    tau = np.array([4.0])
    power = abs(friction.torque[0] * v0) + copper_loss * tau[0] ** 2
    assert power > 0
    T_inf = T_amb + R * power
    steps = int(5 * tau_th / h)
    temperatures = np.empty(steps)
    for k in range(steps):
        friction.end_substep(tau, np.array([v0]))
        temperatures[k] = friction.temperature[0]
    t = h * np.arange(1, steps + 1)
    np.testing.assert_allclose(temperatures, T_inf + (T0 - T_inf) * np.exp(-t / tau_th),
                               rtol=1e-9, atol=0)
    assert friction.time == pytest.approx(steps * h, rel=1e-15)


def test_parameters_follow_their_temperature_functions():
    """(12.2)-(12.3) against numpy, joint by joint and direction by direction: the scale is
    exp(-beta (T - T_ref)) e (1 + w t / 3600), and each parameter the nominal one times it
    (the same product, so exactly equal)."""
    h = 1e-3
    models = [lugre(), lugre(Fc=2.0, Fs=2.5, Fv=0.1)]
    friction = _core.JointFrictionCore(models, 2, h)
    drift = _core.FrictionDrift()
    drift.thermal = [thermal(0.2, 4.0, 20.0, 25.0, 0.1, 22.0),
                     thermal(0.3, 6.0, 15.0, 15.0, 0.05, 15.0, beta=(0.02, 0.01, 0.05, 0.003))]
    drift.wear = [_core.FrictionScales(0.5, 0.4, -0.3, 0.2), _core.FrictionScales(0, 0, 0.1, 0)]
    friction.set_drift(drift)
    friction.reset(np.zeros(2), np.array([0.3, -0.5]))
    for _ in range(700):
        friction.end_substep(np.array([3.0, -2.0]), np.array([0.3, -0.5]))
    T = friction.temperature
    scales = friction.scales.reshape(2, 4)
    expected = numpy_scales(drift, T, friction.time)
    for k, j in enumerate(drift.thermal):
        np.testing.assert_allclose(scales[k], expected[k], rtol=1e-14)
        assert T[k] > j.initial if k == 0 else T[k] > j.ambient  # it did warm
        for side in ("positive", "negative"):
            now = getattr(friction.models[k], side)
            nominal = getattr(friction.nominal[k], side)
            for p, s in zip(PARAMETERS, scales[k]):
                assert getattr(now, p) == getattr(nominal, p) * s


@pytest.mark.parametrize("tolerance", [0.0, 1e-5, 1e-3])
def test_the_scales_follow_their_formulas_within_the_refresh_tolerance(tolerance):
    """FrictionDrift.refresh_tolerance (docs/method.md §12.4): the scales are refreshed at
    the substep ends where max_k |beta|_k |T_k - T_k,last| + |w| (t - t_last) / 3600 s first
    exceeds the tolerance (the rule replayed in numpy on the T the core reports), there they
    are (12.4) by numpy, and in between within the tolerance (to first order) of (12.4) at
    the present T and t. At 0 they are refreshed at every substep end."""
    h, steps = 1e-3, 3000
    friction = _core.JointFrictionCore([lugre(), lugre(Fc=2.0, Fs=2.5, Fv=0.1)], 2, h)
    drift = _core.FrictionDrift()
    drift.thermal = [thermal(10.0, 4.0, 20.0, 20.0, 0.01, 20.0),
                     thermal(60.0, 2.0, 15.0, 15.0, 0.02, 15.0, beta=(0.02, 0.01, 0.05, 0.003))]
    drift.wear = [_core.FrictionScales(4.0, 3.0, -2.0, 1.0), _core.FrictionScales(0, 0, 0.5, 0)]
    drift.refresh_tolerance = tolerance
    friction.set_drift(drift)
    v = np.array([0.3, -0.5])
    friction.reset(np.array([1e-4, -1.8e-4]), v)  # near z_ss: a joint's torque, not sigma1 v
    beta = np.array([[j.beta.Fc, j.beta.Fs, j.beta.Fv, j.beta.vs] for j in drift.thermal])
    wear = np.array([[w.Fc, w.Fs, w.Fv, w.vs] for w in drift.wear])
    T_last, t_last = friction.temperature.copy(), 0.0
    refreshes = 0
    for _ in range(steps):
        before = friction.scales.copy()
        friction.end_substep(np.array([3.0, -2.0]), v)
        T, t = friction.temperature, friction.time
        moved = np.abs(beta).max(axis=1) * np.abs(T - T_last) + np.abs(wear).max() * (t - t_last) / 3600
        due = tolerance == 0.0 or moved.max() > tolerance
        scales = friction.scales.reshape(2, 4)
        if due:
            refreshes += 1
            T_last, t_last = T.copy(), t
            np.testing.assert_allclose(scales, numpy_scales(drift, T, t), rtol=1e-14)
        else:
            np.testing.assert_array_equal(friction.scales, before)
        assert np.abs(scales / numpy_scales(drift, T, t) - 1).max() <= tolerance * 1.01 + 1e-14
    assert T.min() > 15.05 and T.max() > 20.05  # both joints warmed: the rule was exercised
    if tolerance == 0.0:
        assert refreshes == steps
    else:
        assert 1 < refreshes < 0.6 * steps


def test_a_step_event_changes_the_torque_at_its_time():
    """An event at 5 h multiplies joint 1's factors at the fifth substep end, and the
    torque there is (3) at the kept (z, v) with the new parameters; before, nothing moved."""
    h = 1e-3
    friction = _core.JointFrictionCore([lugre(), lugre()], 2, h)
    drift = _core.FrictionDrift()
    event = _core.FrictionEvent()
    event.time, event.joint, event.factors = 5 * h, 1, _core.FrictionScales(0.5, 0.7, 2.0, 1.5)
    drift.events = [event]
    friction.set_drift(drift)
    z, v = np.array([2e-5, -3e-5]), np.array([0.2, -0.05])
    friction.reset(z, v)
    before = friction.torque.copy()
    for k in range(1, 7):
        friction.end_substep(np.zeros(2), v)
        if k < 5:
            np.testing.assert_array_equal(friction.torque, before)
            np.testing.assert_array_equal(friction.scales, np.ones(8))
    np.testing.assert_array_equal(friction.scales, [1, 1, 1, 1, 0.5, 0.7, 2.0, 1.5])
    assert friction.torque[0] == before[0]
    assert friction.torque[1] != before[1]
    assert friction.torque[1] == pytest.approx(numpy_torque(friction.models[1], z[1], v[1]),
                                               rel=1e-13)


def test_a_drift_without_effect_is_bit_for_bit_no_drift():
    """The drift's machinery on with zero effect (effect_scale 0, no wear): every scale is
    exactly 1, and the run is bit for bit the run without any drift table."""
    plain = simulate(short_scenario(), "adaptive")
    zero = simulate(short_scenario(friction_thermal={"effect_scale": 0.0},
                                   friction_wear={"Fv": 0.0}), "adaptive")
    for key in ("q", "v", "tau", "tau_F", "z", "estimates"):
        np.testing.assert_array_equal(getattr(zero, key), getattr(plain, key), err_msg=key)
    assert plain.temperature is None and plain.friction_scales is None
    assert np.all(zero.friction_scales == 1.0)
    assert zero.temperature.shape == plain.q.shape


# ------------------------------------------------------------- through the scenario


def short_scenario(duration=0.4, **edits):
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["timing"]["duration"] = duration
    for key, value in edits.items():
        document[key] = value
    return Scenario.from_dict(copy.deepcopy(document), source=PAPER_SCARA)


FAST = {"time_constant": 0.05, "resistance": 5.0, "copper_loss": 1e-3}


def test_a_scenario_event_changes_tau_F_at_its_time():
    """[[friction_events]] at t = 0.2 s: the logged tau_F is bit for bit the run without it
    before 0.2 s, and at 0.2 s it is (3) at the logged (z, v) with the scaled parameters."""
    base = simulate(short_scenario(), "model_based")
    stepped = simulate(short_scenario(friction_events=[
        {"t": 0.2, "joint": "joint2", "Fc": 0.5, "Fs": 0.6, "Fv": 1.5}]), "model_based")
    k = int(np.searchsorted(base.t, 0.2 - 1e-12))
    assert base.t[k] == pytest.approx(0.2)
    np.testing.assert_array_equal(stepped.tau_F[:k], base.tau_F[:k])
    np.testing.assert_array_equal(stepped.q[:k + 1], base.q[:k + 1])
    assert stepped.tau_F[k, 1] != base.tau_F[k, 1]
    np.testing.assert_array_equal(stepped.tau_F[k, [0, 2, 3]], base.tau_F[k, [0, 2, 3]])
    nominal = short_scenario().friction_models()[1].core
    truth = stepped.friction_truth()
    side = "positive" if stepped.v[k, 1] >= 0 else "negative"
    for p, factor in zip(PARAMETERS, (0.5, 0.6, 1.5, 1.0)):
        assert truth[p][side][k, 1] == getattr(getattr(nominal, side), p) * factor
        assert truth[p][side][k - 1, 1] == getattr(getattr(nominal, side), p)
    model = _core.LuGreCore(nominal.sigma0, nominal.sigma1,
                            *[direction(truth, k, 1, s) for s in ("positive", "negative")])
    assert stepped.tau_F[k, 1] == pytest.approx(
        numpy_torque(model, stepped.z[k, 1], stepped.v[k, 1]), rel=1e-12, abs=1e-12)


def direction(truth, row, joint, side):
    d = _core.DirectionalFriction()
    for p in PARAMETERS:
        setattr(d, p, float(truth[p][side][row, joint]))
    return d


def test_both_plants_agree_with_drift_on():
    """The thermal model (fast, with copper loss), an event and wear on both plants: the
    logs agree as tightly as without drift (tests/test_mujoco_plant.py: rtol 1e-7), the
    temperatures and scales too, and E_A to 1e-8."""
    scenario = short_scenario(friction_thermal=FAST, friction_wear={"Fc": 0.5},
                              friction_events=[{"t": 0.1, "joint": "joint1", "Fv": 0.5}])
    pin = simulate(scenario, "adaptive", "pinocchio")
    mj = simulate(scenario, "adaptive", "mujoco")
    assert pin.temperature[-1].max() > 20.5  # the joints did warm
    for key in ("q", "v", "tau", "tau_F", "temperature", "friction_scales"):
        a, b = getattr(pin, key), getattr(mj, key)
        np.testing.assert_allclose(b, a, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(a).max()),
                                   err_msg=key)
    assert mj.metrics["E_A"] == pytest.approx(pin.metrics["E_A"], rel=1e-8)


def test_the_published_warm_up_warms_and_lowers_the_friction():
    """[friction_thermal] alone: R_th calibrated to the reference's friction power. With a
    short time constant the joints that move warm toward ambient + warm_rise, and Fv falls
    as exp(-beta_Fv dT) (the logged scale against numpy at the logged T)."""
    scenario = short_scenario(duration=1.0, friction_thermal={"time_constant": 0.2})
    run = simulate(scenario, "model_based")
    rise = run.temperature[-1] - 20.0
    assert rise.max() > 5.0 and rise.max() < 20.0 * 1.01
    beta_Fv = math.log(2.0) / 20.0
    # the scales in force follow T within the refresh tolerance (docs/method.md §12.4)
    np.testing.assert_allclose(run.friction_scales[:, 2::4], np.exp(-beta_Fv * (run.temperature - 20.0)),
                               rtol=friction_drift.REFRESH_TOLERANCE * 1.01)


# ------------------------------------------------------------- bad input


@pytest.mark.parametrize("edits, field", [
    ({"friction_thermal": {"time_constant": -1.0}}, "friction_thermal.time_constant"),
    ({"friction_thermal": {"resistance": [1.0, -2.0, 1.0, 1.0]}}, "friction_thermal.resistance"),
    ({"friction_thermal": {"ambient": math.nan}}, "friction_thermal.ambient"),
    ({"friction_thermal": {"effect_scale": 3.0}}, "friction_thermal.effect_scale"),
    ({"friction_thermal": {"time_constant": [1.0, 2.0]}}, "friction_thermal.time_constant"),
    ({"friction_events": [{"t": 0.1, "joint": "joint1", "Fc": 0.0}]}, "friction_events[0].Fc"),
    ({"friction_events": [{"t": 0.1, "joint": "joint1", "Fv": -1.0}]}, "friction_events[0].Fv"),
    ({"friction_events": [{"t": 0.2, "joint": "joint1"}, {"t": 0.1, "joint": "joint2"}]},
     "friction_events[1].t"),
    ({"friction_events": [{"t": 5.0, "joint": "joint1"}]}, "friction_events[0].t"),
    ({"friction_events": [{"t": -0.1, "joint": "joint1"}]}, "friction_events[0].t"),
    ({"friction_events": [{"t": 0.1, "joint": "elbow"}]}, "friction_events[0].joint"),
    ({"friction_wear": {"Fv": -1e5}}, "friction_wear.Fv"),
    ({"friction_wear": {"Fc": math.inf}}, "friction_wear.Fc"),
    ({"friction_thermal": {"tau": 3.0}}, "friction_thermal"),
])
def test_bad_drift_tables_get_a_one_line_error_naming_the_field(edits, field):
    with pytest.raises(ValueError) as caught:
        short_scenario(**edits)
    message = str(caught.value)
    assert field in message, message
    assert "\n" not in message, message


def test_drift_needs_friction():
    with pytest.raises(ValueError, match="friction_thermal") as caught:
        short_scenario(friction=[], friction_thermal={})
    assert "\n" not in str(caught.value)


_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                     st.integers(-10, 10), st.lists(st.floats(-1e3, 1e3), min_size=0, max_size=5))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(thermal_field=st.sampled_from(["time_constant", "resistance", "ambient", "initial",
                                      "copper_loss", "effect_scale", "beta_Fv", "warm_rise"]),
       value=_numbers,
       event=st.fixed_dictionaries({"t": st.floats(-1, 1), "joint": st.sampled_from(
           JOINTS + ["nope"]), "Fc": st.floats(-1, 3)}))
def test_fuzzed_drift_tables_build_or_fail_in_one_line(thermal_field, value, event):
    try:
        scenario = short_scenario(friction_thermal={thermal_field: value},
                                  friction_events=[event])
    except ValueError as error:
        assert "\n" not in str(error) and str(error)
        return
    assert scenario.build().friction_drift is not None


# ------------------------------------------------------------- logs, sweeps


def test_the_truth_goes_into_the_saved_logs(tmp_path):
    """The .npz holds temperature and friction_scales, the .json the nominal parameters:
    the true parameters follow from the files exactly as Result.friction_truth gives them.
    A run without drift writes neither."""
    import json

    from apfc.scenario.friction_drift import truth_from_nominal

    run = simulate(short_scenario(friction_thermal=FAST), "pid")
    npz, summary = run.save(tmp_path)
    arrays = np.load(npz)
    np.testing.assert_array_equal(arrays["temperature"], run.temperature)
    nominal = json.loads(summary.read_text())["truth"]["friction"]
    again = truth_from_nominal(nominal, arrays["friction_scales"])
    for p in PARAMETERS:
        for side in ("positive", "negative"):
            np.testing.assert_array_equal(again[p][side], run.friction_truth()[p][side])
    plain_npz, plain_summary = simulate(short_scenario(), "pid").save(tmp_path / "plain")
    assert "temperature" not in np.load(plain_npz).files
    assert "friction" not in json.loads(plain_summary.read_text())["truth"]


def test_a_sweep_sets_the_effect_scale():
    """friction_thermal.effect_scale is a sweep axis (apfc.sweep.spec.apply): the betas the
    plant gets are the defaults times it."""
    from apfc.scenario.friction_drift import DEFAULT_BETA
    from apfc.sweep.spec import apply

    document = tomllib.loads(PAPER_SCARA.read_text())
    document["friction_thermal"] = {}
    apply(document, "friction_thermal.effect_scale", 1.5, scale=False)
    drift = Scenario.from_dict(document, source=PAPER_SCARA).build().friction_drift
    assert [j.beta.Fv for j in drift.thermal] == [1.5 * DEFAULT_BETA["Fv"]] * 4
    assert [j.beta.Fc for j in drift.thermal] == [1.5 * DEFAULT_BETA["Fc"]] * 4


def test_the_calibrated_resistance_holds_the_warm_state():
    """R_th = warm_rise / P_warm (docs/method.md §12.2): the power of the static curve at the
    nominal parameters is the core's static_torque's, and the warm state's (parameters at
    ambient + warm_rise) times R_th is warm_rise, for any effect_scale."""
    from apfc.scenario import friction_drift

    scenario = short_scenario()
    experiment = scenario.build()
    friction, v = experiment.friction, experiment.reference.v
    power = friction_drift.reference_power(friction, experiment.reference)
    core = [float(np.mean(np.abs(f.core.static_torque(v[:, k]) * v[:, k])))
            for k, f in enumerate(friction)]
    np.testing.assert_allclose(power, core, rtol=1e-12)
    for scale in (0.5, 2.0):
        spec = friction_drift.FrictionThermalSpec(effect_scale=scale, warm_rise=15.0)
        joints = friction_drift.thermal(spec, friction, experiment.reference, JOINTS)
        beta = np.array([[j.beta.Fc, j.beta.Fs, j.beta.Fv, j.beta.vs] for j in joints])
        warm = friction_drift.reference_power(friction, experiment.reference,
                                              np.exp(-beta * 15.0))
        np.testing.assert_allclose([j.resistance for j in joints] * warm, 15.0, rtol=1e-12)
