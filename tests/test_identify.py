"""Identification: the Stribeck fit and the payload least squares against exact data and
numpy, the whole pipeline on a noise-free synthetic log, and bad logs refused with one
line and nothing written."""

import numpy as np
import pytest

from apfc import Scenario
from apfc.cli import main
from apfc.errors import LogError
from apfc.friction import LuGre
from apfc.identify import identify, payload_least_squares, stribeck
from apfc.identify.fit import run_error, segment_mean
from apfc.identify.excitation import design
from apfc.logs import JointLog, write_log
from apfc.scenario.shipped import PAPER_SCARA


@pytest.mark.parametrize("sign", [1, -1])
def test_stribeck_fit_recovers_exact_parameters(sign):
    true = np.array([0.6, 0.9, 0.05, 0.4])
    v = sign * np.geomspace(0.015, 1.3, 8)
    params, errors, rms = stribeck.fit(v, stribeck.torque(v, true))
    np.testing.assert_allclose(params, true, rtol=1e-6)
    assert rms < 1e-9


def test_stribeck_curve_is_the_lugre_static_curve():
    lugre = LuGre(1e4, 300.0, (0.4, 0.44), (0.6, 0.66), (0.9, 0.99), (0.05, 0.06))
    v = np.concatenate([-np.geomspace(1e-3, 2, 30), np.geomspace(1e-3, 2, 30)])
    ours = np.where(v > 0, stribeck.torque(v, [0.6, 0.9, 0.05, 0.4]),
                    stribeck.torque(v, [0.66, 0.99, 0.06, 0.44]))
    np.testing.assert_allclose(ours, lugre.static_torque(v), rtol=1e-12)


def test_stribeck_jacobian_matches_finite_differences():
    params = np.array([0.6, 0.9, 0.05, 0.4])
    v = np.geomspace(0.01, 1.0, 7)
    step = 1e-7
    numeric = np.column_stack([(stribeck.torque(v, params + step * e) -
                                stribeck.torque(v, params - step * e)) / (2 * step)
                               for e in np.eye(4)])
    np.testing.assert_allclose(stribeck.jacobian(v, params), numeric, rtol=1e-6, atol=1e-9)


def test_payload_least_squares_equals_numpy_lstsq():
    rng = np.random.default_rng(11)
    Y = rng.normal(size=(300, 2)) * [3.0, 0.05]
    target = Y @ [2.34, 0.0243] + 0.01 * rng.normal(size=300)
    w = rng.uniform(0.5, 2.0, size=300)
    x, errors = payload_least_squares(Y, target, w)
    expected, residual, *_ = np.linalg.lstsq(Y * w[:, None], target * w, rcond=None)
    np.testing.assert_allclose(x, expected, rtol=1e-12)
    A = Y * w[:, None]
    s2 = residual[0] / (300 - 2)
    np.testing.assert_allclose(errors, np.sqrt(np.diag(np.linalg.inv(A.T @ A)) * s2), rtol=1e-9)


def newey_west_error(x, bandwidth=None):
    """numpy's reference for run_error: sqrt of the Bartlett-kernel long-run variance
    gamma_0 + 2 sum_j (1 - j/(b + 1)) gamma_j over N, at the bandwidth b that arch's
    Newey-West (1994) rule picks (or the one given)."""
    from arch.covariance.kernel import Bartlett

    x = np.asarray(x, dtype=float) - np.mean(x)
    b = Bartlett(x, force_int=False).bandwidth if bandwidth is None else bandwidth
    n = len(x)
    # every lag j < b + 1 (where the weight 1 - j/(b + 1) is positive)
    gamma = [x[j:] @ x[:n - j] / n for j in range(int(np.ceil(b + 1)))]
    long_run = gamma[0] + 2 * sum((1 - j / (b + 1)) * gamma[j] for j in range(1, len(gamma)))
    return float(np.sqrt(max(long_run, 0.0) / n))


