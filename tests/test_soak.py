"""The soak run (apfc.studies.soak) on the real closed loop: its scenario (sensing preset, torque
limits, payload events), its streamed statistics against the full log of the same run, a
shortened soak under coarse sensing, and the command line. The full hour is
`apfc soak src/apfc/scenario/shipped/paper_scara.toml --hours 1` (docs/soak.md)."""

import json

import numpy as np
import pytest

from apfc.studies import soak
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, sensing_table


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


def test_soak_scenario_uses_the_presets_limits_and_events(scenario):
    """One definition of each sensing preset (apfc.scenario.shipped), the torque limits as
    [actuation], a payload event every 30 s in [[payload_events]], whole cycles."""
    tau_max = np.array([50.0, 20.0, 90.0, 3.0])
    hours = 100.0 / 3600.0
    document = soak.soak_scenario(scenario, "recommended", "coarse", hours, tau_max)
    table = sensing_table("coarse", [False, False, True, False])
    assert {key: getattr(document.sensing, key) for key in table} == table
    assert document.actuation.torque_limit == tau_max.tolist()
    period = scenario.timing.duration
    assert document.timing.duration == pytest.approx(np.ceil(100.0 / period) * period)
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    assert [(e.t, e.mass / m, e.inertia / inertia) for e in document.payload_events] == [
        (30.0, 0.5, 0.5), (60.0, 1.5, 1.5), (90.0, 0.0, 0.0)]
    assert document.controllers.adaptive.regressor == "desired"  # the variant's overrides
    with pytest.raises(ValueError, match="--hours must be > 0"):
        soak.soak_scenario(scenario, "pid", "coarse", 0.0, tau_max)


def test_recommended_caps_theta_FD_at_its_face_and_keeps_it_there(scenario):
    """recommended_gradient = desired_composite with theta_FD in [0, THETA_FD_FACE D_FM],
    and recommended has the same face; over a short coarse-sensing soak theta^_FD climbs to
    that face (its law only grows) and the projection keeps it there, while
    desired_composite's climbs to D_FM."""
    D_FM = np.asarray(scenario.controllers.adaptive.D_FM)
    for name in ("recommended", "recommended_gradient"):
        bounds = soak.variant_modifications(scenario, name, "coarse")["theta_FD_bounds"]
        assert bounds[0] == 0.0
        np.testing.assert_allclose(bounds[1], soak.THETA_FD_FACE * D_FM)
    others = soak.variant_modifications(scenario, "desired_composite", "coarse")
    assert {k: v for k, v in others.items() if k != "theta_FD_bounds"} == {
        k: v for k, v in soak.variant_modifications(scenario, "recommended_gradient",
                                                     "coarse").items()
        if k != "theta_FD_bounds"}
    tau_max = soak.torque_limits(scenario)
    capped = soak.soak(scenario, "recommended", "coarse", 20.0 / 3600.0, tau_max)
    full = soak.soak(scenario, "desired_composite", "coarse", 20.0 / 3600.0, tau_max)
    assert capped.largest["theta_FD"] == pytest.approx(soak.THETA_FD_FACE * D_FM.max())
    assert full.largest["theta_FD"] == pytest.approx(D_FM.max())


def test_recommended_drift_is_the_recommended_law_with_its_options_and_a_layer_over_noise(
        scenario):
    """The variant for friction that drifts under a program that reports its grasps
    (docs/drift.md): recommended plus the separation (9.5c), the first-order hold (9.3a),
    the payload restart (9.5d) and the event gate, and a boundary layer Phi no narrower than
    3 std of the noise the sensing puts on S (the dead-zone rule); nothing else. Under
    ideal sensing the layer is the scenario's."""
    from apfc import controllers
    from apfc.controllers import variants
    from apfc.scenario.shipped import SENSING_PRESETS

    n = scenario.build().robot.nv
    Phi = controllers.per_joint(scenario.controllers.adaptive.Phi, n, "Phi")
    preset = SENSING_PRESETS["coarse"]
    noise = controllers.dead_zone_width(
        [preset["prismatic"] if slide else preset["revolute"]
         for slide in variants.prismatic_joints(scenario)],
        controllers.per_joint(scenario.controllers.Lambda, n, "Lambda"),
        scenario.timing.control_period, preset["velocity_filter"])
    for sensing, layer in (("coarse", np.maximum(Phi, noise)), ("ideal", Phi)):
        drift = soak.variant_modifications(scenario, "recommended_drift", sensing)
        base = soak.variant_modifications(scenario, "recommended", sensing)
        changed = {k: v for k, v in drift.items() if k not in base or not np.array_equal(
            np.asarray(v, dtype=object), np.asarray(base[k], dtype=object))}
        np.testing.assert_allclose(changed.pop("Phi"), layer, rtol=1e-15)
        assert changed == {"composite_friction_forgetting": variants.FRICTION_FORGETTING,
                           "composite_signal_hold": "first_order",
                           "composite_payload_restart": True, "composite_event_gate": True}
        assert set(base) <= set(drift)
    assert (noise > Phi).any(), "coarse sensing widens no joint's layer: the test shows nothing"


