"""docs/drift.md's generator (apfc.studies.drift_page): the page holds the numbers of the
JSON it is given, and the map's cells are the ratio of the two controllers' E_A."""

from apfc.robot.units import fmt
from apfc.studies import drift_page


def document(robot="panda", sensing="coarse"):
    return {"robot": robot, "sensing": sensing, "payload_events": True, "rows": [
        {"controller": "recommended", "window_E_A": [4e-4, 2.5e-4], "status": "ok"},
        {"controller": "friction_feedforward", "window_E_A": [3e-3, 3.5e-3], "status": "ok"}],
        "warm_constant": {"window_E_A": [3e-4, 2e-4], "status": "ok"},
        "goals": {"last_window_over_warm": 1.25, "tracking_relative_last": [0.08, None],
                  "beats_feedforward": [True]}}


def test_the_page_holds_the_documents_numbers():
    text = drift_page.page([document()], [], [])
    assert "### panda, coarse sensing" in text
    assert "| recommended law | 0.0004 | 0.00025 | ok |" in text
    assert "| recommended law, warm friction constant | 0.0003 | 0.0002 | ok |" in text
    # goal 1 over 1.2 gets no tick; the tracking per joint, "-" for a joint not compared,
    # ticked when every compared joint is within 10 %
    assert "| panda | coarse | 1.25 | 0.08, - ✓ | 1 of 1 |" in text


def test_the_map_cell_is_the_ratio_of_the_two_controllers():
    rows = [{"effect_scale": 1.0, "speed_scale": 0.5, "controller": "adaptive", "status": "ok",
             "E_A": 2e-4, "friction_tracking": 0.123},
            {"effect_scale": 1.0, "speed_scale": 0.5, "controller": "friction_feedforward",
             "status": "ok", "E_A": 8e-4, "friction_tracking": None}]
    text = drift_page.page([], [], rows)
    assert f"| 1 | {2e-4 / 8e-4:.2g} (tracking 0.12) |" in text


def diagnosis():
    names = ["coarse (the study's loop)", "coarse, no torque limits",
             "coarse, no limits, switching term off (D_FM -> 0)",
             "coarse, no limits, Phi >= 3 std of S's noise",
             "coarse, no limits, Phi >= 3 std, composite weight R x 10",
             "coarse, no limits, Phi >= 3 std, forgetting lambda_0 / 10",
             "coarse, no limits, tracking term only (composite weight 1e-6)",
             "coarse, no limits, exact velocity (positions still quantized)",
             "coarse, Phi >= 3 std of S's noise",
             "coarse, Phi >= 3 std of S's noise, composite on the applied torque",
             "coarse, Phi >= 3 std, R x 10, composite on the applied torque",
             "ideal sensing, the payload and the soak's payload events",
             "ideal sensing, the payload constant", "good (the study's loop)", "ideal sensing"]
    cases = [{"name": name, "relative": [0.5 - 0.04 * k, 0.05, 0.01 * k], "E_A_logged": 1e-4,
              "saturated_share": [0.01 * k, 0.0], "box_use": [0.01 * k, 0.02]}
             for k, name in enumerate(names)]
    relay = {"noise_layer": [0.2, 0.01], "Phi": [0.015, 0.06], "counts_per_period": [3.16, 10.0],
             "S_positive_share": [0.33, 0.5], "switching": [0.46, 0.0],
             "feedback": [-0.3, 0.0], "theta_FS": [0.33, 2.8], "true": [0.72, 2.9]}
    return {"robot": "scara", "minutes": 10.0, "tail": 120.0, "cases": cases,
            "floor": {"tangent_lines": [0.025, 0.61], "least_squares": [0.019, 0.043]},
            "relay": [{**relay, "wide_layer": False},
                      {**relay, "wide_layer": True, "Phi": [0.2, 0.06], "switching": [0.0, 0.0],
                       "theta_FS": [0.68, 2.8]}]}