def test_run_error_is_the_newey_west_error_of_statsmodels():
    """On AR(1) noise (phi 0.8): run_error equals numpy's Bartlett sum at arch's automatic
    bandwidth, and statsmodels' HAC standard error of a mean (OLS on a constant,
    cov_type="HAC") at the same, integer, bandwidth."""
    import statsmodels.api as sm
    from arch.covariance.kernel import Bartlett

    rng = np.random.default_rng(7)
    e = rng.normal(size=3000)
    x = np.empty_like(e)
    x[0] = e[0]
    for k in range(1, len(e)):
        x[k] = 0.8 * x[k - 1] + e[k]
    series = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    assert run_error(series, 0.0, 0.0) == pytest.approx(newey_west_error(x), rel=1e-9)
    lags = int(np.floor(Bartlett(x - x.mean(), force_int=False).bandwidth))
    ols = sm.OLS(x, np.ones(len(x))).fit(cov_type="HAC", cov_kwds={"maxlags": lags})
    assert newey_west_error(x, lags) == pytest.approx(float(ols.bse[0]), rel=1e-9)


def test_run_error_covers_correlated_noise():
    """Over 300 AR(1) runs (phi 0.9, 1500 samples: a long-run variance 100 times the white
    one), the mean is within 3 run_error of 0 in at least 98 % of runs; the white-noise
    standard error std/sqrt(N) would cover it far less often."""
    rng = np.random.default_rng(3)
    inside, inside_white = 0, 0
    for _ in range(300):
        e = rng.normal(size=1500)
        x = np.empty_like(e)
        x[0] = e[0] / np.sqrt(1 - 0.81)
        for k in range(1, len(e)):
            x[k] = 0.9 * x[k - 1] + e[k]
        series = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
        inside += abs(x.mean()) <= 3 * run_error(series, 0.0, 0.0)
        inside_white += abs(x.mean()) <= 3 * x.std(ddof=1) / np.sqrt(len(x))
    assert inside >= 0.98 * 300
    assert inside_white < 0.8 * 300


@pytest.fixture(scope="module")
def scara():
    return Scenario.from_toml(PAPER_SCARA)


_LOGS: dict = {}


def _synthetic_log(scenario, stride=10, mass=2.34, inertia=0.0243, held=False):
    """The excitation motion with the exact torque of the model: Y_R + m Y_m + I Y_I plus
    the true static friction curve (no dynamics simulated, no noise), at every `stride`-th
    sample of the reference. held: each sample's effort is the model at the middle of the
    interval to the next sample (a torque held over it, as a driver applies a command),
    from the reference's own sample there (stride even).

    Made once per scenario object and arguments (ten tests here use the same log, each
    1.5 s of CPU to make: the 220 s design and its regressors); every call gets its own
    copy of the arrays. The entry keeps the scenario, so that its id is not reused."""
    key = (id(scenario), stride, mass, inertia, held)
    if key not in _LOGS:
        _LOGS[key] = (scenario, _make_synthetic_log(scenario, stride, mass, inertia, held))
    log = _LOGS[key][1]
    return JointLog(log.joint_names, *(x.copy() for x in (log.t, log.position, log.velocity,
                                                           log.effort)))