def test_soak_statistics_equal_the_full_log_of_the_same_run(scenario):
    """The soak's streamed E_A and torque variation equal numpy on the full log of the same
    scenario run through apfc.simulate (the tiled reference, every sample logged)."""
    from apfc.simulation import simulate

    tau_max = soak.torque_limits(scenario)
    hours = 35.0 / 3600.0
    streamed = soak.soak(scenario, "composite", "good", hours, tau_max)
    full = simulate(soak.soak_scenario(scenario, "composite", "good", hours, tau_max),
                    "adaptive_paper")
    assert streamed.diverged_at is None
    assert streamed.simulated == pytest.approx(full.t[-1] + 1e-3)
    assert streamed.window_E_A == pytest.approx([np.abs(full.e).mean()], rel=1e-12)
    assert streamed.torque_variation == pytest.approx(
        np.abs(np.diff(full.tau_applied, axis=0)).sum(), rel=1e-12)
    big = np.abs(full.estimates).max(axis=0)
    assert streamed.largest["m"] == big[0] and streamed.largest["I"] == big[1]
    # The plotted history is the full log's every 1000th sample, bit for bit.
    np.testing.assert_array_equal(streamed.history["m"], full.estimates[::1000, 0])
    # The plant's tolerance report (the SCARA's 1e-3, docs/method.md §2.1): the same run's
    # same splits, counted by the same plant in both
    assert streamed.plant_tolerance == full.metrics["plant_tolerance"]
    assert streamed.plant_tolerance["substeps"] == round(full.t[-1] / 1e-3)  # samples - 1


def test_short_soak_under_coarse_sensing(scenario):
    """Three payload events (90 s, a fourth at the end) with 14-bit encoders, a 200 Hz
    filter and torque limits: the recommended variant stays in its box and tracks better
    than the PID; the paper's law, unmodified, lets its estimates run far outside any
    physical range (the drift of docs/method.md §9: m^ past 20 times the payload in 90 s)."""
    tau_max = soak.torque_limits(scenario)
    hours = 90.0 / 3600.0
    runs = {name: soak.soak(scenario, name, "coarse", hours, tau_max)
            for name in ("pid", "recommended", "paper")}
    for run in runs.values():
        assert run.diverged_at is None
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    best = runs["recommended"]
    assert best.largest["m"] <= soak.RATED_LOAD_FACTOR * m
    assert best.largest["I"] <= soak.RATED_LOAD_FACTOR * inertia
    assert best.largest["theta_FD"] <= max(scenario.controllers.adaptive.D_FM)
    assert best.window_E_A[0] < runs["pid"].window_E_A[0]
    assert runs["paper"].largest["m"] > 10 * m
    # ... and its row says so (apfc.simulation.status): past 10 x the rated load 2 m is a runaway
    from apfc.simulation.status import ESTIMATE_FACTOR
    runaway = runs["paper"].largest["m"] > ESTIMATE_FACTOR * soak.RATED_LOAD_FACTOR * m
    if runaway:  # lost tracking is said first, else the runaway
        assert runs["paper"].status in ("tracking_lost", "estimates_runaway")
    assert runs["paper"].summary()["status"] == runs["paper"].status
    assert best.status == "ok" and runs["pid"].status == "ok"
    # The estimate history is sampled every second, with the payload's truth beside it.
    # (90 s are rounded up to whole 2.2 s cycles: 41 cycles, 90.2 s, t = 0, 1, ..., 90 s.)
    np.testing.assert_allclose(best.history["t"], np.arange(91.0), rtol=0, atol=1e-9)
    assert set(np.round(best.history["m_true"] / m, 6)) == {1.0, 0.5, 1.5, 0.0}


