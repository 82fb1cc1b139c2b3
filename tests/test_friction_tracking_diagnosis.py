"""The goal-2 diagnosis (apfc.studies.friction_tracking_diagnosis): each case changes what
it says, the model's floor is the metric of docs/method.md §7.2 reimplemented in numpy, and
the robust term's relay on coarse velocity noise (the finding) is there on a short run."""

import numpy as np
import pytest

from apfc.studies import friction_tracking_diagnosis as diagnosis
from apfc.studies import soak


@pytest.fixture(scope="module")
def arm():
    return diagnosis.warm_arm("scara")


def test_the_warm_arm_has_no_payload_and_the_warm_friction(arm):
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA

    cold = Scenario.from_toml(PAPER_SCARA)
    assert arm.payload.mass == 0.0 and arm.payload.inertia == 0.0
    for warm, nominal in zip(arm.friction, cold.friction):
        np.testing.assert_allclose(warm.Fc, 0.8 * np.asarray(nominal.Fc), rtol=1e-15)
        np.testing.assert_allclose(warm.Fs, 0.8 * np.asarray(nominal.Fs), rtol=1e-15)
        np.testing.assert_allclose(warm.Fv, 0.5 * np.asarray(nominal.Fv), rtol=1e-15)
        np.testing.assert_allclose(warm.vs, nominal.vs, rtol=1e-15)


def test_each_case_changes_what_it_names(arm):
    tau_max = np.array([1.0, 2.0, 3.0, 4.0])
    study = diagnosis.case_scenario(arm, diagnosis.Case("study", "coarse"), 0.1, tau_max)
    np.testing.assert_array_equal(study.actuation.torque_limit, tau_max)
    # the recommended law's R = 1/K_S (docs/method.md §9.6), times 10
    ten = diagnosis.case_scenario(arm, diagnosis.Case("R", "coarse", weight_scale=10.0), 0.1,
                                  tau_max)
    np.testing.assert_allclose(ten.controllers.adaptive.composite_weight,
                               10.0 / np.asarray(arm.controllers.K_S), rtol=1e-15)
    free = diagnosis.case_scenario(arm, diagnosis.Case("free", "coarse", limits=False), 0.1,
                                   tau_max)
    np.testing.assert_array_equal(free.actuation.torque_limit, diagnosis.NO_LIMITS * tau_max)
    wide = diagnosis.case_scenario(arm, diagnosis.Case("wide", "coarse", wide_layer=True), 0.1,
                                   tau_max)
    Phi, widened = np.asarray(arm.controllers.adaptive.Phi), wide.controllers.adaptive.Phi
    noise = diagnosis.noise_layer(arm, "coarse")
    np.testing.assert_array_equal(widened, np.where(noise > Phi, noise, Phi))
    assert noise[2] < Phi[2] and np.all(noise[[0, 1, 3]] > Phi[[0, 1, 3]])  # coarse: 3 of 4
    exact = diagnosis.case_scenario(
        arm, diagnosis.Case("exact", "coarse", sensing_fields={"velocity": "exact"}), 0.1,
        tau_max)
    assert exact.sensing.velocity == "exact" and study.sensing.velocity == "difference"
    gradient = next(c for c in diagnosis.CASES if c.name.endswith("the gradient gain"))
    swapped = diagnosis.case_scenario(arm, gradient, 0.1, tau_max).controllers.adaptive
    assert swapped.composite_gain == "gradient" and not swapped.composite_forgetting_scaled
    assert study.controllers.adaptive.composite_gain == "information"
    assert swapped.composite_weight == study.controllers.adaptive.composite_weight
    assert study.controllers.adaptive.composite_friction_forgetting is None  # one rate
    separated = next(c for c in diagnosis.CASES if c.name.endswith("friction forgetting / 100"))
    slow = diagnosis.case_scenario(arm, separated, 0.1, tau_max).controllers.adaptive
    assert slow.composite_friction_forgetting == 0.01 * slow.composite_forgetting
    assert slow.composite_gain == "information" and slow.composite_forgetting_scaled
    unfiltered = next(c for c in diagnosis.CASES if c.name.endswith("without the filter"))
    sensing = diagnosis.case_scenario(arm, unfiltered, 0.1, tau_max).sensing
    good = diagnosis.case_scenario(arm, diagnosis.Case("good", "good"), 0.1, tau_max).sensing
    assert sensing.velocity == "exact" and np.all(np.asarray(sensing.velocity_filter) == 0.0)
    assert sensing.encoder_resolution == good.encoder_resolution
    assert np.all(np.asarray(good.velocity_filter) > 0.0)
    off = diagnosis.case_scenario(arm, diagnosis.CASES[2], 0.1, tau_max)
    # D_FM -> 0 leaves the box that the variant derived from the scenario's D_FM
    assert off.controllers.adaptive.theta_FS_bounds == study.controllers.adaptive.theta_FS_bounds
    assert np.max(off.controllers.adaptive.D_FM) == diagnosis.SWITCH_OFF


