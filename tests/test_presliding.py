"""sigma0 and sigma1 from a pre-sliding segment (apfc.identify.presliding,
docs/identification.md "The pre-sliding segment"): the fit against the LuGre ODE solved
independently (scipy's solve_ivp), the command on a synthetic log of the segment apfc excite
designs, and bad input refused with one line."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from apfc import Scenario
from apfc.cli import main
from apfc.errors import LogError
from apfc.identify import presliding
from apfc.identify.excitation import design
from apfc.logs import JointLog, write_log
from apfc.scenario.shipped import PAPER_SCARA

SIGMA0, SIGMA1 = 1.0e4, 300.0
STATIC = [(0.6, 0.9, 0.05, 0.4), (0.66, 0.99, 0.06, 0.44)]  # (Fc, Fs, vs, Fv) +, -


def g(v, static=STATIC):
    Fc, Fs, vs, _ = static[0 if v >= 0 else 1]
    return Fc + (Fs - Fc) * np.exp(-abs(v) / vs)


def lugre_response(t, x_of, v_of, z0, sigma0=SIGMA0, sigma1=SIGMA1, static=STATIC):
    """tau_F = sigma0 z + sigma1 z' + Fv v along the motion (x_of, v_of: functions of t), z
    from the LuGre ODE z' = v - sigma0 |v| z / g(v) (docs/method.md (3)) by solve_ivp."""
    def rhs(time, z):
        v = v_of(time)
        return [v - sigma0 * abs(v) * z[0] / g(v, static)]

    sol = solve_ivp(rhs, (t[0], t[-1]), [z0], method="LSODA", t_eval=t, rtol=1e-11,
                    atol=1e-15, max_step=t[1] - t[0])
    v = np.array([v_of(time) for time in t])
    z = sol.y[0]
    dz = v - sigma0 * np.abs(v) * z / np.array([g(x, static) for x in v])
    Fv = np.where(v >= 0, static[0][3], static[1][3])
    return np.array([x_of(time) for time in t]), v, sigma0 * z + sigma1 * dz + Fv * v, z


def _sinusoid(amplitude=3e-5, frequency=2.0, ramp=0.5):
    w = 2 * np.pi * frequency

    def x_of(t):
        return amplitude * min(t / ramp, 1.0) * np.sin(w * t)

    def v_of(t):
        e, de = (t / ramp, 1 / ramp) if t < ramp else (1.0, 0.0)
        return amplitude * (de * np.sin(w * t) + e * w * np.cos(w * t))

    return x_of, v_of


def test_fit_recovers_sigma0_and_sigma1_of_the_lugre_ode():
    """A 2 Hz sinusoid of 0.3 of the break-away displacement, 6 s at 1 kHz, its friction
    torque from solve_ivp of the LuGre ODE with the bristles half loaded at the start:
    sigma0, sigma1 and z0 to 1e-5 (the fit integrates z exactly for g frozen over each
    1 ms step); with 0.01 N m of white noise on the torque (3 % of its swing), the truth
    within 3 of the fit's (HAC) standard errors, which are finite."""
    t = np.arange(0.0, 6.0, 1e-3)
    z0 = 0.5 * 0.9 / SIGMA0
    x, v, tau, _ = lugre_response(t, *_sinusoid(), z0)
    fit = presliding.fit(t, x, v, tau, STATIC, count=1e-9, joint="j")
    assert fit.sigma0 == pytest.approx(SIGMA0, rel=1e-5)
    assert fit.sigma1 == pytest.approx(SIGMA1, rel=1e-5)
    assert fit.z0 == pytest.approx(z0, rel=1e-4)
    noisy = tau + 0.01 * np.random.default_rng(1).normal(size=len(t))
    fit = presliding.fit(t, x, v, noisy, STATIC, count=1e-9, joint="j")
    for key, true in (("sigma0", SIGMA0), ("sigma1", SIGMA1)):
        error = getattr(fit, f"{key}_error")
        assert np.isfinite(error) and 0 < error < 0.05 * true
        assert abs(getattr(fit, key) - true) < 3 * error, key


def test_bristle_state_is_the_ode_along_the_path():
    """bristle_state along a path that slides (1.5 break-away displacements each way, at
    10 kHz) is solve_ivp's z to 1e-4 of its bound, and stays inside the bound."""
    t = np.arange(0.0, 2.0, 1e-4)
    x_of, v_of = _sinusoid(amplitude=1.5 * 0.99 / SIGMA0, frequency=1.0, ramp=0.25)
    x, v, tau, z_ivp = lugre_response(t, x_of, v_of, 0.0)
    gv = np.array([g(s) for s in v])
    z = presliding.bristle_state(x, gv, SIGMA0, 0.0)
    bound = 0.99 / SIGMA0
    assert np.max(np.abs(z - z_ivp)) < 1e-4 * bound
    assert np.max(np.abs(z)) <= bound * (1 + 1e-9)
    assert np.max(np.abs(z_ivp)) > 0.8 * bound  # it did slide


@pytest.mark.parametrize("case", ["short", "nan"])
def test_fit_refuses_a_short_segment_and_nan_with_one_line(case):
    t = np.arange(0.0, 6.0, 1e-3)
    x, v, tau, _ = lugre_response(t, *_sinusoid(), 0.0)
    if case == "short":
        k = slice(0, 800)  # 0.8 s
        with pytest.raises(LogError, match="too short: 0.799 s .* at least 2 s and 4 reversals") \
                as error:
            presliding.fit(t[k], x[k], v[k], tau[k], STATIC, count=1e-9, joint="joint1")
    else:
        tau[1234] = np.nan
        with pytest.raises(LogError, match="non-finite torque at sample 1234") as error:
            presliding.fit(t, x, v, tau, STATIC, count=1e-9, joint="joint1")
    assert len(str(error.value).splitlines()) == 1 and "joint1" in str(error.value)


