"""The friction-tracking error (docs/method.md §7.2) against an independent computation: the
velocity integral by scipy's adaptive quadrature and the curves of (7) and (12)-(13) in
numpy (tests/friction_reference.py), and the identity that a theta_FS equal to a
piecewise-linear true curve's own lines gives 0."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from apfc.errors import LogError
from apfc.friction import LuGre
from apfc.simulation.metrics import (constant_static_curve, friction_tracking,
                                     static_curve_from_parameters)
from friction_reference import ASYM, TABLE_I, LuGreParams, static_torque
from friction_reference import xi_FS as xi_FS_reference


def two_line_theta(rng, v_sw):
    """theta_FS = (a1+, b1+, a2+, b2+, a1-, b1-, a2-, b2-) of two lines per direction that
    cross at the given switching velocities (11): a random continuous piecewise-linear
    static curve."""
    a1p, b1p, b2p = rng.uniform(0.5, 2.0), rng.uniform(-5.0, 0.0), rng.uniform(0.1, 1.0)
    a1n, b1n, b2n = -rng.uniform(0.5, 2.0), rng.uniform(-5.0, 0.0), rng.uniform(0.1, 1.0)
    a2p = a1p + (b1p - b2p) * v_sw[0]  # the lines meet at v = v_sw+
    a2n = a1n - (b1n - b2n) * v_sw[1]  # and at v = -v_sw-
    return np.array([a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n])


def piecewise_curve(theta, v_sw):
    """theta^T xi_FS(v) in numpy (tests/friction_reference.py's xi_FS), v a number or an
    array."""
    return lambda v: xi_FS_reference(v, v_sw) @ theta


def back_and_forth_velocity(t, peaks):
    """A reference velocity that visits [-peak, +peak] of each joint in every period."""
    return np.sin(2 * np.pi * t)[:, None] * np.asarray(peaks)[None, :]


def reference_rms(theta_of_t, true_of_t, t_window, v_sets, v_sw):
    """sqrt(mean_k int_V gap^2 dv / |V|) by scipy.integrate.quad (breakpoint at v_sw),
    over every sample of the window, and the dense-grid max |gap|."""
    total, length, largest = 0.0, sum(b - a for a, b in v_sets), 0.0
    for time in t_window:
        line, true = piecewise_curve(theta_of_t(time), v_sw), true_of_t(time)
        for a, b in v_sets:
            breaks = [p for p in (v_sw[0], -v_sw[1]) if a < p < b]
            total += quad(lambda v: float(line(v) - true(v)) ** 2, a, b,
                          points=breaks or None, epsabs=0.0, epsrel=1e-13, limit=200)[0]
            grid = np.linspace(a, b, 20001)
            largest = max(largest, float(np.abs(line(grid) - true(grid)).max()))
    return math.sqrt(total / (length * len(t_window))), largest


def test_identity_exact_two_line_truth_gives_zero(rng):
    n = 3
    v_sw = rng.uniform(0.05, 0.2, (n, 2))
    theta = np.stack([two_line_theta(rng, v_sw[i]) for i in range(n)])
    t = np.linspace(0.0, 4.0, 4001)
    log_theta = np.repeat(theta[None], t.size, axis=0)
    curves = [piecewise_curve(theta[i], v_sw[i]) for i in range(n)]
    truth = lambda time, joint, v: curves[joint](v)  # noqa: E731
    out = friction_tracking(t, log_theta, v_sw, truth, window=1.0,
                            v_d=back_and_forth_velocity(t, [0.5, 1.0, 2.0]))
    assert len(out["windows"]) == 4
    for window in out["windows"]:
        assert max(window["rms"]) < 1e-13 and max(window["max"]) < 1e-13
        assert all(r < 1e-13 for r in window["relative"])


@pytest.mark.parametrize("params", [TABLE_I, ASYM], ids=["table_I", "asymmetric"])
def test_constant_lugre_truth_equals_scipy_quadrature(rng, params):
    """The estimates move over the run (a ramp from 0 towards two lines): the RMS over each
    window's samples equals the independent computation, and the max is the dense grid's."""
    n = 2
    v_sw = np.array([[0.004, 0.006], [0.03, 0.02]])
    target = np.stack([two_line_theta(rng, v_sw[i]) for i in range(n)])
    t = np.linspace(0.0, 2.0, 25)  # 12 or 13 samples per window: every one is compared
    ramp = (1.0 - np.exp(-t))[:, None, None]
    log_theta = ramp * target[None]
    peaks = [0.05, 0.3]
    v_d = back_and_forth_velocity(t, peaks)
    v_d[:, 1] = np.where(v_d[:, 1] < 0, 0.7 * v_d[:, 1], v_d[:, 1])  # joint 1: -0.21 .. 0.3
    lugre = LuGre(**params.kwargs())
    out = friction_tracking(t, log_theta, v_sw, constant_static_curve([lugre, lugre]),
                            window=1.0, v_d=v_d)
    for w, window in enumerate(out["windows"]):
        inside = (t >= w) & ((t < w + 1) if w == 0 else (t <= w + 1))
        for i in range(n):
            v_min = 0.1 * v_sw[i]
            v = v_d[inside, i]
            pos, neg = v[v >= v_min[0]], -v[v <= -v_min[1]]
            v_sets = [(pos.min(), pos.max()), (-neg.max(), -neg.min())]
            assert window["v_range"][i] == [[pos.min(), pos.max()], [neg.min(), neg.max()]]
            expected, dense_max = reference_rms(
                lambda time: (1.0 - math.exp(-time)) * target[i],
                lambda time: (lambda x: static_torque(params, x)),
                t[inside], v_sets, tuple(v_sw[i]))
            assert window["rms"][i] == pytest.approx(expected, rel=1e-9)
            assert window["max"][i] == pytest.approx(dense_max, rel=1e-3)


def test_drifting_truth_from_parameters(rng):
    """A truth that steps at t = 1 s (static_curve_from_parameters, as a log's drift truth
    gives it) against estimates that stay at the first curve's two-line model."""
    t = np.linspace(0.0, 2.0, 41)
    cold = LuGreParams.make(sigma0=1e4, sigma1=10.0, Fv=(0.4, 0.5), Fc=(1.0, 1.1),
                            Fs=(1.5, 1.6), vs=(0.02, 0.03))
    warm = LuGreParams.make(sigma0=1e4, sigma1=10.0, Fv=(0.2, 0.25), Fc=(0.8, 0.9),
                            Fs=(1.2, 1.3), vs=(0.02, 0.03))
    step = t >= 1.0
    columns = {}
    for key in ("Fc", "Fs", "vs", "Fv"):
        columns[key] = np.where(step[:, None, None], np.array(getattr(warm, key))[None, None],
                                np.array(getattr(cold, key))[None, None])
    truth = static_curve_from_parameters(t, **columns)
    v = np.linspace(-1.0, 1.0, 9)
    assert np.allclose(truth(0.99, 0, v), static_torque(cold, v), rtol=1e-14, atol=0)
    assert np.allclose(truth(1.0, 0, v), static_torque(warm, v), rtol=1e-14, atol=0)
    assert np.allclose(truth(-5.0, 0, v), static_torque(cold, v), rtol=1e-14, atol=0)
    # Estimates exactly a piecewise-linear "cold" truth: zero in window 0, then the gap.
    v_sw = np.array([[0.05, 0.05]])
    theta = two_line_theta(rng, v_sw[0])
    line = piecewise_curve(theta, v_sw[0])
    held = lambda time, joint, x: (  # noqa: E731
        line(x) if time < 1.0 else truth(time, joint, x))
    v_d = back_and_forth_velocity(t, [0.5])
    out = friction_tracking(t, np.repeat(theta[None, None], t.size, axis=0), v_sw, held, 1.0, v_d)
    first, second = out["windows"]
    assert first["rms"][0] < 1e-13
    inside = t >= 1.0
    v = v_d[inside, 0]
    v_sets = [(v[v >= 0.005].min(), v.max()), (v.min(), v[v <= -0.005].max())]
    expected, _ = reference_rms(lambda time: theta,
                                lambda time: (lambda x: static_torque(warm, x)),
                                t[inside], v_sets, tuple(v_sw[0]))
    assert second["rms"][0] == pytest.approx(expected, rel=1e-9)


def test_unvisited_joint_and_short_run(rng):
    """A joint whose reference stays below v_min gets None; a run shorter than one window
    is one window; a cruise at one speed compares the curves there."""
    t = np.linspace(0.0, 0.5, 51)
    v_sw = np.full((3, 2), 0.05)
    theta = np.zeros((t.size, 3, 8))
    v_d = np.column_stack([np.full(t.size, 1e-3), np.sin(2 * np.pi * t), np.full(t.size, 0.4)])
    lugre = LuGre(**TABLE_I.kwargs())
    out = friction_tracking(t, theta, v_sw, constant_static_curve([lugre] * 3), 10.0, v_d)
    (window,) = out["windows"]
    assert (window["t_start"], window["t_end"]) == (0.0, 0.5)
    assert window["rms"][0] is None and window["v_range"][0] == [None, None]
    assert window["v_range"][2] == [[0.4, 0.4], None]
    assert window["rms"][2] == pytest.approx(abs(float(static_torque(TABLE_I, 0.4))), rel=1e-14)
    assert window["relative"][2] == pytest.approx(1.0, rel=1e-14)  # theta^ = 0: all of it


@pytest.mark.parametrize("change, message", [
    (dict(theta_FS=np.zeros((5, 2, 7))), r"theta_FS must be \(samples, nv, 8\)"),
    (dict(v_d=np.zeros((5, 3))), r"v_d must be \(5, 2\)"),
    (dict(v_sw=np.zeros((2, 2))), r"v_sw must be \(2, 2\), positive and finite"),
    (dict(window=0.0), r"window must be > 0 s, got 0.0"),
    (dict(window=float("nan")), r"window must be > 0 s, got nan"),
    (dict(t=np.array([0.0, 1.0, 1.0, 2.0, 3.0])), r"strictly increasing"),
    (dict(v_d=np.full((5, 2), np.nan)), r"v_d holds a NaN or an infinity"),
    (dict(min_speed_fraction=-1.0), r"min_speed_fraction must be > 0"),
])
def test_bad_input_is_one_line(change, message):
    lugre = LuGre(**TABLE_I.kwargs())
    args = dict(t=np.arange(5.0), theta_FS=np.zeros((5, 2, 8)), v_sw=np.full((2, 2), 0.05),
                true_curve=constant_static_curve([lugre, lugre]), window=1.0,
                v_d=np.ones((5, 2)))
    args.update(change)
    with pytest.raises(LogError, match=message) as info:
        friction_tracking(**args)
    assert "\n" not in str(info.value)


def test_bad_parameters_of_the_drift_truth():
    with pytest.raises(LogError, match="must be finite, the parameters positive"):
        static_curve_from_parameters(np.arange(2.0), *(np.full((2, 1, 2), -1.0),) * 4)
    with pytest.raises(LogError, match=r"must be \(samples, nv, 2\)"):
        static_curve_from_parameters(np.arange(3.0), *(np.ones((2, 1, 2)),) * 4)


def test_of_a_run_reads_the_log_and_names_the_units():
    """On a short run of the paper's law: the log's estimates, the experiment's reference
    and truth; per joint in N m, N for the SCARA's prismatic joint 3. A run without
    estimates has nothing to track."""
    from apfc.controllers import registry
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA
    from apfc.simulation import simulate
    from apfc.simulation.metrics import friction_tracking_of_run

    scenario = Scenario.from_toml(PAPER_SCARA)
    experiment = scenario.build()
    result = simulate(experiment, registry.PAPER)
    out = friction_tracking_of_run(result, experiment, window=1.1)
    assert out["units"] == ["N·m", "N·m", "N", "N·m"]
    direct = friction_tracking(result.t, result.estimate_history()["theta_FS"], experiment.v_sw,
                               constant_static_curve(experiment.friction), 1.1,
                               experiment.reference.v, experiment.reference.t)
    assert out["windows"] == direct["windows"] and len(out["windows"]) == 2
    assert all(r > 0 for w in out["windows"] for r in w["rms"])
    assert friction_tracking_of_run(simulate(experiment, "model_based"), experiment, 1.1) is None


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(-10.0, 10.0, allow_nan=False))
def test_the_gap_scales_with_the_estimate_error(seed, scale):
    """Against a piecewise-linear truth the gap (7.2) is linear in theta^ - theta: scaling
    the error by c scales rms and max by |c|; rms never exceeds max."""
    rng = np.random.default_rng(seed)
    v_sw = rng.uniform(0.02, 0.2, (1, 2))
    theta = two_line_theta(rng, v_sw[0])
    error = rng.normal(size=8)
    t = np.linspace(0.0, 1.0, 11)
    line = piecewise_curve(theta, v_sw[0])
    truth = lambda time, joint, v: line(v)  # noqa: E731
    v_d = back_and_forth_velocity(t, [rng.uniform(0.05, 2.0)])

    def run(c):
        log = np.repeat((theta + c * error)[None, None], t.size, axis=0)
        return friction_tracking(t, log, v_sw, truth, 1.0, v_d)["windows"][0]

    unit, scaled = run(1.0), run(scale)
    assert unit["rms"][0] <= unit["max"][0] * (1 + 1e-12)
    assert scaled["rms"][0] == pytest.approx(abs(scale) * unit["rms"][0], rel=1e-9, abs=1e-14)
    assert scaled["max"][0] == pytest.approx(abs(scale) * unit["max"][0], rel=1e-9, abs=1e-14)


