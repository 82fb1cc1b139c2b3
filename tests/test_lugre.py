"""Tests of apfc.LuGre against docs/method.md §2 (equation (3)) and Canudas de Wit et al. 1995.

Expectations come from tests/friction_reference.py (numpy/scipy code written from
docs/method.md), from scipy's Radau as a stiff reference, and from published properties of the
LuGre model (bounded z, stick-slip, presliding).
"""

import math
import os
import re
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

sys.path.insert(0, os.path.dirname(__file__))
import friction_reference as ref  # noqa: E402

import apfc  # noqa: E402

TABLE_I = ref.TABLE_I
ASYM = ref.ASYM
H_DEFAULT = 1e-4  # the plant's default step (docs/method.md §2, API draft)


def make(p: ref.LuGreParams):
    return apfc.LuGre(**p.kwargs())


def names(msg, word):
    """True when the error message names `word` (a one-letter name as a whole word)."""
    if len(word) > 1:
        return word in msg
    return re.search(r"(?<![A-Za-z0-9])" + re.escape(word) + r"(?![A-Za-z0-9])", msg)


# --------------------------------------------------------------------- construction

def test_attributes_and_scalar_broadcast():
    lg = make(ASYM)
    assert lg.sigma0 == pytest.approx(ASYM.sigma0, rel=1e-15)
    assert lg.sigma1 == pytest.approx(ASYM.sigma1, rel=1e-15)
    for name in ("Fv", "Fc", "Fs", "vs"):
        got = tuple(getattr(lg, name))
        assert len(got) == 2
        np.testing.assert_allclose(got, getattr(ASYM, name), rtol=1e-15)
    assert lg.z_max == pytest.approx(max(ASYM.Fs) / ASYM.sigma0, rel=1e-14)

    # A scalar directional parameter means "same both ways".
    lg = apfc.LuGre(sigma0=1e5, sigma1=math.sqrt(1e5), Fv=0.4, Fc=1.0, Fs=1.5, vs=0.001)
    for name in ("Fv", "Fc", "Fs", "vs"):
        got = tuple(getattr(lg, name))
        np.testing.assert_allclose(got, getattr(TABLE_I, name), rtol=1e-15)
    assert lg.z_max == pytest.approx(1.5e-5, rel=1e-14)


V_GRID = np.concatenate([
    -np.logspace(-7, 1, 25), [0.0], np.logspace(-7, 1, 25),
    [1e-3, -1e-3, 0.01, -0.01, 0.02, -0.02],
])


@pytest.mark.parametrize("p", [ASYM, TABLE_I], ids=["asym", "tableI"])
def test_g_static_and_steady_state_match_numpy(p):
    """g, tau_FS = g sign(v) + Fv v and z_ss = g sign(v)/sigma0 (docs/method.md §2)."""
    lg = make(p)
    v = V_GRID
    np.testing.assert_allclose(lg.g(v), ref.g(p, v), rtol=1e-13, atol=0)
    np.testing.assert_allclose(lg.static_torque(v), ref.static_torque(p, v),
                               rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(lg.steady_state_z(v), ref.steady_state_z(p, v),
                               rtol=1e-13, atol=1e-300)
    # Direction convention: v >= 0 uses the positive-side values, so g(0) = Fs+,
    # and the static curve and z_ss are 0 at v = 0.
    assert lg.g(0.0) == pytest.approx(p.Fs[0], rel=1e-15)
    assert lg.static_torque(0.0) == 0.0
    assert lg.steady_state_z(0.0) == 0.0
    assert lg.g(-1e-12) == pytest.approx(p.Fs[1], rel=1e-8)


def test_vectorization_shapes_and_scalars():
    lg = make(ASYM)
    v = np.linspace(-0.1, 0.1, 12).reshape(3, 4)
    for f in (lg.g, lg.static_torque, lg.steady_state_z):
        out = np.asarray(f(v))
        assert out.shape == (3, 4)
        np.testing.assert_allclose(out.ravel(), np.asarray(f(v.ravel())), rtol=0, atol=0)
        s = f(0.05)
        assert isinstance(s, float)
        assert s == pytest.approx(float(np.asarray(f(np.array([0.05])))[0]), rel=1e-15)


# ------------------------------------------------------------ steady state, docs/method.md §2

SPEEDS = [1e-3, 1e-2, 0.1, 1.0]


@pytest.mark.parametrize("p", [ASYM, TABLE_I], ids=["asym", "tableI"])
@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["pos", "neg"])
@pytest.mark.parametrize("speed", SPEEDS)
def test_constant_velocity_settles_to_static_curve(p, direction, speed):
    """At constant v, z -> z_ss = g(v) sign(v)/sigma0 and tau_F -> tau_FS(v).

    The step is the plant's default h = 1e-4 s; at |v| = 1 m/s with sigma0 = 1e5 the
    pole times h is sigma0 |v| h / g = 10, so an explicit scheme would blow up here.
    """
    lg = make(p)
    v0 = direction * speed
    # slowest time constant g/(sigma0 |v|); run for > 25 of them
    tau_z = max(p.Fs) / (p.sigma0 * speed)
    T = max(0.05, 25.0 * tau_z)
    n = int(round(T / H_DEFAULT))
    t = np.arange(n + 1) * H_DEFAULT
    v = np.full_like(t, v0)
    z, tau = lg.simulate(t, v)
    z = np.asarray(z)
    tau = np.asarray(tau)
    assert z.shape == t.shape and tau.shape == t.shape
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(tau))
    ts = float(ref.static_torque(p, v0))
    zs = float(ref.steady_state_z(p, v0))
    assert np.sign(ts) == direction
    assert tau[-1] == pytest.approx(ts, rel=1e-6)
    assert tau[-1] == pytest.approx(lg.static_torque(v0), rel=1e-6)
    assert z[-1] == pytest.approx(zs, rel=1e-6)
    assert lg.steady_state_z(v0) == pytest.approx(zs, rel=1e-13)