def test_the_diagnosis_section_holds_its_numbers():
    warm = {"hours": 1.0, "rows": [
        {"name": "coarse, the recommended law", "relative": [0.45, 0.06], "E_A_logged": 2e-4},
        {"name": "coarse, changed", "relative": [0.09, 0.08], "E_A_logged": 3e-4}]}
    text = drift_page.page([], [], [], [{**diagnosis(), "warmup": warm}])
    assert "| coarse, the recommended law | 0.45, 0.06 | 0.0002 | - |" in text
    assert ("warm-up hour without a payload (coarse), the three changes give 0.09, 0.08 (within "
            "10 % on every joint) against the recommended law's 0.45, 0.06") in text
    assert "## Why the implied curve misses (goal 2)" in text
    assert "| coarse, no torque limits | 0.46, 0.05, 0.01 | 0.0001 | 0.01, 0 | - |" in text
    assert "| the scenario's (0.015) | 1 | 0.33 | 0.33 | 0.46 | -0.3 | 0.72 |" in text
    # joint 2's Phi (0.06) is above its noise (0.01): named with its worst case, 0.05
    assert ("(switching term off: 0.42). Joint 2, whose Φ is above its noise, is within 0.05 in "
            "every case without a payload.") in text
    assert "its tangent lines (8)-(9) at the law's v_sw give 0.025, 0.61" in text
    # the largest box use of any case (the last case's joint 1, 0.01 x 14)
    assert "The box: the largest |θ̂_FS| of any case is 0.14 of its face." in text
    # joint 3 with the payload constant (k = 12) and with its events (k = 11); ideal (k = 14)
    assert "with the payload constant joint 3 is 0.12 off, with the soak's payload events 0.11." \
        in text
    assert "under ideal sensing: -0.06." in text
    # lambda_0 / 10 (k = 5) against Phi >= 3 std (k = 3)
    assert "λ_0 / 10 gives joint 1 0.3 against 0.38." in text


def test_the_hold_finding_and_where_goal_2_is_met():
    # The stop-34 rows: the friction alone over the warm-up hour (within 10 %), the payload
    # constant with the signals held and linear, and the events with every option.
    d = diagnosis()
    d["cases"] += [
        {"name": drift_page.CONSTANT_HELD, "relative": [0.08, 0.12], "E_A_logged": 1e-5,
         "saturated_share": [0, 0], "payload_end": [0.0166, -0.002]},
        {"name": drift_page.CONSTANT_LINEAR, "relative": [0.08, 0.07], "E_A_logged": 1e-5,
         "saturated_share": [0, 0], "payload_end": [0.0068, 0.001]}]
    d["warmup"] = {"hours": 1.0, "rows": [
        {"name": drift_page.FRICTION_ALONE, "relative": [0.079, 0.052], "E_A_logged": 8e-6},
        {"name": drift_page.EVENTS_LINEAR, "relative": [0.09, 0.21], "E_A_logged": 2e-5},
        {"name": drift_page.COARSE_LINEAR, "relative": [0.16, 0.14], "E_A_logged": 2e-4},
        {"name": drift_page.HOUR_HELD, "relative": [0.089, 0.12], "E_A_logged": 1e-5},
        {"name": drift_page.HOUR_LINEAR, "relative": [0.087, 0.067], "E_A_logged": 1e-5}]}
    text = drift_page.page([], [], [], [d])
    assert ("Over the warm-up hour with the payload constant: the scara 0.089, 0.12 held, "
            "0.087, 0.067 linear (within 10 % on every joint).") in text
    assert ("the scara 0.079, 0.052 (within 10 % on every joint). With the payload constant"
            in text)
    assert ("on the scara, 0.08, 0.12 with the signals held (m̂ 1.7 % off), 0.08, 0.07 linear "
            "between samples (m̂ 0.68 % off; within 10 % on every joint)") in text
    assert ("the scara under good sensing 0.09, 0.21 (not within 10 % on every joint); the "
            "scara under coarse sensing 0.16, 0.14 (not within") in text
    assert "| " + drift_page.CONSTANT_HELD + " | 0.08, 0.12 | 1e-05 | 0, 0 | 0.017, -0.002 |" \
        in text
    # the goals' paragraph names it only when every arm's friction-alone row is within 10 %
    met = drift_page._findings([], [], [d])[-1]
    assert met.endswith("It is met, on every joint of the scara (at most 7.9 %), over the same "
                        "hour without the payload under good sensing with the velocity's lag "
                        "compensated. Under coarse sensing it is not met (the last findings "
                        "below; for presets that compensate the velocity's lag, the next "
                        "section).")
    d["warmup"]["rows"][0]["relative"] = [0.079, 0.11]
    assert "It is met" not in drift_page._findings([], [], [d])[-1]