@pytest.fixture(scope="module")
def scara():
    return Scenario.from_toml(PAPER_SCARA)


def _presliding_log(scenario, seconds=None):
    """The pre-sliding motion apfc excite --presliding-only designs for the SCARA, its
    reference positions scaled about home per joint to the motion the design expects the
    PID to make of it (0.3 of the break-away displacement), played exactly; the torque is
    the arm's model with the payload plus each joint's LuGre friction by solve_ivp along the
    motion (the bristles at 0
    at the start). Every 2nd control sample, the effort sampled."""
    from apfc.identify.excitation import presliding_amplitude

    reference = design(scenario, presliding="only").reference
    robot = scenario.robot_model()
    home = reference.q[0]
    scale = np.array([motion / amplitude for amplitude, motion in (
        presliding_amplitude(scenario, robot, home, j) for j in range(robot.nv))])
    dt = reference.t[1] - reference.t[0]
    stop = len(reference.t) if seconds is None else int(seconds / dt)
    # Contiguous (the same numbers): np.interp copies a strided xp at every call too.
    t = np.ascontiguousarray(reference.t[:stop:2])
    q = home + scale * (reference.q[:stop:2] - home)
    v, a = scale * reference.v[:stop:2], scale * reference.a[:stop:2]
    tau = np.empty_like(q)
    for k in range(len(t)):
        Y = robot.regressors(q[k], v[k], v[k], a[k])
        tau[k] = Y.Y_R + scenario.payload.mass * Y.Y_m + scenario.payload.inertia * Y.Y_I
    for j, spec in enumerate(scenario.friction):
        static = [(spec.Fc[d], spec.Fs[d], spec.vs[d], spec.Fv[d]) for d in (0, 1)]
        # Contiguous copies of the joint's columns: np.interp copies a strided column at
        # every call, which made solve_ivp's right-hand side most of this test's time
        # (the same numbers either way).
        q_j, v_j = np.ascontiguousarray(q[:, j]), np.ascontiguousarray(v[:, j])

        def x_of(time, q_j=q_j):
            return np.interp(time, t, q_j)

        def v_of(time, v_j=v_j):
            return np.interp(time, t, v_j)

        # solve_ivp over the joint's own segment only (from the sample before its first
        # motion to the one after its last): where v is 0 (its interpolation too) z' = 0,
        # so z is 0 before the segment and the segment's last z after it, and the torque
        # there sigma0 z (0 for a joint that never moves). The whole 35 s log at max_step
        # 2 ms was 6 times the span.
        moving = np.flatnonzero(v_j != 0.0)
        if moving.size == 0:  # a cut log before this joint moves: z = 0, no torque
            continue
        lo, hi = max(moving[0] - 1, 0), min(moving[-1] + 2, len(t))
        _, _, friction, z = lugre_response(t[lo:hi], x_of, v_of, 0.0, spec.sigma0,
                                           spec.sigma1, static)
        tau[lo:hi, j] += friction
        tau[hi:, j] += spec.sigma0 * z[-1]
    return JointLog(tuple(robot.joint_names), t, q, v, tau)


@pytest.mark.slow
def test_identify_presliding_only_recovers_each_joint_and_init_marks_them(scara, tmp_path):
    """apfc identify --presliding-only on the synthetic log of the designed segments (the
    LuGre torque from solve_ivp): every joint's segment is found, sigma0 and sigma1 within
    1e-3 of the truth (the log's velocity is interpolated between its 2 ms samples for
    solve_ivp), marked identified; apfc init --friction writes them marked IDENTIFIED."""
    import tomllib

    log = write_log(tmp_path / "log.csv", _presliding_log(scara))
    out = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--scenario", str(PAPER_SCARA), "--presliding-only",
                 "--cutoff", "0", "--effort-sampled", "-o", str(out)]) == 0
    document = tomllib.loads(out.read_text())
    rows = {r["joint"]: r for r in document["identification"]["presliding"]}
    tables = {t["joint"]: t for t in document["friction"]}
    for spec in scara.friction:
        row = rows[spec.joint]
        assert row["sigma0_identified"] and row["sigma1_identified"], row["why"]
        assert tables[spec.joint]["sigma0"] == pytest.approx(spec.sigma0, rel=1e-3)
        assert tables[spec.joint]["sigma1"] == pytest.approx(spec.sigma1, rel=1e-3)
    assert document["identification"]["identified"] == ["sigma0", "sigma1"]
    scenario = tmp_path / "scara.toml"
    assert main(["init", "--robot", "scara", "--friction", str(out), "-o", str(scenario)]) == 0
    lines = [x for x in scenario.read_text().splitlines() if x.startswith(("sigma0", "sigma1"))]
    assert len(lines) == 8 and all("pre-sliding segment" in x and "PLACEHOLDER" not in x
                                   for x in lines)
    assert all("not identified by the log" in x for x in scenario.read_text().splitlines()
               if x.startswith("Fc ="))


def test_identify_presliding_only_refuses_a_log_without_a_segment(scara, tmp_path, capsys):
    """A log whose pre-sliding motion is cut after 5 s (the 3 s settle and under 2 s of the
    first joint's sinusoid, which still ramps up): one line naming the file, nothing
    written."""
    log = write_log(tmp_path / "log.csv", _presliding_log(scara, seconds=5.0))
    out = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--scenario", str(PAPER_SCARA), "--presliding-only",
                 "--cutoff", "0", "--effort-sampled", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no pre-sliding segment" in err and str(log) in err
    assert not out.exists()