def test_simulate_basic_contract_and_eq3_identity():
    """z[0] = z0, and tau_F[k] is (3) evaluated at (z[k], v[k]):
    sigma0 z + sigma1 (v - sigma0 |v| z / g(v)) + Fv v."""
    p = ASYM
    lg = make(p)
    t = np.linspace(0.0, 1.0, 2001)
    v = 0.03 * np.sin(2 * np.pi * 1.5 * t) + 0.01 * np.cos(2 * np.pi * 4 * t)
    for z0 in (0.0, 0.5 * lg.z_max, -0.9 * lg.z_max):
        z, tau = lg.simulate(t, v, z0=z0)
        z, tau = np.asarray(z), np.asarray(tau)
        assert len(z) == len(t) == len(tau)
        assert z[0] == z0
        np.testing.assert_allclose(tau, ref.friction(p, z, v), rtol=1e-10,
                                   atol=1e-10 * max(p.Fs))
    z_default, _ = lg.simulate(t, v)
    assert np.asarray(z_default)[0] == 0.0


# ---------------------------------------------- |z| <= z_max (Canudas de Wit et al. 1995)

@settings(max_examples=50, deadline=None)
@given(
    which=st.sampled_from(["asym", "tableI"]),
    vs_list=st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=2, max_size=200),
    dts=st.lists(st.floats(1e-6, 0.05, allow_nan=False), min_size=1, max_size=200),
    z0_frac=st.floats(-1.0, 1.0, allow_nan=False),
    scale=st.sampled_from([1e-4, 1e-2, 1.0]),
)
def test_z_stays_within_bound(which, vs_list, dts, z0_frac, scale):
    p = ASYM if which == "asym" else TABLE_I
    lg = make(p)
    n = len(vs_list)
    dt = np.resize(np.asarray(dts), n - 1)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    v = scale * np.asarray(vs_list)
    z_max = max(p.Fs) / p.sigma0
    z0 = z0_frac * z_max
    z, tau = lg.simulate(t, v, z0=z0)
    z = np.asarray(z)
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(np.asarray(tau)))
    assert np.max(np.abs(z)) <= z_max * (1 + 1e-12)


# ------------------------------------------------ accuracy against a stiff reference

def _reversal_velocity(t):
    # several reversals over 2 s; a slow component plus a faster one
    return 0.01 * np.sin(2 * np.pi * t) + 0.004 * np.sin(2 * np.pi * 3.7 * t)


@pytest.fixture(scope="module")
def radau_reversal():
    p = TABLE_I
    T = 2.0
    n = int(round(T / H_DEFAULT))
    t4 = np.arange(4 * n + 1) * (H_DEFAULT / 4)  # h/4 grid; h and h/2 grids are subsets
    z, tau = ref.radau_lugre(p, _reversal_velocity, t4, rtol=1e-10, atol=1e-14)
    return t4, z, tau


def test_reversal_profile_has_several_reversals(radau_reversal):
    t4, _, _ = radau_reversal
    v = _reversal_velocity(t4)
    assert np.count_nonzero(np.diff(np.sign(v)) != 0) >= 4