def test_soak_command_writes_the_table_json_and_plot(tmp_path, capsys):
    out = tmp_path / "soak"
    code = main(["soak", str(PAPER_SCARA), "--hours", str(35.0 / 3600.0), "--sensing", "good",
                 "--controllers", "pid,projection", "--out", str(out)])
    assert code == 0
    document = json.loads((out / "soak.json").read_text())
    assert [row["controller"] for row in document["rows"]] == ["pid", "projection"]
    assert (out / "estimates.png").stat().st_size > 10_000
    printed = capsys.readouterr().out
    assert "projection" in printed
    for row in document["rows"]:  # each run says whether its plant met the tolerance
        assert row["plant_tolerance"]["tolerance"] == 1e-3
        assert f"plant, {row['controller']}: plant_tolerance 0.001 " in printed


@pytest.mark.parametrize("argv, message", [
    (["--controllers", "pid,bogus"], "unknown controller"),
    (["--hours", "0"], "--hours must be > 0"),
    (["--show-variant", "nope"], "unknown adaptive variant 'nope'"),
])
def test_soak_command_rejects_bad_options(tmp_path, capsys, argv, message):
    code = main(["soak", str(PAPER_SCARA), "--out", str(tmp_path), *argv])
    assert code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("robot", ["paper_scara", "panda", "ur5"])
def test_recommended_identifies_the_payload_in_two_cycles(robot):
    """The composite goal (docs/soak.md): after two cycles with ideal sensing, m^ within 5 %
    and I^ within 20 % of the truth. The gradient variant, whose friction estimate still
    learns while it identifies, leaves the UR5's I^ on its lower face (0), the negative
    control for the least-squares gain (docs/method.md §9.5)."""
    from apfc.scenario.shipped import SCENARIO_DIR

    scenario = Scenario.from_toml(SCENARIO_DIR / f"{robot}.toml")
    found = soak.identification(scenario, "recommended")
    assert abs(found["m_error"]) <= 0.05 and abs(found["I_error"]) <= 0.20, found
    if robot == "ur5":
        gradient = soak.identification(scenario, "recommended_gradient")
        assert gradient["I_error"] < -0.5, gradient


def test_show_variant_prints_a_table_that_gives_the_variant(scenario, capsys):
    """`apfc soak SCENARIO --show-variant recommended`: the printed [controllers.adaptive],
    pasted into the scenario in place of its own, is the variant's table field for field."""
    import copy
    import tomllib

    assert main(["soak", str(PAPER_SCARA), "--show-variant", "recommended",
                 "--sensing", "coarse"]) == 0
    printed = tomllib.loads(capsys.readouterr().out)["controllers"]["adaptive"]
    document = copy.deepcopy(tomllib.loads(PAPER_SCARA.read_text()))
    document["controllers"]["adaptive"] = printed
    pasted = Scenario.from_dict(document, source=PAPER_SCARA)
    expected = soak.variant_scenario(scenario, "recommended", "coarse")
    assert pasted.controllers.adaptive == expected.controllers.adaptive
    assert printed["composite_gain"] == "information" and printed["composite_forgetting_scaled"]


def test_identify_runs_every_adaptive_variant_and_no_baseline(capsys, monkeypatch):
    """`apfc soak SCENARIO --identify` with its default --controllers (all): one row per
    adaptive variant in apfc.controllers.variants, none for the baselines. It crashed on the
    first baseline after friction_feedforward joined them (it sliced CONTROLLERS[2:]). The
    runs are replaced by their arguments, so the test checks the selection, not the law."""
    from apfc.controllers import variants

    ran = []
    monkeypatch.setattr(soak, "ideal_run", lambda scenario, variant: ran.append(variant) or 1e-3)
    monkeypatch.setattr(soak, "identification", lambda scenario, variant: {
        "m": 1.0, "m_error": 0.0, "I": 1.0, "I_error": 0.0})
    assert main(["soak", str(PAPER_SCARA), "--identify"]) == 0
    assert ran == list(variants.NAMES)
    printed = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    assert printed == list(variants.NAMES)


def test_identify_names_a_baseline_that_has_no_estimates(capsys):
    code = main(["soak", str(PAPER_SCARA), "--identify", "--controllers",
                 "friction_feedforward,recommended"])
    assert code == 2
    assert "friction_feedforward adapt(s) no estimates" in capsys.readouterr().err