def test_the_restart_finding_names_its_cases():
    d = diagnosis()
    d["cases"] += [
        {"name": drift_page.RESTARTED_IDEAL, "relative": [0.083, 0.28], "E_A_logged": 2e-5,
         "saturated_share": [0, 0]},
        {"name": drift_page.EVERY_OPTION, "relative": [0.082, 0.078], "E_A_logged": 2e-5,
         "saturated_share": [0, 0]}]
    d["warmup"] = {"hours": 1.0, "rows": [
        {"name": drift_page.FRICTION_ALONE, "relative": [0.079, 0.052], "E_A_logged": 8e-6},
        {"name": drift_page.EVERY_OPTION_HOUR.format(sensing="good"), "relative": [0.09, 0.08],
         "E_A_logged": 2e-5},
        {"name": drift_page.EVERY_OPTION_HOUR.format(sensing="coarse"),
         "relative": [0.16, 0.06], "E_A_logged": 2e-4}]}
    text = drift_page.page([], [], [], [d])
    # every option within 10 % over the hour with the events: the goals' paragraph says so
    assert ("with the payload's events (at most 9 %) when the law also knows the events' "
            "times") in drift_page._findings([], [], [d])[-1]
    # the events without the restart: the diagnosis's "ideal sensing, the payload and ..."
    # case (k = 11: 0.06, 0.05, 0.11)
    assert "the restart alone gives on the scara 0.083, 0.28 against 0.06, 0.05, 0.11" in text
    assert "over 10 minutes: the scara 0.082, 0.078 (within 10 % on every joint)." in text
    assert ("Over the warm-up hour with the events: the scara under good sensing 0.09, 0.08 "
            "(within 10 % on every joint); the scara under coarse sensing 0.16, 0.06 (not "
            "within 10 % on every joint).") in text


def test_the_compensated_section_gives_each_laws_goals_and_the_filter_scan():
    """Under a compensated preset: one goals row per law (warmup_soak.goals of each, a tick
    on the tracking only when every joint is within 10 %), each controller's hour against
    the plain preset's, and the filter scan's cells from the diagnosis."""
    plain = document(sensing="coarse")
    plain["rows"][0]["E_A_mean"], plain["rows"][1]["E_A_mean"] = 4e-4, 2e-3
    compensated = document(sensing="coarse_compensated")
    compensated["rows"] = [
        {"controller": "recommended", "window_E_A": [2e-4, 1e-4], "status": "ok",
         "E_A_mean": 1e-4, "friction_tracking": {"windows": [{"relative": [0.3, 0.2]},
                                                              {"relative": [0.12, 0.05]}]}},
        {"controller": "recommended_drift", "window_E_A": [2e-4, 0.9e-4], "status": "ok",
         "E_A_mean": 2e-4, "friction_tracking": {"windows": [{"relative": [0.3, 0.2]},
                                                              {"relative": [0.07, None]}]}},
        {"controller": "friction_feedforward", "window_E_A": [1e-3, 1e-3], "status": "ok",
         "E_A_mean": 1e-3}]
    compensated["warm_constant"] = {"window_E_A": [2e-4, 1e-4], "status": "ok"}
    compensated["warm_constants"] = {"recommended_drift": {"window_E_A": [2e-4, 1e-4],
                                                           "status": "ok"}}
    scan = diagnosis()
    scan["filter_scan"] = [{"cutoff": c, "relative": [r, 0.05], "E_A_logged": e,
                            "saturated_share": [0.42 if c == 200.0 else 0.0, 0.0]}
                           for c, r, e in ((200.0, 0.61, 2.8e-4), (50.0, 0.072, 3.5e-5))]
    text = drift_page.page([plain], [], [], [scan], [compensated])
    assert "## Sensing whose velocity estimate is compensated" in text
    assert "| panda | coarse_compensated | recommended law | 1 ✓ | 0.12, 0.05 | 1 of 1 |" in text
    assert ("| panda | coarse_compensated | "
            "recommended_drift (separation, linear signals, restart, event gate, layer over the "
            "noise) | 0.9 ✓ | 0.07, - ✓ | "
            "1 of 1 |") in text
    assert ("compensated over plain (runs that end ok in both): recommended law 0.25, friction "
            "feedforward (cold model) 0.5.") in text
    assert "within 10 % on no arm; not within on the panda under coarse_compensated (12 %)" in text
    assert "| 200 Hz | 0.61, 0.00028, 42 % |" in text and "| 50 Hz | 0.072, 3.5e-05, 0 % |" in text
    assert "### panda, coarse_compensated sensing" in text
    assert ("| recommended_drift (separation, linear signals, restart, event gate, layer over the "
            "noise), warm friction constant") in text
    # the goals' paragraph names the law that meets goal 2 under every compensated run
    assert ("Under the presets that compensate the velocity's lag, recommended_drift meets it "
            "on every arm under both (at most 7 %).") in text
    assert "Under the presets that compensate" not in drift_page.page([plain], [], [], [scan])
    assert "## Sensing whose velocity" not in drift_page.page([plain], [], [], [scan])