def test_accuracy_against_radau_and_step_refinement(radau_reversal):
    """Default step h = 1e-4 s within 1% of Fs of Radau (docs/method.md §2); halving h helps."""
    p = TABLE_I
    lg = make(p)
    t4, _, tau_ref = radau_reversal
    errs = []
    for stride in (4, 2, 1):  # h, h/2, h/4
        t = t4[::stride]
        _, tau = lg.simulate(t, _reversal_velocity(t))
        errs.append(np.max(np.abs(np.asarray(tau) - tau_ref[::stride])))
    err_h, err_h2, err_h4 = errs
    assert err_h <= 0.01 * p.Fs[0], errs
    # The Radau reference itself is good to ~1e-8 N here; below that no ordering is
    # meaningful.
    floor = 1e-7
    assert err_h2 < err_h or err_h < floor, errs
    assert err_h4 < err_h2 or err_h2 < floor, errs


def test_radau_reference_settles_to_static_curve():
    """Self-check of the reference ODE: at constant v it reaches tau_FS(v)."""
    for p in (ASYM, TABLE_I):
        for v0 in (2e-3, -2e-3, 0.05, -0.05):
            t = np.array([0.0, 2.0])
            _, tau = ref.radau_lugre(p, lambda s, v0=v0: v0 + 0.0 * np.asarray(s), t)
            assert tau[-1] == pytest.approx(float(ref.static_torque(p, v0)), rel=1e-8)


# ----------------------------------------- stick-slip (Canudas de Wit et al. 1995, Fig.)

SS_T = 30.0
SS_SLIP_V = 0.05  # a slip event: x' rises above half the pulling speed


@pytest.fixture(scope="module")
def stick_slip_solution():
    n = int(round(SS_T / H_DEFAULT))
    t = np.arange(n + 1) * H_DEFAULT
    x, xd, z, F = ref.stick_slip(TABLE_I, t, m=1.0, k=2.0, v_pull=0.1, rtol=1e-9)
    return t, x, xd, z, F


def _slip_starts(xd):
    return np.flatnonzero((xd[:-1] < SS_SLIP_V) & (xd[1:] >= SS_SLIP_V))


def test_stick_slip_reference_behaviour(stick_slip_solution):
    """m = 1 kg, k = 2 N/m, spring end pulled at 0.1 m/s, Table I LuGre friction.

    Published behaviour: a limit cycle of stick (x' ~ 0) and slip phases, the friction
    building up to about the break-away level Fs before each slip.
    """
    Fs = TABLE_I.Fs[0]
    t, x, xd, z, F = stick_slip_solution
    starts = _slip_starts(xd)
    assert len(starts) >= 3, t[starts]
    # The bristle state stays bounded (reference sanity).
    assert np.max(np.abs(z)) <= TABLE_I.z_max * (1 + 1e-9)
    # Slips are real: the mass moves much faster than the pulling end.
    assert xd.max() > 2 * 0.1
    for i, (a, b) in enumerate(zip(starts[:-1], starts[1:])):
        seg = slice(a, b)
        # after each slip the mass sticks again: x' back near 0 for a sustained time
        stuck = np.abs(xd[seg]) < 1e-3
        assert stuck.any(), f"cycle {i}: min |x'| = {np.abs(xd[seg]).min()}"
        assert np.count_nonzero(stuck) * H_DEFAULT > 1.0
    # Break-away: the friction peak preceding each slip is close to Fs (below it: the
    # LuGre break-away force drops with the loading rate, Canudas de Wit et al. 1995).
    prev = 0
    for s in starts:
        peak = F[prev:s + 1].max()
        assert abs(peak - Fs) <= 0.1 * Fs, peak
        prev = s
    # Periodic limit cycle: equal intervals between slips.
    periods = np.diff(t[starts])
    assert np.ptp(periods) <= 0.01 * periods.mean(), periods
    # In sliding the friction falls toward Coulomb level (Stribeck drop).
    assert F[starts[0]:starts[1]].min() < 0.9 * Fs


def test_library_reproduces_stick_slip_friction(stick_slip_solution):
    """lugre.simulate, driven by the reference's velocity, gives the reference's tau_F."""
    t, x, xd, z, F = stick_slip_solution
    lg = make(TABLE_I)
    z_lib, tau_lib = lg.simulate(t, xd, z0=0.0)
    err = np.max(np.abs(np.asarray(tau_lib) - F))
    assert err <= 0.01 * TABLE_I.Fs[0], err
    # and the peaks before slips (break-away) agree
    starts = _slip_starts(xd)
    tau_lib = np.asarray(tau_lib)
    for s in starts:
        lo = max(0, s - int(3.0 / H_DEFAULT))
        assert tau_lib[lo:s + 1].max() == pytest.approx(F[lo:s + 1].max(), abs=5e-3)


# ----------------------------------------------------------------------- presliding

