"""apfc.gains: the sampled joint loop, its margins, and check-gains on the paper's SCARA
(without rotor inertia; the shipped scenarios over their payload range: test_payload_range.py).

Independent expectations: scipy's zero-order-hold discretisation, the Jury criterion of a
second-order polynomial, and closed-loop simulations of the C++ loop."""

import math

import numpy as np
import pytest
from scipy.signal import cont2discrete

import apfc
from apfc import gains
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA


@pytest.mark.parametrize("h, Kp, Kd, dt", [(0.5, 300.0, 20.0, 1e-3), (2e-3, 0.5, 0.1, 1e-3),
                                           (1.0, 10.0, 3.0, 0.05)])
def test_joint_loop_is_the_zoh_discretisation(h, Kp, Kd, dt):
    """A - B K with (A, B) from scipy's exact ZOH of e'' = u / h."""
    A, B, *_ = cont2discrete((np.array([[0, 1], [0, 0]]), np.array([[0], [1 / h]]),
                              np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    expected = A - B @ np.array([[Kp, Kd]])
    np.testing.assert_allclose(gains.joint_loop_matrix(h, Kp, Kd, dt), expected, rtol=1e-12,
                               atol=1e-15)


def _jury_stable(h, Kp, Kd, dt):
    """z^2 + a1 z + a0 of A - B K is stable iff |a0| < 1 and 1 +- a1 + a0 > 0 (Jury)."""
    M = np.array([[1 - Kp * dt**2 / (2 * h), dt - Kd * dt**2 / (2 * h)],
                  [-Kp * dt / h, 1 - Kd * dt / h]])
    a1, a0 = -np.trace(M), np.linalg.det(M)
    return abs(a0) < 1 and 1 + a1 + a0 > 0 and 1 - a1 + a0 > 0


def test_gain_margin_matches_the_jury_boundary():
    rng = np.random.default_rng(7)
    for _ in range(30):
        h, dt = 10 ** rng.uniform(-4, 0), 10 ** rng.uniform(-4, -2)
        Kd = h / dt * 10 ** rng.uniform(-2, -0.5)
        Kp = Kd * 10 ** rng.uniform(0, 1.5)
        margin = gains.gain_margin(lambda c: gains.spectral_radius(
            gains.joint_loop_matrix(h, c * Kp, c * Kd, dt)))
        assert _jury_stable(h, margin * 0.99 * Kp, margin * 0.99 * Kd, dt)
        assert not _jury_stable(h, margin * 1.01 * Kp, margin * 1.01 * Kd, dt)


def test_margins_of_a_stack_are_each_loops_own_and_meet_the_jury_boundary():
    """gain_margins searches many loops at once (the checks' stacks): loops that are stable,
    capped and unstable at their own gains, mixed in one stack, each get the margin they
    get alone and the Jury boundary says they should."""
    rng = np.random.default_rng(11)
    h, dt = 10 ** rng.uniform(-3, 0, 24), 1e-3
    Kd = h / dt * 10 ** rng.uniform(-4, 1.2, 24)  # from far inside the margin cap to unstable
    Kp = Kd * 10 ** rng.uniform(0, 1.5, 24)
    stack = gains.gain_margins(lambda c: gains.spectral_radii(
        gains.joint_loop_matrices(h, c * Kp, c * Kd, dt)), len(h))
    alone = [gains.gain_margin(lambda c, i=i: gains.spectral_radius(
        gains.joint_loop_matrix(h[i], c * Kp[i], c * Kd[i], dt))) for i in range(len(h))]
    np.testing.assert_array_equal(stack, alone)
    assert (stack < 1).any() and (stack == 1e3).any() and ((stack > 1) & (stack < 1e3)).any()
    for i, margin in enumerate(stack):
        if 1e-4 < margin < 1e3:  # a boundary inside the searched range (below 1: the scan's step)
            step = 1.01 if margin >= 1 else 10 ** (4 / 40) * 1.001
            assert _jury_stable(h[i], margin * 0.99 * Kp[i], margin * 0.99 * Kd[i], dt)
            assert not _jury_stable(h[i], margin * step * Kp[i], margin * step * Kd[i], dt)


def test_a_delay_shrinks_the_margin():
    h, Kp, Kd, dt = 0.1, 200.0, 20.0, 1e-3
    plain = gains.gain_margin(lambda c: gains.spectral_radius(
        gains.joint_loop_matrix(h, c * Kp, c * Kd, dt)))
    delayed = gains.gain_margin(lambda c: gains.spectral_radius(
        gains.joint_loop_matrix(h, c * Kp, c * Kd, dt, delay=True)))
    assert 1 < delayed < plain


def _scara(mass=None, inertia=None, **adaptive):
    """The paper's SCARA as it was shipped before issue 12: no rotor inertia, and the
    wrist's Gamma_FD at 1.0 (the case whose unsafe wrist check-gains must flag)."""
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"})
    document["robot"]["armature"] = 0.0
    document["controllers"]["adaptive"]["Gamma_FD"] = [[10.0] * 2, [10.0] * 2, [100.0] * 2,
                                                       [1.0] * 2]
    if mass is not None:
        document["payload"]["mass"] = mass
    if inertia is not None:
        document["payload"]["inertia"] = inertia
    document["controllers"]["adaptive"].update(adaptive)
    return Scenario.from_dict(document, source=PAPER_SCARA)


def test_scara_with_a_payload_of_zero_inertia_is_flagged_and_diverges():
    """The shipped SCARA's wrist (H_44 = 9e-5 kg m^2 without payload inertia) against
    K_S = 1 at 1 kHz: check-gains names joint4 for every controller, and every controller
    indeed diverges on joint4."""
    scenario = _scara(mass=0.0, inertia=0.0)
    report = gains.check_scenario(scenario, payload_scale=1.0)
    unsafe = {(lp.controller, lp.joint) for lp in report.unsafe}
    assert {("pid", "joint4"), ("model_based", "joint4"), ("adaptive_paper", "joint4")} <= unsafe
    assert all(lp.joint in ("joint4", "all") for lp in report.unsafe)
    for controller in ("pid", "model_based"):
        with pytest.raises(apfc.SimulationDiverged, match="joint4"):
            apfc.simulate(scenario, controller)
    # the paper's law: the wrist's oscillation drives its estimates, and with them joint1,
    # past the runaway speed first (0.0475 s on the Rosenbrock step, before joint4 at 0.056 s)
    with pytest.raises(apfc.SimulationDiverged):
        apfc.simulate(scenario, "adaptive_paper")


def test_check_gains_command_names_the_joint_and_the_gain(capsys, tmp_path):
    bare = PAPER_SCARA.read_text().replace("[robot]\n", "[robot]\narmature = 0.0\n", 1)
    path = tmp_path / "bare_scara.toml"
    path.write_text(bare)
    assert main(["check-gains", str(PAPER_SCARA)]) == 0  # as shipped, with rotor inertia
    capsys.readouterr()
    assert main(["check-gains", str(path)]) == 1
    captured = capsys.readouterr()
    assert "joint4" in captured.err and "K_S" in captured.err
    assert "pid" in captured.out and "model_based" in captured.out


def test_gamma_I_margin_is_borne_out_by_simulation():
    """The sampled adaptation loop of I at the nominal payload: below its margin the run
    stays bounded, far above it the run diverges."""
    scenario = _scara(mass=2.34 * 1.0, inertia=0.0243)
    report = gains.check(scenario.robot_model(), scenario.reference_samples(), 1e-3,
                         (2.34, 0.0243), 25.0, scenario.controllers.K_S,
                         scenario.controllers.pid.model_dump(),
                         scenario.controllers.adaptive.model_dump())
    margin = next(lp.margin for lp in report.loops if lp.gain == "gamma_I")
    assert 5 < margin < 1e3
    apfc.simulate(_scara(gamma_I=2.0 * margin / 5), "adaptive_paper")  # does not raise
    with pytest.raises(apfc.SimulationDiverged):
        apfc.simulate(_scara(gamma_I=2.0 * margin * 20), "adaptive_paper")


def test_suggest_refuses_a_control_period_too_long_for_any_gain():
    scenario = _scara()
    with pytest.raises(ValueError, match=r"control period 0\.5 s is too long"):
        gains.suggest(scenario.robot_model(), 0.5, (2.34, 0.0243), scenario.reference_samples(),
                      [0.9, 0.45, 4.5, 0.045], [20.0, 10.0, 60.0, 1.0])


@pytest.mark.slow
@pytest.mark.parametrize("armature", [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.005]])
def test_suggested_gains_pass_the_check(armature):
    """suggest() over [0, 2x] payload, with and without rotor inertia on the wrist, gives
    gains that check() finds safe everywhere; without it the wrist's K_S is capped."""
    scenario = _scara()
    suggested = gains.suggest(scenario.robot_model(), 1e-3, (4.68, 0.0486),
                              scenario.reference_samples(), [0.9, 0.45, 4.5, 0.045],
                              [20.0, 10.0, 60.0, 1.0], armature=armature)
    assert not suggested.report.unsafe
    report = gains.check(scenario.robot_model(), scenario.reference_samples(), 1e-3,
                         (4.68, 0.0486), suggested.Lambda, suggested.K_S,
                         {"Kp": suggested.Kp, "Ki": suggested.Ki, "Kd": suggested.Kd},
                         {"Phi": suggested.Phi, "D_FM": suggested.D_FM,
                          "gamma_m": suggested.gamma_m, "gamma_I": suggested.gamma_I,
                          "Gamma_FS": suggested.Gamma_FS, "Gamma_FD": suggested.Gamma_FD,
                          "v_sw": 0.05}, armature=armature)
    assert min(lp.margin for lp in report.loops) >= gains.REQUIRED_MARGIN
    bounds = gains.inertia_bounds(scenario.robot_model(), scenario.reference_samples().q[::50],
                                  (4.68, 0.0486), armature)
    if armature[3] == 0.0:
        assert suggested.K_S[3] < gains.BANDWIDTH * bounds.h_mean[3]


@pytest.mark.parametrize("bad, message", [
    ({"payload_range": (-1.0, 0.0)}, "payload_range"),
    ({"payload_range": (1.0, math.nan)}, "payload_range"),
    ({"control_period": 0.0}, "control_period"),
])
def test_check_rejects_bad_input(bad, message):
    scenario = _scara()
    c = scenario.controllers
    arguments = {"control_period": 1e-3, "payload_range": (1.0, 0.01), **bad}
    with pytest.raises(ValueError, match=message):
        gains.check(scenario.robot_model(), scenario.reference_samples(),
                    arguments["control_period"], arguments["payload_range"], c.Lambda, c.K_S,
                    c.pid.model_dump(), c.adaptive.model_dump())


@pytest.mark.parametrize("path", sorted((PAPER_SCARA.parent).glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_passes_check_gains_with_a_period_of_delay(path, capsys):
    """The default controllers keep the margin with one period of delay; the paper's law
    with the paper's gains does not, and says so when asked (--controller adaptive_paper)."""
    assert main(["check-gains", str(path), "--delay"]) == 0, capsys.readouterr().err
    capsys.readouterr()
    assert main(["check-gains", str(path), "--delay", "--controller", "adaptive_paper"]) == 1
    assert "unsafe: adaptive_paper" in capsys.readouterr().err