def test_a_repeated_reference_by_one_period_equals_the_whole_one(rng):
    """A soak's log is thinned and its reference repeats: one period of the reference with
    reference_period gives what the whole repeated reference gives, for windows longer
    and shorter than the period."""
    period, cycles = 1.0, 6
    t_cycle = (np.arange(1000) + 0.5) / 1000 * period  # no sample on a window's edge
    v_cycle = np.column_stack([np.sin(2 * np.pi * t_cycle) * 0.5,
                               np.where(t_cycle < 0.3, 0.8, -0.2 * np.sin(np.pi * t_cycle))])
    t_whole = np.concatenate([t_cycle + k * period for k in range(cycles)])
    v_whole = np.tile(v_cycle, (cycles, 1))
    t_log = np.arange(0.0, cycles * period, 0.05)  # the thinned log
    v_sw = np.full((2, 2), 0.05)
    theta = rng.normal(size=(t_log.size, 2, 8))
    lugre = LuGre(**ASYM.kwargs())
    truth = constant_static_curve([lugre, lugre])
    for window in (2.0, 0.4):
        whole = friction_tracking(t_log, theta, v_sw, truth, window, v_whole, t_whole)
        periodic = friction_tracking(t_log, theta, v_sw, truth, window, v_cycle, t_cycle,
                                     reference_period=period)
        for a, b in zip(whole["windows"], periodic["windows"]):
            assert a["v_range"] == b["v_range"]
            assert a["rms"] == pytest.approx(b["rms"], rel=1e-12)
    with pytest.raises(LogError, match="reference_period must be > 0 s"):
        friction_tracking(t_log, theta, v_sw, truth, 1.0, v_cycle, t_cycle, reference_period=0.0)