def test_the_noise_rules_follow_the_case_s_own_velocity_filter(arm):
    """A case's sensing fields (the 50 Hz filter of coarse_compensated) set the noise its
    Phi and its rows' speed are derived from: the velocity estimate's 3 std, differenced
    quantization through the filter, in numpy against the dead-zone rule at Lambda = 0."""
    from scipy import signal

    tau_max = np.array([1.0, 2.0, 3.0, 4.0])
    case = diagnosis.Case("rows", "coarse", sensing_fields=diagnosis.COARSE_COMPENSATED,
                          wide_layer=True, rows_above="noise")
    table = diagnosis.case_scenario(arm, case, 0.1, tau_max).controllers.adaptive
    at_50 = diagnosis.noise_layer(arm, "coarse", diagnosis.COARSE_COMPENSATED)
    assert np.all(at_50 < diagnosis.noise_layer(arm, "coarse"))  # 50 Hz against 200 Hz
    Phi = np.asarray(arm.controllers.adaptive.Phi)
    np.testing.assert_array_equal(table.Phi, np.maximum(Phi, at_50))
    # the velocity's noise: quantization res^2/12, the backward difference through the
    # bilinear low-pass at 50 Hz prewarped (scipy's bilinear at the analog corner
    # (2/dt) tan(pi f dt)), summed h^2
    dt, resolution = arm.timing.control_period, 2 * np.pi / 2 ** 14
    corner = 2.0 / dt * np.tan(np.pi * 50.0 * dt)
    b, a = signal.bilinear([1.0], [1.0 / corner, 1.0], fs=1.0 / dt)
    impulse = signal.lfilter(b, a, np.r_[1.0, -1.0, np.zeros(4000)] / dt)
    expected = 3.0 * np.sqrt(resolution ** 2 / 12.0 * np.sum(impulse ** 2))
    np.testing.assert_allclose(np.asarray(table.composite_min_speed)[[0, 1, 3]], expected,
                               rtol=1e-9)
    assert diagnosis.case_scenario(arm, diagnosis.Case("plain", "coarse"), 0.1,
                                   tau_max).controllers.adaptive.composite_min_speed is None


def test_rows_above_v_sw_take_the_law_s_smaller_switching_velocity(arm):
    tau_max = np.array([1.0, 2.0, 3.0, 4.0])
    table = diagnosis.case_scenario(arm, diagnosis.Case("v_sw", "coarse", rows_above="v_sw"),
                                    0.1, tau_max).controllers.adaptive
    v_sw = np.broadcast_to(np.asarray(arm.controllers.adaptive.v_sw, float), (4, 2))
    np.testing.assert_array_equal(table.composite_min_speed, v_sw.min(axis=1))
    with pytest.raises(ValueError, match="rows_above"):
        diagnosis.case_scenario(arm, diagnosis.Case("bad", "coarse", rows_above="v_s"), 0.1,
                                tau_max)


def test_the_floor_of_the_tangent_lines_is_the_metric_in_numpy(arm):
    """§7.2's relative error of constant estimates, by the trapezoidal rule on a dense grid
    of each visited side, split at v_sw, against the module's Gauss-Legendre metric."""
    floor = diagnosis.model_floor(arm)
    experiment = arm.build()
    cycle = getattr(experiment.reference, "cycle", experiment.reference)
    for joint in (0, 2):
        theta = np.asarray(experiment.true_theta_FS[joint])
        v_sw = np.asarray(experiment.v_sw[joint])
        friction = arm.friction[joint]
        gap2 = true2 = 0.0
        for side, sign in ((0, 1.0), (1, -1.0)):
            speeds = sign * cycle.v[:, joint]
            speeds = speeds[speeds >= 0.1 * v_sw[side]]
            lo, hi = speeds.min(), speeds.max()
            # (10) in magnitudes: d1 below v_sw, d2 above (the sign mirrors the - set)
            a1, b1, a2, b2 = theta[4 * side:4 * side + 4] * np.array([sign, 1, sign, 1])
            for a, b, (intercept, slope) in ((lo, v_sw[side], (a1, b1)),
                                              (v_sw[side], hi, (a2, b2))):
                v = np.linspace(a, b, 200001)
                Fc, Fs, vs, Fv = (np.asarray(getattr(friction, p))[side]
                                  for p in ("Fc", "Fs", "vs", "Fv"))
                true = Fc + (Fs - Fc) * np.exp(-v / vs) + Fv * v  # (7), magnitudes
                gap2 += np.trapezoid((intercept + slope * v - true) ** 2, v)
                true2 += np.trapezoid(true ** 2, v)
        assert floor["tangent_lines"][joint] == pytest.approx(np.sqrt(gap2 / true2), rel=1e-6)