def _make_synthetic_log(scenario, stride, mass, inertia, held):
    reference = design(scenario).reference
    robot = scenario.robot_model()
    friction = scenario.friction_models()
    at = slice(stride // 2, None, stride) if held else slice(None, None, stride)
    t, q, v = (x[::stride] for x in (reference.t, reference.q, reference.v))
    q_e, v_e, a_e = (x[at][:len(t)] for x in (reference.q, reference.v, reference.a))
    t, q, v = t[:len(q_e)], q[:len(q_e)], v[:len(q_e)]
    tau = np.empty_like(q)
    for k in range(len(t)):
        Y = robot.regressors(q_e[k], v_e[k], v_e[k], a_e[k])
        tau[k] = Y.Y_R + mass * Y.Y_m + inertia * Y.Y_I
    for j, lugre in enumerate(friction):
        tau[:, j] += lugre.static_torque(v_e[:, j])
    return JointLog(tuple(robot.joint_names), t, q, v, tau)


def _worst_relative_error(ident, scenario, mass=2.34, inertia=0.0243) -> float:
    errors = [ident.mass / mass - 1, ident.inertia / inertia - 1]
    for j, spec in enumerate(scenario.friction):
        for d in (0, 1):
            errors += [ident.friction[j, d, k] / getattr(spec, name)[d] - 1
                       for k, name in enumerate(stribeck.NAMES)]
    return float(np.max(np.abs(errors)))


def test_identify_recovers_a_noise_free_synthetic_log(scara):
    """Every parameter to 1e-6 from the model's own torque at 500 Hz, with the filter off
    (cutoff 0: the zero-phase low-pass is for noise; on a friction curve it is not exact,
    filter(tau_F(v)) != tau_F(filter(v)) near reversals and in the Stribeck dip, which
    limits a noise-free fit at 8 Hz to about 1e-4; docs/identification.md)."""
    log = _synthetic_log(scara, stride=2)
    ident = identify(log, scara.robot_model(), cutoff=0, effort_held=False)
    assert _worst_relative_error(ident, scara) < 1e-6
    assert ident.mass == pytest.approx(2.34, rel=1e-6)
    assert ident.inertia == pytest.approx(0.0243, rel=1e-6)
    for j, spec in enumerate(scara.friction):
        for d in (0, 1):
            for k, name in enumerate(stribeck.NAMES):
                true = getattr(spec, name)[d]
                assert ident.friction[j, d, k] == pytest.approx(true, rel=1e-6), \
                    (spec.joint, d, name)


def test_identify_evaluates_a_held_effort_at_the_interval_middle(scara):
    """A log whose effort is held over each interval (the model at its middle): recovered
    to 1e-6 with effort_held (the default), and not when the effort is taken as sampled."""
    log = _synthetic_log(scara, stride=2, held=True)
    held = identify(log, scara.robot_model(), cutoff=0)
    assert _worst_relative_error(held, scara) < 1e-6
    sampled = identify(log, scara.robot_model(), cutoff=0, effort_held=False)
    assert _worst_relative_error(sampled, scara) > 1e-4


def test_too_short_log_and_no_steady_segment(scara, tmp_path):
    log = _synthetic_log(scara)
    short = JointLog(log.joint_names, log.t[:150], log.position[:150], log.velocity[:150],
                     log.effort[:150])
    with pytest.raises(LogError, match="lasts .* at least"):
        identify(short, scara.robot_model())
    # The payload segment alone: every joint moves at once, no steady runs.
    tail = slice(-1800, None)
    moving = JointLog(log.joint_names, log.t[tail], log.position[tail], log.velocity[tail],
                      log.effort[tail])
    with pytest.raises(LogError, match="no steady-velocity segment for joint joint1"):
        identify(moving, scara.robot_model())


@pytest.mark.parametrize("case", ["short", "nan", "garbage", "no_segment"])
def test_identify_command_refuses_bad_logs_and_writes_nothing(scara, tmp_path, capsys, case):
    log = _synthetic_log(scara, stride=10)
    if case == "short":
        path = write_log(tmp_path / "log.csv", JointLog(
            log.joint_names, log.t[:50], log.position[:50], log.velocity[:50], log.effort[:50]))
    elif case == "nan":
        effort = log.effort.copy()
        effort[100, 2] = np.nan
        path = tmp_path / "log.csv"
        write_log(path, JointLog(log.joint_names, log.t, log.position, log.velocity,
                                 log.effort))
        text = path.read_text().splitlines()
        cells = text[101].split(",")
        cells[-1] = "nan"
        text[101] = ",".join(cells)
        path.write_text("\n".join(text) + "\n")
    elif case == "garbage":
        path = tmp_path / "log.mcap"
        path.write_bytes(b"\x89MCAP0\r\n" + bytes(500))
    else:
        tail = slice(-1200, None)
        path = write_log(tmp_path / "log.db3", JointLog(
            log.joint_names, log.t[tail], log.position[tail], log.velocity[tail],
            log.effort[tail]))
    out = tmp_path / "identified.toml"
    figure = tmp_path / "f.png"
    assert main(["identify", str(path), "--scenario", str(PAPER_SCARA), "-o", str(out),
                 "--figure", str(figure)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and str(path) in err
    assert not out.exists() and not figure.exists()


def test_init_from_identified_values(scara, tmp_path, capsys):
    """apfc init --friction: the identified friction and payload replace the placeholders,
    D_FM = max over directions (Fs + 3 SE(Fs)) per joint, sigma0/sigma1 stay PLACEHOLDER."""
    import tomllib

    log = write_log(tmp_path / "log.csv", _synthetic_log(scara))
    identified = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--scenario", str(PAPER_SCARA), "-o", str(identified)]) == 0
    out = tmp_path / "scara.toml"
    assert main(["init", "--robot", "scara", "--friction", str(identified), "-o", str(out)]) == 0
    document = tomllib.loads(identified.read_text())
    scenario = Scenario.from_toml(out)
    errors = {e["joint"]: e for e in document["identification"]["friction_errors"]}
    by_joint = {f["joint"]: f for f in document["friction"]}
    D_FM = np.atleast_1d(scenario.controllers.adaptive.D_FM)
    for i, spec in enumerate(scenario.friction):
        table = by_joint[spec.joint]
        assert list(spec.Fc) == pytest.approx(table["Fc"], rel=1e-3)
        assert list(spec.Fv) == pytest.approx(table["Fv"], rel=1e-3)
        expected = max(np.array(table["Fs"]) + 3 * np.array(errors[spec.joint]["Fs_error"]))
        assert D_FM[i] == pytest.approx(expected, rel=1e-3)
    assert scenario.payload.mass == pytest.approx(document["payload"]["mass"], rel=1e-3)
    text = out.read_text()
    friction_lines = [line for line in text.splitlines() if line.startswith(("Fc =", "Fs ="))]
    assert friction_lines and not any("PLACEHOLDER" in line for line in friction_lines)
    assert all("PLACEHOLDER" in line for line in text.splitlines() if line.startswith("sigma0"))


def test_segment_mean_sees_every_sample_not_the_regressor_samples():
    """A torque that alternates +-5 N m from one sample to the next (a coarse-sensing PID's
    swing) about 0.7 N m: the segment's level is 0.7, exactly the numpy mean of every
    sample, although the regressor samples ks (every 50th, all even) all see +5."""
    k0, k1 = 1000, 1600
    k = np.arange(2000)
    y_R_all = 0.01 * np.sin(k / 300.0)  # the arm's slow part
    tau = 0.7 + y_R_all + 5.0 * np.where(k % 2 == 0, 1.0, -1.0)
    ks = np.arange(k0, k1, 50)
    level, error, _ = segment_mean(tau, ks, y_R_all[ks], k0, k1)
    # Y_R between its samples by the cubic spline: the slow sine's own values, to 1e-6 with
    # the last 49 samples extrapolated past ks[-1] = 1550 (linear interpolation: 1e-4)
    expected = np.mean(tau[k0:k1] - y_R_all[k0:k1])
    assert level == pytest.approx(expected, abs=1e-6)
    assert level == pytest.approx(0.7, abs=1e-6)
    assert np.mean(tau[ks] - y_R_all[ks]) == pytest.approx(5.7)  # what the sparse mean saw
    # the HAC error of that mean: the alternation cancels in it (a long-run variance of
    # 0, which the Bartlett kernel approaches as 25 / (bandwidth + 1)), a tenth of what a
    # white-noise standard error of +-5 N m would say
    assert error == pytest.approx(max(newey_west_error(tau[k0:k1] - y_R_all[k0:k1]),
                                      1e-6 * 0.7), rel=1e-3, abs=1e-7)
    assert error < 0.1 * 5.0 / np.sqrt(k1 - k0)


def test_segment_error_removes_the_payload_gravity_along_the_sweep():
    """A run over which the payload's gravity regressor Y_m grows (a long sweep): with the
    payload removed the error is that of the noise alone, the HAC (Newey-West) standard
    error of the mean of tau - Y_R - m Y_m by numpy; left in, the drift of m Y_m would
    count as noise."""
    rng = np.random.default_rng(4)
    k0, k1, mass = 0, 1500, 3.0
    ks = np.arange(k0, k1, 50)
    y_m = np.linspace(-2.0, 2.0, k1)  # N m per kg: the gravity arm along the sweep
    noise = 0.05 * rng.normal(size=k1)
    tau = 0.8 + mass * y_m + noise
    level, error, series = segment_mean(tau, ks, np.zeros(ks.size), k0, k1,
                                        y_m[ks], np.zeros(ks.size), (mass, 0.0))
    residual = tau - mass * y_m  # a straight line: the spline through its samples is exact
    assert error == pytest.approx(newey_west_error(residual), rel=1e-6)
    assert error == pytest.approx(0.05 / np.sqrt(1500), rel=0.3)  # white noise's
    assert level == pytest.approx(np.mean(tau), rel=1e-12)
    np.testing.assert_allclose(series[:, 1], y_m, rtol=1e-9, atol=1e-12)
    assert run_error(series, 0.0, 0.0) > 100 * error  # the drift, counted as noise


@pytest.mark.parametrize("cutoff", [-1.0, float("nan"), float("inf")])
def test_identify_refuses_a_bad_cutoff(scara, capsys, tmp_path, cutoff):
    log = write_log(tmp_path / "log.csv", _synthetic_log(scara))
    out = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--scenario", str(PAPER_SCARA), "-o", str(out),
                 "--cutoff", str(cutoff)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cutoff" in err and not out.exists()


def test_presliding_counts_the_breakaway_displacement_in_encoder_counts(scara, tmp_path):
    """identified.toml says, per joint, how many encoder counts the break-away displacement
    Fs/sigma0 spans: on 14-bit link encoders (2 pi / 2^14 rad) a quarter of a count on the
    SCARA's joint 1 (0.9 / 1e4 rad), so sigma0 is marked as not identifiable from them."""
    import tomllib

    log = _synthetic_log(scara)
    count = 2 * np.pi / 2**14
    quantized = JointLog(log.joint_names, log.t, np.round(log.position / count) * count,
                         log.velocity, log.effort)
    path = write_log(tmp_path / "log.csv", quantized)
    out = tmp_path / "identified.toml"
    assert main(["identify", str(path), "--scenario", str(PAPER_SCARA), "-o", str(out)]) == 0
    document = tomllib.loads(out.read_text())
    rows = {r["joint"]: r for r in document["identification"]["presliding"]}
    tables = {t["joint"]: t for t in document["friction"]}
    # the log has no pre-sliding segment: sigma0 and sigma1 are the priors, marked so
    assert {"sigma0", "sigma1"} <= set(document["identification"]["not_identified"])
    for spec in scara.friction:
        expected = max(tables[spec.joint]["Fs"]) / spec.sigma0  # the identified Fs, prior sigma0
        assert tables[spec.joint]["sigma0"] == spec.sigma0
        assert tables[spec.joint]["sigma1"] == spec.sigma1
        assert not rows[spec.joint]["sigma0_identified"]
        assert not rows[spec.joint]["sigma1_identified"]
        assert "no pre-sliding segment" in rows[spec.joint]["why"]
        row = rows[spec.joint]
        assert row["breakaway_displacement"] == pytest.approx(expected, rel=1e-5)
        if spec.joint != "joint3":  # revolute: the count the log's steps show
            assert row["encoder_count"] == pytest.approx(count, rel=1e-5)
            assert row["counts"] == pytest.approx(expected / count, rel=1e-2)
            assert row["identifiable_with_a_presliding_segment"] is False
            # one count of a sweep of half the displacement each way: 2 / counts of sigma0
            assert row["sigma0_relative_resolution"] == pytest.approx(
                2 * count / expected, rel=1e-2)
            assert row["sigma0_relative_resolution"] > 1


def test_a_points_payload_regressor_is_its_mean_over_every_sample():
    """A sweep through cos q (the payload's gravity arm on a shoulder): the point's Y_m is the
    numpy mean over every sample of the run, as its torque is, not the mean over the 50 ms
    regressor samples, whose ends weigh 1/N too much (the Fv bias of docs/identification.md:
    0.021 per kg on the UR5's shoulder lift)."""
    from apfc.identify.fit import _every_sample_means

    k0, k1 = 0, 1150
    k = np.arange(k1)
    y_m_all = -5.5 * np.cos(-0.55 + 1.1 * k / (k1 - 1))  # N m per kg over a 1.1 rad sweep
    ks = np.unique(np.linspace(k0, k1 - 1, (k1 - k0) // 50).astype(int))
    _, _, series = segment_mean(np.zeros(k1), ks, np.zeros(ks.size), k0, k1, y_m_all[ks],
                                np.zeros(ks.size))
    y_m, y_I = _every_sample_means(series)
    assert y_m == pytest.approx(np.mean(y_m_all), rel=1e-7)
    assert y_I == 0.0
    assert abs(np.mean(y_m_all[ks]) - np.mean(y_m_all)) > 5e-3  # what the old mean saw


def test_a_steady_point_keeps_its_runs_whole_cruise(scara):
    """On a cruise of 1.5 s or more (where the reference's speed is constant: found from the
    reference itself, not by the fit's detection) a steady point's samples lie inside it and
    cover all of it but its ends' 0.4 s (the detection's half window of
    0.125 s at each end plus the ramp's reach into it). The fixed 30-75 % of a run kept
    before covered 1.6 s of the SCARA's 3 s cruises. Under coarse sensing a run's error
    falls as 1/(kept length) (docs/identification.md, "Why Fv of the Panda's joint 3 is
    noise-limited"), and the cruise's whole length is worth keeping. A telescoping noise
    x[k] - x[k-1] (the ends' share of a PID's quantized swing) added to the torque moves
    each point's level by exactly (x[k1-1] - x[k0-1]) / (k1 - k0)."""
    log = _synthetic_log(scara)
    reference = design(scara).reference
    robot = scara.robot_model()
    clean = identify(log, robot, cutoff=0, effort_held=False)
    stride = int(round((log.t[1] - log.t[0]) / (reference.t[1] - reference.t[0])))
    v_ref = reference.v[::stride][:len(log.t)]
    dt = float(log.t[1] - log.t[0])
    long_cruises = 0
    for p in clean.points:
        k0 = int(round((p.t0 - log.t[0]) / dt))
        k1 = int(round((p.t1 - log.t[0]) / dt))
        cruise_speed = v_ref[(k0 + k1) // 2, p.joint]
        inside = np.abs(v_ref[:, p.joint] - cruise_speed) <= 1e-9 * abs(cruise_speed)
        lo, hi = (k0 + k1) // 2, (k0 + k1) // 2 + 1
        while lo > 0 and inside[lo - 1]:
            lo -= 1
        while hi < len(inside) and inside[hi]:
            hi += 1
        cruise = (hi - lo) * dt
        if cruise >= 1.5:
            long_cruises += 1
            assert inside[k0:k1].all(), (robot.joint_names[p.joint], p.speed)
            assert (k1 - k0) * dt >= cruise - 0.4, (robot.joint_names[p.joint], p.speed, cruise)
    assert long_cruises >= 20
    rng = np.random.default_rng(7)
    x = rng.uniform(-3.0, 3.0, size=log.effort.shape)
    noisy = JointLog(log.joint_names, log.t, log.position, log.velocity,
                     log.effort + x - np.roll(x, 1, axis=0))
    ident = identify(noisy, robot, cutoff=0, effort_held=False)
    for p, q in zip(ident.points, clean.points):
        k0 = int(round((p.t0 - log.t[0]) / dt))
        k1 = int(round((p.t1 - log.t[0]) / dt))
        expected = (x[k1 - 1, p.joint] - x[k0 - 1, p.joint]) / (k1 - k0)
        assert p.torque - q.torque == pytest.approx(expected, abs=1e-9)