def test_what_is_left_is_a_table_of_each_change_per_arm_and_preset():
    d = diagnosis()
    d["warmup"] = {"hours": 1.0, "rows": [
        {"name": drift_page.COARSE_50, "relative": [0.07, 0.05]},
        {"name": drift_page.COARSE_50_EVERY, "relative": [0.07, 0.11]},
        {"name": drift_page.GOOD_EVERY, "relative": [0.09, 0.02]},
        {"name": drift_page.COARSE_50_EVERY + drift_page.COARSE_50_TRIES[1][1],
         "relative": [0.09, 0.1]}]}
    lines = drift_page._coarse_left_finding([d])
    lead, blank, header, rule, every, wide = lines[:6]
    assert blank == "" and lines[6] == ""
    assert "coarse_compensated meets goal 2: the scara's worst joint 0.07." in lead
    assert header == "| added to every option | scara, good_compensated | scara, coarse_compensated |"
    assert rule == "|---|---|---|"
    assert every == "| nothing | **0.09 (joint 1)** | 0.11 (joint 2) |"
    # 0.1 is within the goal's 10 %; a row the good preset did not run has an empty cell
    assert wide == "| Φ ≥ 3 std of S's noise |  | **0.1 (joint 2)** |"
    assert not any("λ_0/3" in line for line in lines)  # a row the diagnosis does not have
    d["warmup"]["rows"][1]["relative"] = [0.07, 0.1009]
    assert drift_page._coarse_left_finding([d])[4].endswith(" 0.101 (joint 2) |")
    d["warmup"]["rows"][1]["relative"] = [0.07, 0.1004]  # not "0.1", which reads as within
    assert drift_page._coarse_left_finding([d])[4].endswith(" 0.1004 (joint 2) |")
    assert drift_page._coarse_left_finding([diagnosis()]) == []


