"""Tests of the piecewise-linear static friction model, docs/method.md §3 (8)-(13), and of the
dynamic-friction bound (6), against numpy/scipy code in tests/friction_reference.py."""

import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
import friction_reference as ref  # noqa: E402

import apfc  # noqa: E402

ASYM = ref.ASYM
TABLE_I = ref.TABLE_I
PARAMS = {"asym": ASYM, "tableI": TABLE_I}


def make_lugre(p):
    return apfc.LuGre(**p.kwargs())


def v_max_for(p, ratio):
    """(v_max+, v_max-) = ratio * vs on the + side and 1.5 ratio * vs on the - side."""
    return (ratio * p.vs[0], 1.5 * ratio * p.vs[1])


def make_pw(p, ratio):
    return apfc.PiecewiseLinearFriction.from_lugre(make_lugre(p), v_max=v_max_for(p, ratio))


CASES = [(name, r) for name in PARAMS for r in (2.0, 5.0, 20.0, 50.0, 200.0, 1000.0)]
CASE_IDS = [f"{n}-r{r:g}" for n, r in CASES]


# ------------------------------------------------------------- lines (8), (9), (11)

@pytest.mark.parametrize("name,ratio", CASES, ids=CASE_IDS)
def test_theta_matches_tangents(name, ratio):
    p = PARAMS[name]
    vm = v_max_for(p, ratio)
    pw = make_pw(p, ratio)
    theta = np.asarray(pw.theta_FS, dtype=float)
    assert theta.shape == (8,)
    expected = ref.piecewise_theta(p, vm)
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(theta, expected, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(tuple(pw.v_max), vm, rtol=1e-15)

    a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n = theta
    # (8): value at 0+ is Fs+, slope is Fv+ - (Fs+ - Fc+)/vs+; mirrored: -Fs- at 0-.
    assert a1p == pytest.approx(p.Fs[0], rel=1e-14)
    assert b1p == pytest.approx(p.Fv[0] - (p.Fs[0] - p.Fc[0]) / p.vs[0], rel=1e-12)
    assert a1n == pytest.approx(-p.Fs[1], rel=1e-14)
    assert b1n == pytest.approx(p.Fv[1] - (p.Fs[1] - p.Fc[1]) / p.vs[1], rel=1e-12)
    # (9): d2 touches the static curve at +v_max+ and at -v_max-, ...
    lg = make_lugre(p)
    for a2, b2, vv in ((a2p, b2p, vm[0]), (a2n, b2n, -vm[1])):
        tau_v = lg.static_torque(vv)
        assert a2 + b2 * vv == pytest.approx(tau_v, rel=1e-10, abs=1e-12 * scale)
        # ... with the curve's slope there (central finite difference of the numpy curve)
        vsd = p.vs[0] if vv > 0 else p.vs[1]
        dv = 1e-3 * vsd
        fd = (ref.static_torque(p, vv + dv) - ref.static_torque(p, vv - dv)) / (2 * dv)
        assert b2 == pytest.approx(float(fd), abs=1e-6 * abs(b1p))


@pytest.mark.parametrize("name,ratio", CASES, ids=CASE_IDS)
def test_lines_meet_at_v_sw(name, ratio):
    p = PARAMS[name]
    pw = make_pw(p, ratio)
    theta = np.asarray(pw.theta_FS, dtype=float)
    a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n = theta
    vsp, vsn = (float(x) for x in pw.v_sw)
    assert vsp > 0 and vsn > 0
    scale = np.max(np.abs(theta))
    assert a1p + b1p * vsp == pytest.approx(a2p + b2p * vsp, abs=1e-11 * scale)
    assert a1n + b1n * (-vsn) == pytest.approx(a2n + b2n * (-vsn), abs=1e-11 * scale)
    expected = ref.piecewise_v_sw(ref.piecewise_theta(p, v_max_for(p, ratio)))
    np.testing.assert_allclose((vsp, vsn), expected, rtol=1e-9)


@pytest.mark.parametrize("name", list(PARAMS))
@pytest.mark.parametrize("ratio", [20.0, 30.0, 100.0, 1000.0])
def test_v_sw_close_to_vs(name, ratio):
    """(11): v_sw ~ vs once v_max >= 20 vs (each direction)."""
    p = PARAMS[name]
    pw = make_pw(p, ratio)
    vsp, vsn = pw.v_sw
    assert vsp == pytest.approx(p.vs[0], rel=0.05)
    assert vsn == pytest.approx(p.vs[1], rel=0.05)


def test_scalar_v_max_means_both_directions():
    lg = make_lugre(ASYM)
    a = apfc.PiecewiseLinearFriction.from_lugre(lg, v_max=0.5)
    b = apfc.PiecewiseLinearFriction.from_lugre(lg, v_max=(0.5, 0.5))
    np.testing.assert_array_equal(np.asarray(a.theta_FS), np.asarray(b.theta_FS))


def test_symmetric_parameters_give_odd_model():
    pw = apfc.PiecewiseLinearFriction.from_lugre(make_lugre(TABLE_I), v_max=(0.5, 0.5))
    a1p, b1p, a2p, b2p, a1n, b1n, a2n, b2n = np.asarray(pw.theta_FS)
    assert (a1n, b1n, a2n, b2n) == pytest.approx((-a1p, b1p, -a2p, b2p), rel=1e-12)
    v = np.concatenate([np.logspace(-6, np.log10(0.5), 40)])
    np.testing.assert_allclose(np.asarray(pw.torque(-v)), -np.asarray(pw.torque(v)),
                               rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------- regressor (12)-(13)

def _regime_points(v_sw, v_max):
    vsp, vsn = v_sw
    return np.array([
        0.0, 1e-12, 0.5 * vsp, vsp, np.nextafter(vsp, np.inf), 3.0 * vsp, v_max[0],
        -1e-12, -0.5 * vsn, -vsn, np.nextafter(-vsn, -np.inf), -3.0 * vsn, -v_max[1],
    ])


@pytest.mark.parametrize("name,ratio", [("asym", 50.0), ("tableI", 200.0), ("asym", 3.0)])
@pytest.mark.parametrize("guess", [None, (2.0, 0.5), (0.3, 4.0)],
                         ids=["true", "guess-a", "guess-b"])
def test_torque_is_active_line_in_every_regime(name, ratio, guess):
    p = PARAMS[name]
    pw = make_pw(p, ratio)
    theta = np.asarray(pw.theta_FS, dtype=float)
    true_sw = tuple(float(x) for x in pw.v_sw)
    if guess is None:
        sw = true_sw
        got = np.asarray(pw.torque(_regime_points(sw, pw.v_max)))
    else:
        sw = (guess[0] * true_sw[0], guess[1] * true_sw[1])
        got = np.asarray(pw.torque(_regime_points(sw, pw.v_max), v_sw=sw))
    v = _regime_points(sw, pw.v_max)
    expected = ref.active_line(theta, v, sw)
    scale = np.max(np.abs(theta))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * scale)
    # the same through the regressor: theta_FS^T xi_FS(v)
    xi = np.asarray(apfc.xi_FS(v, sw))
    np.testing.assert_allclose(xi @ theta, expected, rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("sw", [(0.01, 0.02), (0.02, 0.005), (1e-3, 1e-3)])
def test_xi_FS_pattern_exact(sw):
    vsp, vsn = sw
    v = np.array([
        0.0, 1e-15, 0.3 * vsp, vsp, np.nextafter(vsp, -np.inf), np.nextafter(vsp, np.inf),
        2 * vsp, 10.0,
        -1e-15, -0.3 * vsn, -vsn, np.nextafter(-vsn, np.inf), np.nextafter(-vsn, -np.inf),
        -2 * vsn, -10.0,
    ])
    got = np.asarray(apfc.xi_FS(v, sw))
    assert got.shape == (len(v), 8)
    np.testing.assert_array_equal(got, ref.xi_FS(v, sw))
    # spot checks of (13) at the boundaries
    np.testing.assert_array_equal(got[0], [1, 0, 0, 0, 0, 0, 0, 0])          # v = 0
    np.testing.assert_array_equal(got[3], [1, vsp, 0, 0, 0, 0, 0, 0])        # v = v_sw+
    np.testing.assert_array_equal(got[10], [0, 0, 0, 0, 1, -vsn, 0, 0])      # v = -v_sw-
    np.testing.assert_array_equal(got[12][:6], [0, 0, 0, 0, 0, 0])           # v < -v_sw-
    # exactly one switching function is on at each v
    assert np.all(got[:, [0, 2, 4, 6]].sum(axis=1) == 1)


def test_xi_shapes():
    sw = (0.01, 0.02)
    v = np.linspace(-0.1, 0.1, 6).reshape(2, 3)
    xi = np.asarray(apfc.xi_FS(v, sw))
    assert xi.shape == (2, 3, 8)
    np.testing.assert_array_equal(xi, ref.xi_FS(v, sw))
    assert np.asarray(apfc.xi_FS(0.005, sw)).shape == (8,)
    fd = np.asarray(apfc.xi_FD(v))
    assert fd.shape == (2, 3, 2)
    assert np.asarray(apfc.xi_FD(-0.3)).shape == (2,)


@settings(max_examples=50, deadline=None)
@given(
    v=st.floats(1e-9, 10.0, allow_nan=False),
    sa=st.floats(1e-4, 1.0, allow_nan=False),
    sb=st.floats(1e-4, 1.0, allow_nan=False),
)
def test_xi_FS_mirrored_for_negative_v(v, sa, sb):
    """xi_FS(-v; (b, a)) is xi_FS(v; (a, b)) moved to the negative half, v entries negated."""
    pos = np.asarray(apfc.xi_FS(v, (sa, sb)))
    neg = np.asarray(apfc.xi_FS(-v, (sb, sa)))
    flip = np.array([1.0, -1.0, 1.0, -1.0])
    np.testing.assert_array_equal(pos[4:], 0.0)
    np.testing.assert_array_equal(neg[:4], 0.0)
    np.testing.assert_array_equal(neg[4:], flip * pos[:4])
    np.testing.assert_array_equal(pos, ref.xi_FS(v, (sa, sb)))


@settings(max_examples=50, deadline=None)
@given(v=st.floats(-100.0, 100.0, allow_nan=False))
def test_xi_FD(v):
    got = np.asarray(apfc.xi_FD(v))
    np.testing.assert_array_equal(got, [1.0, abs(v)])


def test_xi_FD_array():
    v = np.array([-2.0, -1e-9, 0.0, 1e-9, 3.0])
    np.testing.assert_array_equal(np.asarray(apfc.xi_FD(v)), ref.xi_FD(v))


# ------------------------------------------------------------- dynamic bound (6)

def _profile_a(t):
    return 0.05 * np.sin(2 * np.pi * t) + 0.02 * np.sin(2 * np.pi * 5 * t)


def _profile_b(t):
    return 0.3 * np.cos(2 * np.pi * t)


@pytest.mark.parametrize("name,profile,z0_frac", [
    ("asym", _profile_a, 0.0),
    ("asym", _profile_b, -1.0),   # starts fast with z at the opposite bound: b_D > 0
    ("tableI", _profile_a, 0.0),
    ("tableI", _profile_b, -0.5),
])
def test_dynamic_bound_is_valid_and_tight(name, profile, z0_frac):
    p = PARAMS[name]
    lg = make_lugre(p)
    t = np.arange(20001) * 1e-4
    v = profile(t)
    z0 = z0_frac * lg.z_max
    a_D, b_D = apfc.friction.dynamic_bound(lg, t, v, z0=z0)
    a_D, b_D = float(a_D), float(b_D)
    assert a_D >= 0.0 and b_D >= 0.0

    _, tau = lg.simulate(t, v, z0=z0)
    tau_FD = np.asarray(tau) - np.asarray(lg.static_torque(v))
    y = np.abs(tau_FD)
    av = np.abs(v)
    tol = 1e-9 * (1.0 + y.max())
    assert np.all(y <= a_D + b_D * av + tol), np.max(y - a_D - b_D * av)

    # Same LP, solved by scipy: equal objective sum_k (a + b |v_k|).
    a_ref, b_ref, obj_ref = ref.dynamic_bound_lp(tau_FD, v)
    obj = len(v) * a_D + b_D * av.sum()
    assert obj == pytest.approx(obj_ref, rel=1e-6)

    # Tight: shrinking a non-zero coefficient by 1% breaks the bound somewhere.
    assert a_D > 0 or b_D > 0
    if a_D > 0:
        assert np.any(y > 0.99 * a_D + b_D * av)
    if b_D > 0:
        assert np.any(y > a_D + 0.99 * b_D * av)
    if z0_frac == -1.0:
        assert b_D > 0  # the LP optimum of this case needs the |v| term (see _profile_b)


def test_dynamic_bound_default_z0_is_zero():
    lg = make_lugre(ASYM)
    t = np.arange(5001) * 1e-4
    v = _profile_a(t)
    np.testing.assert_allclose(apfc.friction.dynamic_bound(lg, t, v),
                               apfc.friction.dynamic_bound(lg, t, v, z0=0.0), rtol=0, atol=0)


# ---------------------------------------------------------------------- bad input

@pytest.mark.parametrize("v_max", [
    (0.0, 0.5), (0.5, 0.0), (-0.1, 0.5), (0.5, -0.1), (float("nan"), 0.5),
    (0.5, float("nan")), 0.0, -1.0, float("nan"),
])
def test_bad_v_max_raises(v_max):
    with pytest.raises(ValueError) as ei:
        apfc.PiecewiseLinearFriction.from_lugre(make_lugre(ASYM), v_max=v_max)
    assert "v_max" in str(ei.value), str(ei.value)


@pytest.mark.parametrize("sw", [(0.0, 0.01), (0.01, 0.0), (-0.01, 0.01), (0.01, -0.01),
                                (float("nan"), 0.01), (0.01, float("nan"))])
def test_bad_v_sw_guess_raises(sw):
    pw = make_pw(ASYM, 50.0)
    v = np.array([-0.1, 0.0, 0.1])
    with pytest.raises(ValueError) as ei:
        pw.torque(v, v_sw=sw)
    assert "v_sw" in str(ei.value), str(ei.value)
    with pytest.raises(ValueError) as ei:
        apfc.xi_FS(v, sw)
    assert "v_sw" in str(ei.value), str(ei.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_xi_FS_of_non_finite_velocity_raises(bad):
    with pytest.raises(ValueError, match="v must be finite"):
        apfc.xi_FS(np.array([0.1, bad]), (0.01, 0.01))