def test_the_relay_supplies_friction_under_coarse_velocity_noise(arm):
    """The finding: at joint 1's positive cruise the coarse encoder's difference velocity
    is below its mean in most samples, so sat(S/Phi) with Phi far below the noise has a
    negative mean and the switching term supplies friction; with Phi at 3 std of the noise
    it supplies about none."""
    relay = diagnosis.relay_share(arm, "coarse", seconds=6.6)
    assert relay["S_positive_share"][0] < 0.45
    assert relay["switching"][0] > 0.25 * relay["true"][0]
    assert 3 < relay["counts_per_period"][0] < 3.5  # 1.21 rad/s at 2^14 counts per turn
    cured = diagnosis.relay_share(arm, "coarse", seconds=6.6, wide_layer=True)
    assert abs(cured["switching"][0]) < 0.05 * cured["true"][0]


def test_a_case_runs_and_reports_every_joint(arm):
    tau_max = soak.torque_limits(arm)
    row = diagnosis.run_case(arm, diagnosis.Case("ideal", "ideal"), 0.2, tau_max)
    assert len(row["relative"]) == 4 and all(0 <= x < 1 for x in row["relative"])
    assert len(row["saturated_share"]) == 4 and all(0 <= x <= 1 for x in row["saturated_share"])
    theta = np.asarray(row["theta_FS_end"])
    assert theta.shape == (4, 8)
    # the box is |theta_FS| <= 4 D_FM / v_sw (docs/method.md §9.6): the end is inside it
    face = 4 * np.asarray(arm.controllers.adaptive.D_FM) / 0.05
    assert np.all(row["box_use"] >= np.abs(theta).max(axis=1) / face - 1e-15)
    assert np.all(np.asarray(row["box_use"]) < 1)


def test_the_warm_up_case_is_the_warm_up_study_s_run():
    """The diagnosis's warm-up of the recommended law (no payload, coarse) runs what
    apfc.studies.warmup_soak runs, and its tracking error is the study's to round-off."""
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA
    from apfc.studies import warmup_soak

    hours = 0.03
    row = diagnosis.warmup("scara", hours, cases=diagnosis.WARMUP_CASES[:1], progress=False)[0]
    cold = warmup_soak.without_payload(Scenario.from_toml(PAPER_SCARA))
    result = soak.soak(cold, "recommended", "coarse", hours, soak.torque_limits(cold),
                       tables=warmup_soak.WARMUP, payload_events=False)
    study = warmup_soak.tracking(result, soak.variant_scenario(cold, "recommended", "coarse"))
    np.testing.assert_allclose(row["relative"], study["windows"][-1]["relative"], rtol=1e-9)


def test_the_filter_scan_at_50_hz_is_the_coarse_compensated_preset(arm):
    """The scan's cases are the coarse preset with the lag compensated at each cutoff; at
    50 Hz that is the shipped coarse_compensated preset field for field, but for the order
    of the compensation: the scan (stop 35) chose the cutoff with the first order, which the
    preset had until 2026-12-18."""
    from apfc.scenario.shipped import PAPER_SCARA, with_sensing

    tau_max = soak.torque_limits(arm)
    scanned = diagnosis.case_scenario(arm, diagnosis.filter_case(50.0), 0.1, tau_max).sensing
    preset = with_sensing(PAPER_SCARA, "coarse_compensated").sensing
    assert (scanned.velocity_lag_order, preset.velocity_lag_order) == (1, 2)
    assert scanned == preset.model_copy(update={"velocity_lag_order": 1})
    other = diagnosis.case_scenario(arm, diagnosis.filter_case(12.0), 0.1, tau_max).sensing
    assert other.velocity_filter == 12.0 and other.velocity_lag_compensation
    rows = diagnosis.filter_scan("scara", 0.05, cutoffs=(100.0, 25.0), progress=False)
    assert [r["cutoff"] for r in rows] == [100.0, 25.0]
    assert all(len(r["relative"]) == 4 and r["E_A_logged"] > 0 for r in rows)


def test_the_warm_up_keeps_the_rows_it_has_and_runs_the_missing_ones():
    """--add-warmup's `done`: a case already run over the same hours is its row as it was;
    only the others run (here one short case, which reports every joint)."""
    kept, new = diagnosis.WARMUP_CASES[0], diagnosis.WARMUP_CASES[1]
    earlier = {"name": kept.name, "relative": [0.5, 0.5, 0.5, 0.5]}
    rows = diagnosis.warmup("scara", 0.005, cases=(kept, new), progress=False,
                            done={kept.name: earlier})
    assert rows[0] is earlier
    assert rows[1]["name"] == new.name and len(rows[1]["relative"]) == 4


@pytest.mark.parametrize("argv, named", [(["--minutes", "-1"], "--minutes"),
                                         (["--minutes", "nan"], "--minutes"),
                                         (["--warmup-hours", "-2"], "--warmup-hours"),
                                         (["--add-warmup", "--json", "no/such.json"],
                                          "--add-warmup"),
                                         (["--add-filter-scan", "--json", "no/such.json"],
                                          "--add-filter-scan")])
def test_bad_arguments_get_a_one_line_error(argv, named, capsys):
    with pytest.raises(SystemExit):
        diagnosis.main(argv)
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert named in message and "error" in message