def test_what_is_left_says_which_change_meets_goal_2_on_every_arm_and_the_filter_order():
    words, gate_suffix = drift_page.COARSE_50_TRIES[-1]
    arms = []
    for robot, worst in (("scara", 0.09), ("panda", 0.098)):
        d = diagnosis()
        d["robot"] = robot
        d["warmup"] = {"hours": 1.0, "rows": [
            {"name": drift_page.COARSE_50, "relative": [0.07, 0.05]},
            {"name": drift_page.COARSE_50_EVERY, "relative": [0.07, 0.11]},
            {"name": drift_page.COARSE_50_EVERY + gate_suffix, "relative": [0.05, worst]},
            {"name": drift_page.GOOD_EVERY + gate_suffix, "relative": [0.05, 0.08]}]}
        arms.append(d)

    def close(arms):
        lines = drift_page._coarse_left_finding(arms)
        return lines[lines.index("", 2) + 1]

    assert close(arms).startswith(f"Under coarse_compensated, the goal is met on every arm with "
                                  f"{words}. Under both presets on every arm, it is met with "
                                  f"{words}.")
    arms[0]["warmup"]["rows"][3]["relative"] = [0.05, 0.2]
    assert "Under both presets on every arm, no row meets it." in close(arms)
    arms[1]["warmup"]["rows"][2]["relative"] = [0.05, 0.101]
    assert close(arms).startswith("Under coarse_compensated, no change meets the goal on every "
                                  "arm.")
    # the payload-constant rows: m^, I^ at the end under each filter, and the vertical joint
    arms[0]["warmup"]["rows"] += [
        {"name": drift_page.COARSE_50_CONSTANT, "relative": [0.07, 0.05, 0.33, 0.1],
         "payload_end": [-0.044, -0.071], "E_A_logged": 4e-5},
        {"name": drift_page.COARSE_50_CONSTANT + drift_page.SECOND_ORDER_SUFFIX,
         "relative": [0.07, 0.05, 0.13, 0.07], "payload_end": [0.016, 0.001],
         "E_A_logged": 3e-5}]
    finding = drift_page._filter_order_finding(arms)[0]
    assert ("on the scara, m̂ and Î end -4.4 % and -7.1 % off with the first-order filter and "
            "+1.6 % and +0.1 % with the second-order one, E_A 0.75× the first's.") in finding
    assert "follows m̂: 0.33 against 0.13." in finding
    assert "panda" not in finding  # it has no payload-constant rows
    assert drift_page._filter_order_finding([diagnosis()]) == []


def test_the_regression_finding_gives_each_states_payload_and_the_vertical_joint():
    d = diagnosis()
    d["warmup"] = {"hours": 1.0, "rows": [
        {"name": drift_page.COARSE_50_CONSTANT, "relative": [0.07, 0.05, 0.33, 0.1],
         "payload_end": [-0.044, -0.071]},
        {"name": drift_page.COARSE_50_CONSTANT + ", the instrument",
         "relative": [0.07, 0.07, 0.14, 0.07], "payload_end": [0.018, 0.00075]},
        {"name": drift_page.COARSE_50_CONSTANT + ", the desired state",
         "relative": [0.07, 0.08, 0.144, 0.07], "payload_end": [0.019, -0.002]},
        {"name": drift_page.GOOD_CONSTANT_HOLD, "relative": [0.09, 0.02, 0.067, 0.08],
         "payload_end": [0.0016, -0.0059]}]}
    [finding, blank] = drift_page._regression_finding([d])
    assert blank == ""
    assert ("on the scara, m̂ and Î end +1.8 % and +0.075 % with the instrument; +1.9 % and "
            "-0.2 % with W and y on the reference.") in finding
    assert "joint 3 is then 0.14 with the instrument and 0.14 with W and y on the reference, "\
        "against 0.067 under good_compensated (m̂ +0.16 %" in finding
    d["warmup"]["rows"].pop()  # without the good row: no sentence on the vertical joint
    assert "joint 3" not in drift_page._regression_finding([d])[0]
    assert drift_page._regression_finding([diagnosis()]) == []


def test_the_lag_and_noise_finding_gives_each_velocitys_payload_and_joint_3():
    d = diagnosis()
    constant = drift_page.COARSE_50_CONSTANT
    d["warmup"] = {"hours": 1.0, "rows": [
        {"name": constant + ", the instrument, the exact velocity",
         "relative": [0.06, 0.02, 0.052, 0.09], "payload_end": [0.005, -0.0054]},
        {"name": constant + ", the instrument", "relative": [0.07, 0.07, 0.14, 0.07],
         "payload_end": [0.018, 0.00075]}]}
    [finding, blank] = drift_page._lag_and_noise_finding([d])
    assert blank == ""
    assert ("on the scara, m̂ and Î end +0.5 % and -0.54 % on the exact velocity (joint 3 "
            "0.052); +1.8 % and +0.075 % on the coarse estimate (joint 3 0.14).") in finding
    d["warmup"]["rows"].pop()  # one velocity alone: nothing to compare
    assert drift_page._lag_and_noise_finding([d]) == []


