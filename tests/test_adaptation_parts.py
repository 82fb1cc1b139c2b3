"""The parts of the adaptive law (cpp/include/apfc/control/adaptation), each on its own
through apfc._core.adaptation, against its formula in docs/method.md §6 and §9 written
again in numpy here, and its properties: the dead zone, the parameter box and its
projection, the leakage, the composite filter, the diagonal gain and the least-squares
gain. The composed controller is checked against tests/controller_reference.py in
test_controllers.py and test_adaptation_laws.py."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import apfc
from apfc import _core

parts = _core.adaptation


def options(kind, **fields):
    out = getattr(_core, kind)()
    for name, value in fields.items():
        setattr(out, name, value)
    return out


def gains(n, rng, **fields):
    g = _core.AdaptiveGains()
    g.Lambda = np.full(n, 5.0)
    g.K_S = np.full(n, 10.0)
    g.Phi = np.full(n, 0.05)
    g.D_FM = np.full(n, 0.1)
    g.gamma_m, g.gamma_I = rng.uniform(0.5, 2.0, 2)
    g.Gamma_FS = rng.uniform(0.5, 2.0, (n, 8))
    g.Gamma_FD = rng.uniform(0.5, 2.0, (n, 2))
    g.v_sw = np.full((n, 2), 0.05)
    for name, value in fields.items():
        setattr(g, name, value)
    return g


def xi_rows(v, v_sw=0.05):
    """(12)-(13) per joint, written again: one switching function is 1."""
    rows = np.zeros((len(v), 8))
    for i, x in enumerate(v):
        k = (0 if x <= v_sw else 2) if x >= 0 else (4 if x >= -v_sw else 6)
        rows[i, k], rows[i, k + 1] = 1.0, x
    return rows


def law_inputs(n, rng, row_weight=None):
    fields = dict(S_delta=rng.normal(size=n), Y_m=rng.normal(size=n), Y_I=rng.normal(size=n),
                  xi_FS=xi_rows(rng.normal(scale=0.2, size=n)),
                  friction_speed=rng.normal(scale=0.2, size=n), W=rng.normal(size=(n, 2)),
                  eps=rng.normal(size=n), phi=rng.uniform(-1, 1, (n, 8)),
                  row_weight=rng.uniform(0.5, 2.0, n) if row_weight is None else row_weight)
    return fields, parts.LawInputs(**fields)


def random_estimates(n, rng):
    return (float(rng.normal()), float(rng.normal()), rng.normal(size=(n, 8)),
            rng.normal(size=(n, 2)))


def no_leakage():
    return parts.LeakageTerm(_core.LeakageOptions())


# ---------------------------------------------------------------- the dead zone

@given(st.lists(st.floats(-10, 10), min_size=4, max_size=4),
       st.lists(st.floats(0, 2), min_size=4, max_size=4))
@settings(max_examples=50, deadline=None)
def test_dead_zone_is_S_minus_delta_sat(S, delta):
    S, delta = np.array(S), np.array(delta)
    zone = parts.DeadZone(options("DeadZoneOptions", dead_zone=delta), _core.Adaptation.paper,
                          np.full(4, 0.1), 4)
    with np.errstate(over="ignore"):  # S / a subnormal delta: inf, clipped to 1 as in C++
        expected = np.where(delta > 0, S - delta * np.clip(S / np.where(delta > 0, delta, 1.0),
                                                           -1, 1), S)
    np.testing.assert_array_equal(zone.apply(S), expected)
    # inside the zone the law sees nothing, outside it sees S shifted toward 0 by delta
    inside = np.abs(S) <= delta
    assert np.all(np.abs(zone.apply(S)[inside]) <= 1e-15 * np.maximum(delta[inside], 1e-300))


def test_dead_zone_of_robust_is_Phi_and_none_by_default():
    Phi = np.array([0.1, 0.2, 0.3])
    robust = parts.DeadZone(_core.DeadZoneOptions(), _core.Adaptation.robust, Phi, 3)
    np.testing.assert_array_equal(robust.width, Phi)
    none = parts.DeadZone(_core.DeadZoneOptions(), _core.Adaptation.paper, Phi, 3)
    S = np.array([0.05, -0.5, 2.0])
    np.testing.assert_array_equal(none.apply(S), S)


@pytest.mark.parametrize("width", [np.array([0.1, -0.1, 0.1]), np.array([0.1, 0.1]),
                                   np.array([0.1, np.nan, 0.1])])
def test_dead_zone_rejects_bad_width(width):
    with pytest.raises(ValueError, match="dead_zone"):
        parts.DeadZone(options("DeadZoneOptions", dead_zone=width), _core.Adaptation.paper,
                       np.full(3, 0.1), 3)


# ---------------------------------------------------------------- the box

def box_options(n, rng):
    low_FS, high_FS = -rng.uniform(0.1, 1, (n, 8)), rng.uniform(0.1, 1, (n, 8))
    return options("BoxOptions", m_bounds=_core.Bounds(0.0, 2.0), I_bounds=_core.Bounds(-0.5, 0.5),
                   theta_FS_bounds=_core.RowBounds(low_FS, high_FS),
                   theta_FD_bounds=_core.RowBounds(np.zeros((n, 2)), np.full((n, 2), 0.3)))


def test_box_clip_is_numpy_clip(rng):
    n = 3
    o = box_options(n, rng)
    box = parts.ParameterBox(o, _core.Adaptation.paper, n)
    assert box.active
    m, I, fs, fd = (x * 3 for x in random_estimates(n, rng))
    cm, cI, cfs, cfd = box.clip(m, I, fs, fd)
    assert cm == np.clip(m, 0.0, 2.0) and cI == np.clip(I, -0.5, 0.5)
    np.testing.assert_array_equal(cfs, np.clip(fs, o.theta_FS_bounds.min, o.theta_FS_bounds.max))
    np.testing.assert_array_equal(cfd, np.clip(fd, 0.0, 0.3))


def test_box_unbounded_is_inactive_and_robust_adds_nonnegativity(rng):
    n = 2
    assert not parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n).active
    robust = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.robust, n)
    assert robust.active
    m, I, fs, fd = robust.clip(-1.0, -2.0, -np.ones((n, 8)), -np.ones((n, 2)))
    assert (m, I) == (0.0, 0.0)
    np.testing.assert_array_equal(fd, 0.0)
    np.testing.assert_array_equal(fs, -1.0)  # theta_FS keeps its sign


@pytest.mark.parametrize("field, kind, sides, message", [
    ("m_bounds", "Bounds", (1.0, 0.0), "m_bounds"),
    ("I_bounds", "Bounds", (np.nan, 1.0), "I_bounds"),
    ("theta_FS_bounds", "RowBounds", (np.zeros((2, 7)), np.ones((2, 7))), "theta_FS_bounds"),
    ("theta_FD_bounds", "RowBounds", (np.ones((2, 2)), np.zeros((2, 2))), "theta_FD_bounds"),
])
def test_box_rejects_bad_bounds(field, kind, sides, message):
    value = getattr(_core, kind)(*sides)
    with pytest.raises(ValueError, match=message):
        parts.ParameterBox(options("BoxOptions", **{field: value}), _core.Adaptation.paper, 2)


def spd(N, rng):
    A = rng.normal(size=(N, N))
    return A @ A.T / N + 0.1 * np.eye(N)


def test_projection_in_the_metric_of_P(rng):
    """docs/method.md §9.5: onto a crossed face x_j = b, x -= P e_j (x_j - b)/P_jj, two
    sweeps; written again here. It never increases the P^-1 distance to a point inside the
    box (the truth)."""
    n = 2
    N = 2 + 8 * n
    o = box_options(n, rng)
    box = parts.ParameterBox(o, _core.Adaptation.paper, n)
    lower = np.concatenate([[0.0, -0.5], o.theta_FS_bounds.min.ravel()])
    upper = np.concatenate([[2.0, 0.5], o.theta_FS_bounds.max.ravel()])
    for _ in range(20):
        P = spd(N, rng)
        x = rng.normal(scale=1.5, size=N)
        expected = x.copy()
        for _sweep in range(2):
            for j in range(N):
                excess = (expected[j] - upper[j] if expected[j] > upper[j]
                          else expected[j] - lower[j] if expected[j] < lower[j] else 0.0)
                if excess != 0.0:
                    expected -= P[:, j] * (excess / P[j, j])
        projected = box.project_in_metric(x, P)
        np.testing.assert_allclose(projected, expected, rtol=1e-12, atol=1e-12)
        truth = rng.uniform(lower, upper)
        Pinv = np.linalg.inv(P)
        before, after = x - truth, projected - truth
        assert after @ Pinv @ after <= before @ Pinv @ before * (1 + 1e-12)


# ---------------------------------------------------------------- the leakage

@pytest.mark.parametrize("kind", ["sigma", "e"])
def test_leakage_rates(kind, rng):
    o = options("LeakageOptions", leakage=getattr(_core.Leakage, kind), sigma_m=0.3,
                sigma_I=0.2, m_nominal=1.5, I_nominal=0.1)
    term = parts.LeakageTerm(o)
    S = rng.normal(size=4)
    scale = 1.0 if kind == "sigma" else np.linalg.norm(S)
    assert term.payload_scale(S) == pytest.approx(scale, rel=1e-15)
    assert term.joint_scale(S[1]) == (1.0 if kind == "sigma" else abs(S[1]))
    assert term.mass_rate(2.0, scale) == pytest.approx(0.3 * scale * 0.5, rel=1e-15)
    assert term.inertia_rate(0.0, scale) == pytest.approx(0.2 * scale * -0.1, rel=1e-15)
    none = parts.LeakageTerm(_core.LeakageOptions())
    assert not none.active and none.mass_rate(2.0, 1.0) == 0.0


@pytest.mark.parametrize("field, value", [("sigma_m", -0.1), ("sigma_FD", np.nan),
                                          ("m_nominal", np.inf)])
def test_leakage_rejects_bad_option(field, value):
    with pytest.raises(ValueError, match=field):
        parts.LeakageTerm(options("LeakageOptions", **{field: value}))


# ---------------------------------------------------------------- the composite filter

def test_composite_filter_is_the_method_filter(rng):
    """w_x = (p_x - F[p_x])/T_f + F[D_x - C_x^T q'], y = F[u] - w_R, eps = W (m, I) - y
    (docs/method.md §9.3), with F the exact discretisation of 1/(T_f s + 1), from the
    robot's payload terms (4); composite_friction adds F[xi_FS] theta_FS to eps."""
    robot = apfc.robot.builtin.scara()
    n, dt, T_f = robot.nv, 1e-3, 0.02
    for friction in (False, True):
        o = options("CompositeOptions", composite=True, composite_time_constant=T_f,
                    composite_friction=friction)
        f = parts.CompositeFilter(robot.core, o, dt)
        a = -np.expm1(-dt / T_f)
        Fp, Fb, Fu, Fxi = np.zeros((3, n)), np.zeros((3, n)), np.zeros(n), np.zeros((n, 8))
        u = np.zeros(n)
        m, I, fs, fd = random_estimates(n, rng)
        for _ in range(5):
            q, v = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
            xi = xi_rows(v)
            f.update(q, v, xi, m, I, fs, fd)
            H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I = robot.core.terms(q, v)
            p = np.array([H_R @ v, H_m @ v, H_I @ v])
            b = np.array([D_R - C_R.T @ v, D_m - C_m.T @ v, -C_I.T @ v])
            Fp += a * (p - Fp)
            Fb += a * (b - Fb)
            Fu += a * (u - Fu)
            w = (p - Fp) / T_f + Fb
            eps = m * w[1] + I * w[2] - (Fu - w[0])
            if friction:
                Fxi += a * (xi - Fxi)
                eps += np.sum(Fxi * fs, axis=1)
            np.testing.assert_allclose(f.W, w[1:].T, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(f.eps, eps, rtol=1e-10, atol=1e-10)
            tau, tau_FS = rng.normal(size=n), rng.normal(size=n)
            f.record_torque(tau, tau_FS)
            u = tau if friction else tau - tau_FS


@pytest.mark.parametrize("memory", [3.0, 1.5])
def test_composite_gate_opens_after_its_memory(memory):
    """composite_min_speed (docs/method.md §9.5): joint i's row weight is R_i once |q'_i| has
    stayed >= the bound for composite_gate_memory T_f (3 by default), 0 before and again
    after the joint slows down."""
    robot = apfc.robot.builtin.scara()
    n, dt, T_f = robot.nv, 1e-3, 0.01
    weight = np.array([1.0, 2.0, 3.0, 4.0])
    o = options("CompositeOptions", composite=True, composite_time_constant=T_f,
                composite_weight=weight, composite_min_speed=np.full(n, 0.1),
                composite_gate_memory=memory)
    f = parts.CompositeFilter(robot.core, o, dt)
    q, v = np.zeros(n), np.array([0.5, 0.5, 0.5, 0.05])  # joint 4 below the bound
    zeros = (0.0, 0.0, np.zeros((n, 8)), np.zeros((n, 2)))
    opened = None
    for k in range(1, 100):
        f.update(q, v, xi_rows(v), *zeros)
        if opened is None and f.row_weight[0] > 0:
            opened = k
        assert f.row_weight[3] == 0.0
    # the sliding time is k dt at step k (summed step by step); the row opens once it
    # reaches memory T_f
    sliding, expected = 0.0, None
    for k in range(1, 100):
        sliding += dt
        if expected is None and sliding >= memory * T_f:
            expected = k
    assert opened == expected and abs(expected - memory * T_f / dt) <= 1
    np.testing.assert_array_equal(f.row_weight[:3], weight[:3])
    f.update(q, np.zeros(n), xi_rows(np.zeros(n)), *zeros)
    np.testing.assert_array_equal(f.row_weight, 0.0)


def test_composite_filter_rejects_bad_options():
    robot = apfc.robot.builtin.scara()
    for fields, message in [(dict(composite_time_constant=0.0), "composite_time_constant"),
                            (dict(composite_weight=np.array([1.0, -1.0, 1.0, 1.0])),
                             "composite_weight"),
                            (dict(composite_min_speed=np.ones(2)), "composite_min_speed"),
                            (dict(composite_min_speed=np.ones(4), composite_gate_memory=0.0),
                             "composite_gate_memory")]:
        with pytest.raises(ValueError, match=message):
            parts.CompositeFilter(robot.core, options("CompositeOptions", composite=True,
                                                      **fields), 1e-3)


# ---------------------------------------------------------------- the diagonal gain

@pytest.mark.parametrize("leakage", ["none", "sigma", "e"])
def test_diagonal_gain_step_is_18_with_leakage(leakage, rng):
    """x_{k+1} = x_k - dt Gamma (Y^T S_delta) (18), theta_FD += dt Gamma_FD xi_FD |S|, and
    the leakage -dt sigma scale Gamma (x_k - x_0) (docs/method.md §6, §9.3)."""
    n, dt = 3, 1e-3
    g = gains(n, rng)
    sigma = dict(sigma_m=0.3, sigma_I=0.2, sigma_FS=0.5, sigma_FD=0.4, m_nominal=0.7,
                 I_nominal=0.1)
    lo = options("LeakageOptions", leakage=getattr(_core.Leakage, leakage), **sigma)
    fields, inputs = law_inputs(n, rng)
    m, I, fs, fd = random_estimates(n, rng)
    got = parts.DiagonalGain(g, dt).step(inputs, parts.LeakageTerm(lo), m, I, fs, fd)
    S = fields["S_delta"]
    on = leakage != "none"
    payload = (1.0 if leakage == "sigma" else np.linalg.norm(S)) * on
    joint = (1.0 if leakage == "sigma" else np.abs(S)) * on
    m1 = m - dt * g.gamma_m * (S @ fields["Y_m"] + sigma["sigma_m"] * payload * (m - 0.7))
    I1 = I - dt * g.gamma_I * (S @ fields["Y_I"] + sigma["sigma_I"] * payload * (I - 0.1))
    fs1 = fs - dt * g.Gamma_FS * (S[:, None] * fields["xi_FS"]
                                  + sigma["sigma_FS"] * np.broadcast_to(joint, n)[:, None] * fs)
    xi_FD = np.stack([np.ones(n), np.abs(fields["friction_speed"])], axis=1)
    fd1 = fd + dt * g.Gamma_FD * (xi_FD * np.abs(S)[:, None]
                                  - sigma["sigma_FD"] * np.broadcast_to(joint, n)[:, None] * fd)
    for a, b in zip(got, (m1, I1, fs1, fd1)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("step", ["explicit", "implicit"])
def test_diagonal_gain_composite_payload_term(step, rng):
    """-dt gamma W^T R eps on (m, I); "implicit" takes eps at the new estimates,
    eps + W (x^+ - x_k), and solves the 2 x 2 system (docs/method.md §9.3)."""
    n, dt = 3, 1e-3
    g = gains(n, rng, composite=options("CompositeOptions", composite=True,
                                        composite_step=getattr(_core.CompositeStep, step)))
    g.Gamma_FS = np.zeros((n, 8))
    fields, inputs = law_inputs(n, rng)
    m, I, fs, fd = random_estimates(n, rng)
    got_m, got_I, _, _ = parts.DiagonalGain(g, dt).step(inputs, no_leakage(), m, I, fs, fd)
    W, r, eps, S = fields["W"], fields["row_weight"], fields["eps"], fields["S_delta"]
    gamma = np.diag([g.gamma_m, g.gamma_I])
    x_k = np.array([m, I])
    tracking = x_k - dt * gamma @ np.array([S @ fields["Y_m"], S @ fields["Y_I"]])
    if step == "explicit":
        expected = tracking - dt * gamma @ W.T @ (r * eps)
    else:  # x+ = tracking - dt Gamma W^T R (eps + W (x+ - x_k))
        G = W.T @ np.diag(r) @ W
        expected = np.linalg.solve(np.eye(2) + dt * gamma @ G,
                                   tracking - dt * gamma @ W.T @ (r * eps) + dt * gamma @ G @ x_k)
    np.testing.assert_allclose([got_m, got_I], expected, rtol=1e-12)


# ---------------------------------------------------------------- the least-squares gain

def ls_gains(n, rng, forgetting=0.0):
    return gains(n, rng, composite=options("CompositeOptions", composite=True,
                                           composite_friction=True),
                 gain=options("GainOptions", composite_gain=_core.CompositeGain.least_squares,
                              composite_forgetting=forgetting))


def rows_of(fields, n):
    X = np.zeros((n, 2 + 8 * n))
    X[:, :2] = fields["W"]
    for i in range(n):
        X[i, 2 + 8 * i:10 + 8 * i] = fields["phi"][i]
    return X


@pytest.mark.parametrize("forgetting", [0.0, 0.7])
def test_least_squares_step_is_the_batch_rls_update(forgetting, rng):
    """docs/method.md §9.5: x~ = x_k - dt P g; e = eps + X (x~ - x_k);
    S_e = diag(1/(r dt)) + X P X^T; x = x~ - P X^T S_e^-1 e; P -= P X^T S_e^-1 X P; then
    P = (1 - s) P + s P_0, s = 1 - exp(-lambda_0 dt). Over several steps, with one row gated
    (r = 0) in the last ones; P stays exactly symmetric and below P_0."""
    n, dt = 3, 1e-2
    g = ls_gains(n, rng, forgetting)
    law = parts.LeastSquaresGain(g, dt)
    box = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n)
    P0 = np.diag(np.concatenate([[g.gamma_m, g.gamma_I], g.Gamma_FS.ravel()]))
    P = P0.copy()
    m, I, fs, fd = random_estimates(n, rng)
    s = -np.expm1(-forgetting * dt)
    for k in range(6):
        r = rng.uniform(0.5, 2.0, n)
        if k >= 4:
            r[1] = 0.0
        fields, inputs = law_inputs(n, rng, row_weight=r)
        x = np.concatenate([[m, I], fs.ravel()])
        gradient = np.concatenate([[fields["S_delta"] @ fields["Y_m"],
                                    fields["S_delta"] @ fields["Y_I"]],
                                   (fields["S_delta"][:, None] * fields["xi_FS"]).ravel()])
        x_tilde = x - dt * P @ gradient
        used = r > 0
        X = rows_of(fields, n)[used]
        e = fields["eps"][used] + X @ (x_tilde - x)
        S_e = np.diag(1.0 / (r[used] * dt)) + X @ P @ X.T
        gain = P @ X.T @ np.linalg.inv(S_e)
        x_new = x_tilde - gain @ e
        P = P - gain @ X @ P
        P = (1 - s) * P + s * P0
        m, I, fs, fd_new = law.step(inputs, no_leakage(), box, m, I, fs, fd)
        np.testing.assert_allclose(np.concatenate([[m, I], fs.ravel()]), x_new, rtol=1e-9,
                                   atol=1e-12)
        np.testing.assert_allclose(law.P, P, rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(law.P, law.P.T)
        assert np.linalg.eigvalsh(P0 - law.P).min() >= -1e-12
        # theta_FD keeps its diagonal law (18)
        xi_FD = np.stack([np.ones(n), np.abs(fields["friction_speed"])], axis=1)
        np.testing.assert_allclose(
            fd_new, fd + dt * g.Gamma_FD * xi_FD * np.abs(fields["S_delta"])[:, None], rtol=1e-12)
        fd = fd_new



# ---------------------------------------------------------------- the information form

def info_gains(n, rng, forgetting=0.0, **fields):
    return gains(n, rng, composite=options("CompositeOptions", composite=True,
                                           composite_friction=True),
                 gain=options("GainOptions", composite_gain=_core.CompositeGain.information,
                              composite_forgetting=forgetting), **fields)


def arrow_mask(n):
    """True where Omega may be non-zero: the head (m, I) row and column, and each joint's
    8 x 8 diagonal block (docs/method.md §9.5)."""
    N = 2 + 8 * n
    mask = np.zeros((N, N), bool)
    mask[:2, :] = mask[:, :2] = True
    for i in range(n):
        mask[2 + 8 * i:10 + 8 * i, 2 + 8 * i:10 + 8 * i] = True
    return mask


@pytest.mark.parametrize("friction_forgetting", [None, 0.05])
@pytest.mark.parametrize("n", [2, 7])
def test_information_form_keeps_its_arrow_and_P_below_P0(n, friction_forgetting, rng):
    """A long random run (400 steps, forgetting 0.7/s, gated rows, a frozen entry and a
    box that the steps cross): Omega is exactly 0 outside the arrow and exactly symmetric,
    and P = Omega^-1 <= P_0 (the eigenvalues of P_0 - P >= -1e-9 max P_0); a frozen entry
    is out of the arrow, its Omega_jj 1, and never moves; the estimates stay finite. The
    same with theta_FS's blocks forgetting at 0.05/s ((9.5c): a congruence, which keeps
    Omega - Omega_0 >= 0)."""
    dt = 1e-2
    Gamma_FS = rng.uniform(0.5, 2.0, (n, 8))
    Gamma_FS[0, 3] = 0.0  # frozen: P_0 = 0 there
    g = info_gains(n, rng, 0.7, Gamma_FS=Gamma_FS)
    g.gain.composite_friction_forgetting = friction_forgetting
    law = parts.InformationGain(g, dt)
    box = parts.ParameterBox(options("BoxOptions", m_bounds=_core.Bounds(-0.5, 0.5)),
                             _core.Adaptation.paper, n)
    P0 = np.concatenate([[g.gamma_m, g.gamma_I], Gamma_FS.ravel()])
    mask = arrow_mask(n)
    m, I, fs, fd = random_estimates(n, rng)
    fs[0, 3] = 0.25
    for k in range(400):
        r = rng.uniform(0.5, 2.0, n) * (rng.uniform(size=n) > 0.2)
        _, inputs = law_inputs(n, rng, row_weight=r)
        m, I, fs, fd = law.step(inputs, no_leakage(), box, m, I, fs, fd)
        if k % 50 == 49:
            Omega = law.information
            assert np.all(Omega[~mask] == 0.0), k
            np.testing.assert_array_equal(Omega, Omega.T)
            frozen = P0 == 0
            # Omega = c Omega~ (the forgetting's decay in c): a frozen Omega_jj is 1 to rounding
            assert np.all(Omega[frozen][:, ~frozen] == 0)
            np.testing.assert_allclose(np.diag(Omega)[frozen], 1.0, rtol=1e-12)
            P = np.linalg.inv(Omega)
            P[frozen, frozen] = 0.0
            assert np.linalg.eigvalsh(np.diag(P0) - P).min() >= -1e-9 * P0.max(), k
    assert fs[0, 3] == 0.25  # the frozen entry never moves
    assert np.isfinite([m, I]).all() and np.isfinite(fs).all()


def test_separated_forgetting_relaxes_the_head_alone_without_data(rng):
    """(9.5c) with lambda_F = 0 and no data (every row gated): the friction blocks keep
    their information exactly, the head relaxes toward Omega_0 as Omega_0 + e^(-lambda_0 t)
    (Omega_head - Omega_0) and each coupling decays as e^(-lambda_0 t / 2) (k_0 k_F with
    k_F = 1): the closed forms of K Omega K + (I - K^2) Omega_0, stepped 300 times. The
    data of 200 steps first give Omega its coupling."""
    n, dt, rate = 3, 1e-2, 0.8
    g = info_gains(n, rng, rate)
    g.gain.composite_friction_forgetting = 0.0
    law = parts.InformationGain(g, dt)
    box = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n)
    estimates = random_estimates(n, rng)
    for _ in range(200):
        _, inputs = law_inputs(n, rng)
        estimates = law.step(inputs, no_leakage(), box, *estimates)
    start = law.information
    Omega_0 = np.diag(1.0 / np.concatenate([[g.gamma_m, g.gamma_I], g.Gamma_FS.ravel()]))
    assert np.abs(start[:2, 2:]).max() > 1e-3 * np.abs(start).max()  # coupled
    steps = 300
    for _ in range(steps):
        _, inputs = law_inputs(n, rng, row_weight=np.zeros(n))
        estimates = law.step(inputs, no_leakage(), box, *estimates)
    end, t = law.information, steps * dt
    np.testing.assert_allclose(end[2:, 2:], start[2:, 2:], rtol=1e-12)
    expected_head = Omega_0[:2, :2] + np.exp(-rate * t) * (start[:2, :2] - Omega_0[:2, :2])
    np.testing.assert_allclose(end[:2, :2], expected_head, rtol=1e-10)
    np.testing.assert_allclose(end[:2, 2:], np.exp(-0.5 * rate * t) * start[:2, 2:], rtol=1e-10)


def test_separated_forgetting_at_lambda_0_is_the_plain_step_bit_for_bit(rng):
    """composite_friction_forgetting = composite_forgetting is (9.5c) with k_0 = k_F, which
    is (9.5a)'s forgetting: the law takes the plain step, so the estimates and Omega are the
    same bits as without the field, scaled and unscaled; a rate one part in 1e6 away takes
    (9.5c) and lands within 1e-6 of them."""
    n, dt = 4, 1e-2
    for scaled in (False, True):
        laws = []
        for friction in (None, 0.7, 0.7 * (1 + 1e-6)):
            g = info_gains(n, np.random.default_rng(5), 0.7)
            g.gain.composite_forgetting_scaled = scaled
            g.gain.composite_friction_forgetting = friction
            laws.append(parts.InformationGain(g, dt))
        box = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n)
        runs = [random_estimates(n, np.random.default_rng(6)) for _ in laws]
        for k in range(150):
            _, inputs = law_inputs(n, np.random.default_rng(100 + k))
            runs = [law.step(inputs, no_leakage(), box, *x) for law, x in zip(laws, runs)]
        flat = [np.concatenate([[x[0], x[1]], x[2].ravel(), x[3].ravel()]) for x in runs]
        np.testing.assert_array_equal(flat[1], flat[0])
        np.testing.assert_array_equal(laws[1].information, laws[0].information)
        assert not np.array_equal(flat[2], flat[0])
        np.testing.assert_allclose(flat[2], flat[0], rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("boxed", [False, True])
def test_information_form_is_the_covariance_form_without_forgetting(boxed, rng):
    """With lambda_0 = 0 the two forms are the same recursive least squares (the matrix
    inversion lemma): (Omega + X^T R dt X)^-1 = P - P X^T S_e^-1 X P, and
    (Omega + X^T R dt X)^-1 X^T R dt = P X^T S_e^-1. Over 300 steps of random inputs on 4
    joints, also with the projection in P^-1's metric, the estimates and P agree to
    1e-12 of their size (3e-16 and 1.5e-15 measured: only rounding separates them)."""
    n, dt = 4, 1e-2
    g = info_gains(n, rng)
    information = parts.InformationGain(g, dt)
    g.gain.composite_gain = _core.CompositeGain.least_squares
    covariance = parts.LeastSquaresGain(g, dt)
    bounds = options("BoxOptions", m_bounds=_core.Bounds(-0.3, 0.3),
                     I_bounds=_core.Bounds(-0.3, 0.3)) if boxed else _core.BoxOptions()
    box = parts.ParameterBox(bounds, _core.Adaptation.paper, n)
    a = b = random_estimates(n, rng)
    worst = 0.0
    for _ in range(300):
        _, inputs = law_inputs(n, rng)
        a = information.step(inputs, no_leakage(), box, *a)
        b = covariance.step(inputs, no_leakage(), box, *b)
        xa = np.concatenate([[a[0], a[1]], a[2].ravel(), a[3].ravel()])
        xb = np.concatenate([[b[0], b[1]], b[2].ravel(), b[3].ravel()])
        worst = max(worst, np.abs(xa - xb).max() / np.abs(xb).max())
    assert worst < 1e-12, worst
    P = np.linalg.inv(information.information)
    np.testing.assert_allclose(P, covariance.P, rtol=0, atol=1e-12 * np.abs(covariance.P).max())


def test_scaled_forgetting_follows_the_covariance_forms_law_on_one_coordinate(rng):
    """composite_forgetting_scaled forgets at lambda_0 rho, rho = max_j Omega_jj P0_jj
    (docs/method.md (9.5b)): on a single adapted coordinate (m; I and theta_FS frozen) that
    is the covariance form's forgetting, so P = 1/Omega follows
    P' = lambda_0 (P_0 - P) - r w^2 P^2: 2 s of excitation (P falls to ~ P_0/45), then 4 s
    of gated rows in which P relaxes back toward P_0. Against scipy's solution of that ODE,
    P is within 2 % at 1 ms steps, and within 0.6 times that at 0.5 ms (first order: 1.4 %
    and 0.70 % measured); the plain information form relaxes Omega, not P, at lambda_0 and
    has recovered less than a tenth of P_0 after the 4 s (0.03 measured, the ODE 0.98)."""
    from scipy.integrate import solve_ivp

    n, rate, weight = 1, 1.0, 2000.0
    frozen = dict(gamma_I=0.0, Gamma_FS=np.zeros((n, 8)), gamma_m=1.0)
    box = parts.ParameterBox(_core.BoxOptions(), _core.Adaptation.paper, n)
    fields, _ = law_inputs(n, rng)

    def run(scaled, dt):
        g = info_gains(n, rng, rate, **frozen)
        g.gain.composite_forgetting_scaled = scaled
        law = parts.InformationGain(g, dt)
        estimates = random_estimates(n, rng)
        P = []
        for k in range(int(round(6.0 / dt))):
            inputs = parts.LawInputs(**{**fields, "S_delta": np.zeros(n),
                                        "W": np.array([[1.0, 0.0]]),
                                        "row_weight": np.array([weight if k * dt < 2.0 else 0.0])})
            estimates = law.step(inputs, no_leakage(), box, *estimates)
            P.append(1.0 / law.information[0, 0])
        return np.array(P)

    def covariance(t, P):
        return rate * (1.0 - P) - (weight if t < 2.0 else 0.0) * P**2

    errors = []
    for dt in (1e-3, 5e-4):
        times = dt * np.arange(1, int(round(6.0 / dt)) + 1)
        expected = solve_ivp(covariance, (0.0, 6.0), [1.0], t_eval=times, method="LSODA",
                             rtol=1e-10, atol=1e-12, max_step=dt).y[0]
        assert expected[int(round(2.0 / dt)) - 1] < 0.05 and expected[-1] > 0.95
        errors.append(np.abs(run(True, dt) / expected - 1).max())
    assert errors[0] < 0.02 and errors[1] < 0.6 * errors[0], errors
    assert run(False, 1e-3)[-1] < 0.1


# ---------------------------------------------------------------- the diagnostics hook

def test_the_loop_logs_V_through_the_controllers_report():
    """The closed loop asks the controller for V's parameter part (Controller::diagnose),
    not for its type: with a truth, the adaptive law's V is 1/2 S^T H S + the law's
    parameter_lyapunov at the step's start; a controller with no report is refused."""
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA

    experiment = Scenario.from_toml(PAPER_SCARA).build()
    robot, ref, timing = experiment.robot, experiment.reference, experiment.timing
    truth = (experiment.payload.mass, experiment.payload.inertia, experiment.true_theta_FS,
             experiment.true_theta_FD)

    def run(law, steps=50):
        plant = _core.PinocchioPlant(robot.core, truth[0], truth[1],
                                     [f.core for f in experiment.friction], timing.plant_step)
        plant.reset(ref.q[0], np.zeros(robot.nv))
        return _core.run_closed_loop(plant, law, ref.q[:steps], ref.v[:steps], ref.a[:steps],
                                     timing.control_period, timing.substeps, 1e3, truth)

    with pytest.raises(ValueError, match="truth for V"):
        run(experiment.controller("pid"))
    law = experiment.controller("adaptive")
    log = run(law)
    twin = experiment.controller("adaptive")
    for k in range(len(log["t"])):
        V_parameters = twin.parameter_lyapunov(*truth)
        S = log["S"][k]
        # H of the plant carries the payload: H_R + m H_m + I H_I
        terms = robot.core.terms(log["q"][k], log["v"][k])
        H = terms[0] + truth[0] * terms[3] + truth[1] * terms[6]
        assert log["V"][k] == pytest.approx(0.5 * S @ H @ S + V_parameters, rel=1e-9)
        twin.step(log["t"][k], log["q_measured"][k], log["v_measured"][k], ref.q[k], ref.v[k],
                  ref.a[k])