def test_presliding_is_spring_like():
    """Below break-away, x(t) = 1e-6 sin(2 pi t) m: tau_F ~ sigma0 x (bristle spring)."""
    p = TABLE_I
    lg = make(p)
    A = 1e-6
    t = np.arange(30001) * H_DEFAULT
    x = A * np.sin(2 * np.pi * t)
    v = 2 * np.pi * A * np.cos(2 * np.pi * t)
    _, tau = lg.simulate(t, v, z0=0.0)
    tau = np.asarray(tau)
    amp = p.sigma0 * A  # 0.1 N, far below Fc = 1 N
    assert np.max(np.abs(tau)) < 0.15 * p.Fc[0]
    slope, intercept = np.polyfit(x, tau, 1)
    assert slope == pytest.approx(p.sigma0, rel=0.03)
    assert abs(intercept) < 0.05 * amp
    assert np.max(np.abs(tau - p.sigma0 * x)) < 0.1 * amp
    # and it matches the stiff reference closely
    _, tau_ref = ref.radau_lugre(p, lambda s: 2 * np.pi * A * np.cos(2 * np.pi * s), t)
    assert np.max(np.abs(tau - tau_ref)) < 0.005 * amp


# ---------------------------------------------------------------------- bad input

GOOD = dict(sigma0=1e5, sigma1=math.sqrt(1e5), Fv=(0.4, 0.3), Fc=(1.0, 1.2),
            Fs=(1.5, 1.6), vs=(0.001, 0.002))

BAD_PARAMS = []
for _name in ("sigma0", "sigma1"):
    for _bad in (0.0, -1.0, float("nan"), float("inf")):
        BAD_PARAMS.append((_name, _bad))
for _name in ("Fv", "Fc", "Fs", "vs"):
    for _bad in (0.0, -1.0, float("nan"), float("inf")):
        BAD_PARAMS.append((_name, _bad))  # scalar
        BAD_PARAMS.append((_name, (GOOD[_name][0], _bad)))  # negative side only
        BAD_PARAMS.append((_name, (_bad, GOOD[_name][1])))  # positive side only
    BAD_PARAMS.append((_name, (GOOD[_name][0],)))  # pair of the wrong length
    BAD_PARAMS.append((_name, (GOOD[_name][0], GOOD[_name][1], GOOD[_name][1])))


def test_good_parameters_accepted():
    apfc.LuGre(**GOOD)


@pytest.mark.parametrize("name,bad", BAD_PARAMS, ids=[f"{n}={b}" for n, b in BAD_PARAMS])
def test_bad_parameter_raises_naming_it(name, bad):
    kw = dict(GOOD)
    kw[name] = bad
    with pytest.raises(ValueError) as ei:
        apfc.LuGre(**kw)
    assert names(str(ei.value), name), str(ei.value)


@pytest.mark.parametrize("Fc,Fs", [
    ((1.0, 1.2), (1.0, 1.6)),   # Fs+ == Fc+
    ((1.0, 1.2), (0.9, 1.6)),   # Fs+ < Fc+
    ((1.0, 1.2), (1.5, 1.2)),   # Fs- == Fc-
    ((1.0, 1.2), (1.5, 1.1)),   # Fs- < Fc-
    (1.0, 1.0),                 # scalars, equal
    (1.0, 0.5),                 # scalars, Fs < Fc
])
def test_Fs_not_above_Fc_raises(Fc, Fs):
    kw = dict(GOOD, Fc=Fc, Fs=Fs)
    with pytest.raises(ValueError) as ei:
        apfc.LuGre(**kw)
    msg = str(ei.value)
    assert names(msg, "Fs") or names(msg, "Fc"), msg


@pytest.mark.parametrize("t,v,which", [
    ([0.0, 0.1, 0.1, 0.2], [0.0, 0.1, 0.2, 0.3], "t"),       # repeated time
    ([0.0, 0.2, 0.1, 0.3], [0.0, 0.1, 0.2, 0.3], "t"),       # decreasing
    ([0.0, float("nan"), 0.2], [0.0, 0.1, 0.2], "t"),        # NaN in t
    ([0.0, 0.1, 0.2], [0.0, float("nan"), 0.2], "v"),        # NaN in v
    ([0.0, 0.1, 0.2], [0.0, float("inf"), 0.2], "v"),        # inf in v
    ([0.0, 0.1, 0.2], [0.0, 0.1], "tv"),                     # length mismatch
    ([0.0, 0.1], [0.0, 0.1, 0.2], "tv"),
])
def test_simulate_bad_input_raises_naming_it(t, v, which):
    lg = apfc.LuGre(**GOOD)
    with pytest.raises(ValueError) as ei:
        lg.simulate(np.asarray(t), np.asarray(v))
    msg = str(ei.value)
    assert any(names(msg, w) for w in which), msg