def test_the_rules_speeds_are_those_the_diagnosis_rows_ran_with():
    """The closing sentence's speeds are the composite_min_speed of the diagnosis's cases
    with each rule (rows above v_sw; above the velocity's noise under coarse at 50 Hz and
    under good), as printed."""
    import numpy as np
    from apfc.robot.units import fmt
    from apfc.studies import friction_tracking_diagnosis as diagnosis

    v_sw, coarse, prismatic, good = drift_page._rule_speeds()
    scara = diagnosis.warm_arm("scara", payload=True)
    speeds = {}
    for key, case in (("v_sw", "coarse at 50 Hz, the payload and its events, lag compensated, "
                       "every option, the event gate, rows above v_sw"),
                      ("coarse", "coarse at 50 Hz, the payload and its events, lag "
                       "compensated, every option, rows above the velocity's noise"),
                      ("good", "good, the payload and its events, lag compensated, every "
                       "option, rows above the velocity's noise")):
        [row] = [c for c in diagnosis.WARMUP_CASES if c.name == case]
        run = diagnosis.case_scenario(scara, row, 1.0, np.full(4, 100.0))
        speeds[key] = np.asarray(run.controllers.adaptive.composite_min_speed, float)
    assert v_sw == fmt(speeds["v_sw"].min(), 2)
    assert coarse == f"{fmt(speeds['coarse'][0], 2)} rad/s"
    assert prismatic == f"{fmt(1e3 * speeds['coarse'][2], 2)} mm/s"  # joint 3 slides
    assert good == f"{fmt(1e3 * speeds['good'][0], 2)} mrad/s"


def test_docs_drift_md_is_the_page_of_the_committed_json():
    import json
    from pathlib import Path

    repo = Path(__file__).resolve().parent.parent
    results = repo / "docs" / "results" / "drift"

    def runs(name):
        return json.loads((results / name).read_text())["runs"]

    diagnoses = [json.loads(path.read_text()) for path in map(repo.joinpath, drift_page.DIAGNOSES)
                 if path.is_file()]
    expected = drift_page.page(runs("warmup.json"), runs("warmup-no-payload.json"),
                               json.loads((results / "drift_map.json").read_text()), diagnoses,
                               runs("warmup-compensated.json"))
    assert (repo / "docs" / "drift.md").read_text() == expected, \
        "docs/drift.md is stale: run `python -m apfc.studies.drift_page`"


def test_the_layer_sentence_names_the_joints_whose_phi_recommended_drift_widens():
    """The page's widened joints (recommended_drift's Phi, derived by the variant from the
    shipped preset) are the joints where the diagnosis's rule row, 3 std of S's noise under
    the preset's sensing fields, exceeds the scenario's Phi, with the same values."""
    from apfc import controllers
    from apfc.studies import friction_tracking_diagnosis as diagnosis

    sentence = drift_page._layer_widening(("scara",))
    arm = diagnosis.warm_arm("scara", payload=True)
    n = arm.build().robot.nv
    Phi = controllers.per_joint(arm.controllers.adaptive.Phi, n, "Phi")
    for preset, sensing, fields in (("coarse_compensated", "coarse", diagnosis.COARSE_COMPENSATED),
                                    ("good_compensated", "good", diagnosis.LAG_COMPENSATED)):
        noise = diagnosis.noise_layer(arm, sensing, fields)
        wider = [f"joint {j + 1} from {fmt(Phi[j], 2)} to {fmt(noise[j], 2)}"
                 for j in range(n) if noise[j] > Phi[j]]
        assert f"the scara's under {preset}: {', '.join(wider) or 'none'}" in sentence
    assert "joint 1 from 0.015" in sentence  # coarse sensing widens at least one joint
