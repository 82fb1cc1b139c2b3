"""Tests of the reference trajectories (apfc.trajectory, docs/method.md §8).

The expectations are independent of the implementation: numerical derivatives and
integrals of the sampled arrays (numpy.gradient, scipy's cumulative trapezoid), and the
analytic figures of the raised-cosine profile written out here:

    move length D in Tm = T/2, Ta = accel_fraction * Tm,
    Vc = D / (Tm - Ta), A = 2 Vc / Ta            (speed gained over Ta is A Ta / 2 = Vc)
    jerk  = (pi A / Ta) sin(2 pi tau / Ta)       -> bound pi A / Ta
    snap  = (2 pi^2 A / Ta^2) cos(2 pi tau / Ta) -> bound 2 pi^2 A / Ta^2
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import cumulative_trapezoid

from apfc.trajectory import Reference, back_and_forth, peak_speed

START = np.array([0.3, -0.2, 0.01, 1.5])
AMPLITUDE = np.array([1.2, -0.8, 0.05, -2.0])  # both signs, a small (prismatic-like) one
T = 2.2
DT = 1e-3
FRACTION = 0.25


def figures(amplitude=AMPLITUDE, duration=T, accel_fraction=FRACTION):
    """Tm, Ta and per-joint |Vc|, A, jerk bound, snap bound."""
    Tm = duration / 2
    Ta = accel_fraction * Tm
    Vc = np.abs(amplitude) / (Tm - Ta)
    A = 2 * Vc / Ta
    return Tm, Ta, Vc, A, math.pi * A / Ta, 2 * math.pi**2 * A / Ta**2


@pytest.fixture(scope="module")
def ref():
    return back_and_forth(START, AMPLITUDE, duration=T, dt=DT, accel_fraction=FRACTION)


def index_of(time, dt=DT):
    return int(round(time / dt))


# ------------------------------------------------------------------ grid and basics


def test_grid_and_properties(ref):
    n_samples = index_of(T) + 1
    assert ref.t.shape == (n_samples,)
    assert ref.q.shape == ref.v.shape == ref.a.shape == (n_samples, 4)
    assert ref.n_joints == 4
    assert ref.t[0] == 0.0
    assert ref.duration == pytest.approx(T, rel=1e-15)
    assert ref.dt == pytest.approx(DT, rel=1e-12)
    np.testing.assert_allclose(np.diff(ref.t), DT, rtol=1e-9)


def test_arrays_are_read_only(ref):
    with pytest.raises(ValueError):
        ref.q[0, 0] = 1.0


# ------------------------------------------------------- closed form self-consistency


def test_velocity_is_derivative_of_position(ref):
    # numpy.gradient (edge_order=2) has error <= dt^2 sup|q'''| (one-sided ends; dt^2/6
    # inside); q''' is the jerk, bounded by pi A / Ta times |D|.
    *_, jerk, _ = figures()
    numeric = np.gradient(ref.q, DT, axis=0, edge_order=2)
    err = np.max(np.abs(numeric - ref.v), axis=0)
    assert np.all(err <= DT**2 * jerk + 1e-12)
    # and the interior is at the central-difference level dt^2/6 sup|q'''|
    err_inside = np.max(np.abs(numeric - ref.v)[1:-1], axis=0)
    assert np.all(err_inside <= DT**2 / 6 * jerk * (1 + 1e-6) + 1e-12)


def test_acceleration_is_derivative_of_velocity(ref):
    *_, snap = figures()
    numeric = np.gradient(ref.v, DT, axis=0, edge_order=2)
    err = np.max(np.abs(numeric - ref.a), axis=0)
    assert np.all(err <= DT**2 * snap + 1e-10)


def test_integrals_recover_velocity_and_position(ref):
    # trapezoid error <= t dt^2 / 12 sup|f''|: for v from a, f'' = snap; for q from v, jerk
    *_, jerk, snap = figures()
    v_int = cumulative_trapezoid(ref.a, ref.t, axis=0, initial=0.0)
    q_int = START + cumulative_trapezoid(ref.v, ref.t, axis=0, initial=0.0)
    assert np.all(np.max(np.abs(v_int - ref.v), axis=0) <= T * DT**2 / 12 * snap + 1e-12)
    assert np.all(np.max(np.abs(q_int - ref.q), axis=0) <= T * DT**2 / 12 * jerk + 1e-12)


def test_endpoints_and_turnaround(ref):
    half = index_of(T / 2)
    assert ref.t[half] == pytest.approx(T / 2, abs=1e-15)
    np.testing.assert_allclose(ref.q[0], START, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ref.q[half], START + AMPLITUDE, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ref.q[-1], START, rtol=0, atol=1e-14)
    for k in (0, half, -1):
        np.testing.assert_allclose(ref.v[k], 0.0, rtol=0, atol=1e-14)
        np.testing.assert_allclose(ref.a[k], 0.0, rtol=0, atol=1e-14)


def test_position_stays_between_start_and_target(ref):
    low = np.minimum(START, START + AMPLITUDE) - 1e-14
    high = np.maximum(START, START + AMPLITUDE) + 1e-14
    assert np.all((ref.q >= low) & (ref.q <= high))


# ------------------------------------------------------------------------ phases


def test_both_directions_with_all_phases(ref):
    Tm, Ta, Vc, A, *_ = figures()
    tau = np.where(ref.t <= Tm, ref.t, ref.t - Tm)
    first = ref.t <= Tm
    for j in range(4):
        d = np.sign(AMPLITUDE[j])
        for half, direction in ((first, d), (~first, -d)):
            v = ref.v[half, j] * direction  # > 0 when moving the way this half goes
            a = ref.a[half, j] * direction
            tt = tau[half]
            accel = (tt > 0) & (tt < Ta)
            cruise = (tt >= Ta + DT / 2) & (tt <= Tm - Ta - DT / 2)
            decel = (tt > Tm - Ta) & (tt < Tm)
            assert accel.sum() > 100 and cruise.sum() > 100 and decel.sum() > 100
            # one direction of motion per half, zero only at its ends
            assert np.all(v[(tt > 0) & (tt < Tm)] > 0)
            # constant velocity |v| = Vc in the cruise
            np.testing.assert_allclose(v[cruise], Vc[j], rtol=0, atol=1e-12)
            np.testing.assert_allclose(a[cruise], 0.0, rtol=0, atol=1e-12)
            # speeding up, then slowing down
            assert np.all(a[accel] > 0)
            assert np.all(a[decel] < 0)
            assert np.all(np.diff(v[accel]) > 0)
            assert np.all(np.diff(v[decel]) < 0)


def test_peak_acceleration_is_the_raised_cosine_amplitude(ref):
    _, Ta, _, A, *_ = figures()
    peak = np.max(np.abs(ref.a), axis=0)
    # the peak of A sin^2(pi tau / Ta) at Ta/2 is within dt/2 of a sample
    assert np.all(peak <= A * (1 + 1e-12))
    assert np.all(peak >= A * (1 + math.cos(math.pi * DT / Ta)) / 2 * (1 - 1e-12))


def test_peak_acceleration_on_grid_is_exact():
    # T = 2, Ta = 0.25, Ta / 2 = 0.125 s is a sample: the peak is hit exactly
    amplitude = np.array([1.0, -0.3])
    ref = back_and_forth([0.0, 0.0], amplitude, duration=2.0, dt=1e-3)
    *_, A, _, _ = figures(amplitude, duration=2.0)
    np.testing.assert_allclose(np.max(np.abs(ref.a), axis=0), A, rtol=1e-12)
    np.testing.assert_allclose(ref.a[125], A * np.sign(amplitude), rtol=1e-12)


def test_peak_speed_is_cruise_speed(ref):
    *_, Vc, _, _, _ = figures()
    np.testing.assert_allclose(peak_speed(ref), Vc, rtol=1e-12)


def test_acceleration_is_continuous_with_bounded_jerk(ref):
    *_, jerk, _ = figures()
    steps = np.max(np.abs(np.diff(ref.a, axis=0)), axis=0) / DT
    assert np.all(steps <= jerk * (1 + 1e-9))
    # and the bound is nearly reached (the jerk peak is not a sample)
    assert np.all(steps >= 0.99 * jerk)


def test_jerk_is_continuous(ref):
    # the jerk is 0 at every phase boundary, so its sampled version has no jumps:
    # consecutive jerk steps are O(dt) with bound dt * sup|snap|
    *_, snap = figures()
    jerk = np.diff(ref.a, axis=0) / DT
    assert np.all(np.max(np.abs(np.diff(jerk, axis=0)), axis=0) <= DT * snap * (1 + 1e-6))


@pytest.mark.parametrize("fraction", [0.05, 0.4, 0.5])
def test_other_accel_fractions(fraction):
    amplitude = np.array([0.7])
    ref = back_and_forth([0.0], amplitude, duration=T, dt=DT, accel_fraction=fraction)
    Tm, Ta, Vc, A, jerk, _ = figures(amplitude, accel_fraction=fraction)
    assert ref.q[index_of(Tm), 0] == pytest.approx(0.7, abs=1e-14)
    assert ref.q[-1, 0] == pytest.approx(0.0, abs=1e-14)
    np.testing.assert_allclose(peak_speed(ref), Vc, rtol=1e-12)
    assert np.max(np.abs(ref.a)) <= A[0] * (1 + 1e-12)
    assert np.max(np.abs(np.diff(ref.a[:, 0]))) / DT <= jerk[0] * (1 + 1e-9)
    numeric = np.gradient(ref.q, DT, axis=0, edge_order=2)
    assert np.max(np.abs(numeric - ref.v)) <= DT**2 * jerk[0] + 1e-12


def test_zero_amplitude_joint_stays_at_rest():
    ref = back_and_forth([0.4, -1.0], [0.0, 1.0])
    np.testing.assert_array_equal(ref.q[:, 0], 0.4)
    np.testing.assert_array_equal(np.abs(ref.v[:, 0]), 0.0)
    np.testing.assert_array_equal(np.abs(ref.a[:, 0]), 0.0)
    assert peak_speed(ref)[0] == 0.0


def test_odd_number_of_steps():
    # dt = 0.2 s / 11: the turnaround is not a sample, the profile is still rest to rest
    ref = back_and_forth([0.0], [1.0], duration=2.2, dt=0.2)
    assert len(ref) == 12
    assert ref.q[-1, 0] == pytest.approx(0.0, abs=1e-14)
    assert ref.v[0, 0] == 0.0 and abs(ref.v[-1, 0]) <= 1e-14


# ------------------------------------------------------------------------------ CSV


def test_csv_round_trip(ref, tmp_path):
    path = tmp_path / "ref.csv"
    ref.to_csv(path)
    header = path.read_text().splitlines()[0]
    assert header == "t,q0,q1,q2,q3,v0,v1,v2,v3,a0,a1,a2,a3"
    back = Reference.from_csv(path)
    for name in ("t", "q", "v", "a"):
        np.testing.assert_allclose(
            getattr(back, name), getattr(ref, name), rtol=0, atol=1e-12, err_msg=name
        )
    assert back.dt == pytest.approx(ref.dt, rel=1e-12)
    # and a str path, with the expected dt
    again = Reference.from_csv(str(path), dt=DT)
    np.testing.assert_array_equal(again.q, ref.q)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=30),
       st.integers(1, 3))
def test_csv_is_written_as_reprs_and_read_back_exactly_by_both_readers(values, joints):
    """to_csv writes each number's repr (the bytes a row-by-row join of reprs gives), and
    both readers (numpy's for the plain files to_csv writes, the csv module's for any other)
    give exactly those numbers, tiny and huge ones included."""
    import tempfile
    from pathlib import Path

    from apfc import trajectory

    n = len(values)
    t = np.arange(n) * 1e-3
    q = np.resize(np.array(values), (n, joints))
    reference = Reference(t, q, np.roll(q, 1, axis=0), -q)
    table = np.column_stack([t, q, np.roll(q, 1, axis=0), -q])
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "r.csv"
        reference.to_csv(path)
        data = path.read_bytes()
    expected = ",".join(reference.column_names()) + "\n" + "".join(
        ",".join(map(repr, row)) + "\n" for row in table.tolist())
    assert data == expected.encode()
    header, fast = trajectory._plain_table(data)
    rows = [(k + 2, line.split(",")) for k, line in enumerate(data.decode().splitlines()[1:])]
    slow = trajectory._parse_cells("r.csv", header, rows)
    assert header == reference.column_names()
    np.testing.assert_array_equal(fast, table)
    np.testing.assert_array_equal(slow, table)


@pytest.mark.parametrize("text", [
    "t,q0\n0,1\n\n0.001,2\n0.002,4\n",            # a blank line (skipped)
    "t, q0\n0, 1\n0.001, 2\n0.002, 4\n",          # spaces after the commas
    "t,q0\r\n0,1\r\n0.001,2\r\n0.002,4\r\n",     # CRLF
    '"t","q0"\n0,"1"\n0.001,2\n0.002,4\n',       # quotes
])
def test_csv_files_the_plain_reader_declines_are_read_by_the_csv_module(tmp_path, text):
    from apfc import trajectory

    path = tmp_path / "r.csv"
    path.write_bytes(text.encode())
    assert trajectory._plain_table(text.encode()) is None
    back = Reference.from_csv(path)
    np.testing.assert_array_equal(back.t, [0.0, 0.001, 0.002])
    np.testing.assert_array_equal(back.q[:, 0], [1.0, 2.0, 4.0])


def test_csv_columns_by_name_any_order(ref, tmp_path):
    path = tmp_path / "shuffled.csv"
    n = ref.n_joints
    names = ["a0", " t", "q1 ", "v1", "q0", "a1", "v0"]
    table = {"t": ref.t}
    for kind in "qva":
        for j in range(2):
            table[f"{kind}{j}"] = getattr(ref, kind)[:, j]
    assert n >= 2
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for k in range(len(ref)):
            f.write(",".join(repr(float(table[c.strip()][k])) for c in names) + "\n")
    back = Reference.from_csv(path)
    np.testing.assert_array_equal(back.q, ref.q[:, :2])
    np.testing.assert_array_equal(back.v, ref.v[:, :2])
    np.testing.assert_array_equal(back.a, ref.a[:, :2])


def write_q_only(path, t, q):
    with open(path, "w") as f:
        f.write("t," + ",".join(f"q{j}" for j in range(q.shape[1])) + "\n")
        for k in range(t.size):
            f.write(",".join(repr(float(x)) for x in (t[k], *q[k])) + "\n")


def test_csv_positions_only_are_differentiated(ref, tmp_path):
    # v = gradient(q), a = gradient(v): v within dt^2 sup|jerk|; a is a difference of
    # differences, leading error dt^2/3 q'''' inside (a step-2dt second difference) and
    # larger at the one-sided ends: within 2 dt^2 sup|snap|, and second order in dt.
    *_, jerk, snap = figures()
    path = tmp_path / "q_only.csv"
    write_q_only(path, ref.t, ref.q)
    back = Reference.from_csv(path)
    np.testing.assert_array_equal(back.q, ref.q)
    err_v = np.max(np.abs(back.v - ref.v), axis=0)
    err_a = np.max(np.abs(back.a - ref.a), axis=0)
    assert np.all(err_v <= DT**2 * jerk + 1e-12)
    assert np.all(err_a <= 2 * DT**2 * snap + 1e-9)

    coarse = back_and_forth(START, AMPLITUDE, duration=T, dt=2 * DT)
    write_q_only(path, coarse.t, coarse.q)
    err_a_coarse = np.max(np.abs(Reference.from_csv(path).a - coarse.a), axis=0)
    assert np.all((err_a_coarse / err_a > 3.5) & (err_a_coarse / err_a < 4.5))


# ---------------------------------------------------------------------- bad input


def valid_arrays(n_samples=5, n=2):
    t = np.arange(n_samples) * 0.01
    q = np.zeros((n_samples, n))
    return t, q, q.copy(), q.copy()


@pytest.mark.parametrize("name", ["q", "v", "a"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_constructor_rejects_non_finite(name, bad):
    arrays = dict(zip("tqva", valid_arrays()))
    arrays[name][3, 1] = bad
    arrays[name][4, 0] = bad  # a later one: the first is reported
    with pytest.raises(ValueError, match=rf"^{name}\[3, 1\] \(sample 3, joint 1\) is not finite"):
        Reference(**arrays)


def test_constructor_rejects_non_finite_time():
    t, q, v, a = valid_arrays()
    t[2] = np.nan
    with pytest.raises(ValueError, match=r"t\[2\] is not finite"):
        Reference(t, q, v, a)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda t: t.__setitem__(3, 0.031), r"t\[3\] is not uniformly spaced"),
        (lambda t: t.__setitem__(3, t[2]), r"t\[3\] is not strictly increasing"),
        (lambda t: t.__setitem__(slice(None), t[::-1].copy()), r"t\[1\] is not strictly increasing"),
        (lambda t: t.__iadd__(1.0), r"t\[0\] must be 0"),
        (lambda t: t.__setitem__(4, 0.04 * (1 + 1e-7)), r"t\[4\] is not uniformly spaced"),
    ],
)
def test_constructor_rejects_bad_time_grid(change, message):
    t, q, v, a = valid_arrays()
    change(t)
    with pytest.raises(ValueError, match=message):
        Reference(t, q, v, a)


def test_constructor_accepts_rounding_level_spacing_error():
    t, q, v, a = valid_arrays()
    t[4] *= 1 + 1e-12
    assert Reference(t, q, v, a).dt == pytest.approx(0.01)


@pytest.mark.parametrize(
    "shapes, message",
    [
        (((5,), (5, 2), (5, 2), (5,)), r"a must have shape \(N, n\) = \(5, n\)"),
        (((5,), (4, 2), (5, 2), (5, 2)), r"q must have shape \(N, n\) = \(5, n\)"),
        (((5,), (5, 2), (5, 3), (5, 2)), r"v has 3 joints \(columns\) but q has 2"),
        (((5,), (5, 0), (5, 0), (5, 0)), r"q must have shape .* with n >= 1"),
        (((5, 1), (5, 2), (5, 2), (5, 2)), r"t must be one-dimensional"),
        (((1,), (1, 2), (1, 2), (1, 2)), r"t must have at least 2 samples"),
    ],
)
def test_constructor_rejects_bad_shapes(shapes, message):
    t = np.arange(shapes[0][0]) * 0.01
    if len(shapes[0]) == 2:
        t = np.tile(t[:, None], (1, shapes[0][1]))
    q, v, a = (np.zeros(s) for s in shapes[1:])
    with pytest.raises(ValueError, match=message):
        Reference(t, q, v, a)


def test_constructor_rejects_non_numeric():
    t, q, v, a = valid_arrays()
    with pytest.raises(ValueError, match=r"q must be an array of numbers"):
        Reference(t, [["x", "y"]] * 5, v, a)


GOOD_HEADER = "t,q0,v0,a0"


@pytest.mark.parametrize(
    "text, message",
    [
        ("", r"is empty"),
        ("\n\n", r"is empty"),
        ("t,q0\n", r"has a header but no data rows"),
        ("time,q0\n0,1\n0.1,1\n", r"unknown column 'time'"),
        ("q0,v0,a0\n0,1,2\n1,1,2\n", r"missing column 't'"),
        ("t,v0,a0\n0,1,2\n1,1,2\n", r"missing position columns q0"),
        ("t,q0,q2\n0,1,2\n1,1,2\n", r"missing column\(s\) q1"),
        ("t,q0,v0\n0,1,2\n1,1,2\n", r"has v columns but no a columns"),
        ("t,q0,v0,v1,a0,a1\n0,1,2,3,4,5\n1,1,2,3,4,5\n", r"column\(s\) v1 without matching q columns"),
        ("t,q0,q0\n0,1,2\n1,1,2\n", r"column 'q0' appears twice"),
        ("t,t,q0\n0,0,2\n1,1,2\n", r"column 't' appears twice"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,zero,0\n", r"line 3, column 'v0': 'zero' is not a number"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,,0\n", r"line 3, column 'v0': '' is not a number"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,0,nan\n", r"line 3, column 'a0': 'nan' is not finite"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,inf,0,0\n", r"line 3, column 'q0': 'inf' is not finite"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,0\n", r"line 3: 3 cells, the header has 4"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,0,0\n0.25,0,0,0\n0.3,0,0,0\n", r"line 4: t is not uniformly spaced"),
        (GOOD_HEADER + "\n0,0,0,0\n0.1,0,0,0\n0.1,0,0,0\n", r"line 4: t is not strictly increasing"),
        (GOOD_HEADER + "\n0.5,0,0,0\n0.6,0,0,0\n", r"line 2: t must be 0"),
        (GOOD_HEADER + "\n0,0,0,0\n", r"has 1 data row; at least 2 are needed"),
        ("t,q0\n0,0\n0.1,0\n", r"only t and q columns and 2 data rows; at least 3"),
    ],
)
def test_from_csv_rejects_malformed(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        Reference.from_csv(path)
    assert "bad.csv" in str(info.value)


def test_from_csv_missing_file(tmp_path):
    with pytest.raises(ValueError, match=r"cannot read reference CSV .*nowhere\.csv"):
        Reference.from_csv(tmp_path / "nowhere.csv")


def test_from_csv_directory(tmp_path):
    with pytest.raises(ValueError, match=r"cannot read reference CSV"):
        Reference.from_csv(tmp_path)


def test_from_csv_wrong_dt(ref, tmp_path):
    path = tmp_path / "ref.csv"
    ref.to_csv(path)
    with pytest.raises(ValueError, match=r"ref\.csv' has sample step .* expected dt = 0\.002"):
        Reference.from_csv(path, dt=2e-3)
    with pytest.raises(ValueError, match=r"dt must be positive and finite"):
        Reference.from_csv(path, dt=-1.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(start=[0.0, np.nan], amplitude=[1.0, 1.0]), r"start\[1\] is not finite"),
        (dict(start=[0.0, 0.0], amplitude=[np.inf, 1.0]), r"amplitude\[0\] is not finite"),
        (dict(start=[0.0, 0.0], amplitude=[1.0]), r"amplitude has 1 entries, expected 2"),
        (dict(start=[], amplitude=[]), r"start must have at least one joint"),
        (dict(start=[[0.0]], amplitude=[[1.0]]), r"start must be one-dimensional"),
        (dict(start=["a"], amplitude=[1.0]), r"start must be a vector of numbers"),
        (dict(duration=0.0), r"duration must be positive and finite, got 0.0"),
        (dict(duration=-2.2), r"duration must be positive and finite"),
        (dict(duration=np.nan), r"duration must be positive and finite"),
        (dict(duration="2.2"), r"duration must be a number"),
        (dict(dt=0.0), r"dt must be positive and finite"),
        (dict(dt=-1e-3), r"dt must be positive and finite"),
        (dict(dt=np.inf), r"dt must be positive and finite"),
        (dict(dt=3e-3), r"dt = 0.003 does not divide duration = 2.2"),
        (dict(dt=1e-3 * (1 + 1e-6)), r"does not divide duration"),
        (dict(dt=5.0), r"does not divide duration"),
        (dict(accel_fraction=0.0), r"accel_fraction must be in \(0, 0.5\], got 0.0"),
        (dict(accel_fraction=0.51), r"accel_fraction must be in \(0, 0.5\]"),
        (dict(accel_fraction=-0.1), r"accel_fraction must be in \(0, 0.5\]"),
        (dict(accel_fraction=np.nan), r"accel_fraction must be in \(0, 0.5\]"),
    ],
)
def test_back_and_forth_rejects_bad_parameters(kwargs, message):
    args = dict(start=[0.0, 0.0], amplitude=[1.0, 1.0])
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        back_and_forth(**args)


def test_back_and_forth_accepts_rounding_level_dt():
    ref = back_and_forth([0.0], [1.0], duration=2.2, dt=1e-3 * (1 + 1e-13))
    assert len(ref) == 2201


def test_peak_speed_rejects_non_reference():
    with pytest.raises(ValueError, match=r"reference must be a Reference, got ndarray"):
        peak_speed(np.zeros((3, 2)))


def test_repeated_reference_is_the_tiled_cycle_and_tiles_only_when_read():
    """Reference.repeated(k): t = 0, dt, ..., k T; q, v, a the cycle's rows k times, the
    last sample once (numpy's tile of the rows, written here independently); nothing is
    tiled until t, q, v or a are read, and one_cycle_rows() is the first cycle as tiled."""
    cycle = back_and_forth([0.1, -0.4], [0.6, -0.3], duration=0.5, dt=1e-3)
    k, n = 7, cycle.n_samples - 1
    repeated = cycle.repeated(k)
    assert repeated._tiled is None
    assert (len(repeated), repeated.n_joints) == (k * n + 1, 2)
    assert repeated.duration == pytest.approx(k * 0.5, rel=1e-12)
    first = repeated.one_cycle_rows()
    assert repeated._tiled is None  # still not tiled
    for name in ("q", "v", "a"):
        rows = getattr(cycle, name)
        expected = np.concatenate([rows[:-1]] * k + [rows[-1:]])
        np.testing.assert_array_equal(getattr(repeated, name), expected)
        np.testing.assert_array_equal(first["qva".index(name)], expected[:n + 1])
    np.testing.assert_allclose(repeated.t, np.arange(k * n + 1) * 1e-3, rtol=0, atol=1e-12)
    assert repeated.duration == repeated.t[-1] and repeated.dt == pytest.approx(1e-3)
    assert not repeated.q.flags.writeable
    assert cycle.repeated(1) is cycle
    with pytest.raises(ValueError, match="positive integer"):
        cycle.repeated(0)
