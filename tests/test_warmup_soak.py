"""The warm-up soak (apfc.studies.warmup_soak, issue 19): its warm scenario, its true
curve and its goals against independent computations, and a reduced run end to end."""

import math

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.friction_drift import DEFAULT_AMBIENT, DEFAULT_BETA, REFRESH_TOLERANCE
from apfc.scenario.shipped import PAPER_SCARA
from apfc.studies import warmup_soak


@pytest.fixture(scope="module")
def scara():
    return Scenario.from_toml(PAPER_SCARA)


def test_the_warm_scenario_scales_every_parameter_of_every_joint(scara):
    n = scara.build().robot.nv
    scales = np.random.default_rng(1).uniform(0.4, 1.2, 4 * n)
    scales[1::4] = scales[0::4]  # Fs with Fc (equal betas), so that Fs > Fc stays
    warm = warmup_soak.warm_scenario(scara, scales).build()
    for k, (cold, hot) in enumerate(zip(scara.build().friction, warm.friction)):
        for index, p in enumerate(("Fc", "Fs", "Fv", "vs")):
            for side in ("positive", "negative"):
                expected = getattr(getattr(cold.core, side), p) * scales[4 * k + index]
                assert getattr(getattr(hot.core, side), p) == pytest.approx(expected, rel=1e-12)
    assert warm.friction_drift is None  # constant friction


def test_the_true_curve_is_the_static_curve_of_the_scaled_parameters(scara):
    experiment = scara.build()
    n = experiment.robot.nv
    t = np.array([0.0, 10.0])
    scales = np.ones((2, 4 * n))
    scales[1, 0::4], scales[1, 2::4] = 0.8, 0.5  # Fc and Fv of every joint, from t = 10 s
    curve = warmup_soak.true_curve(experiment, {"t_log": t, "friction_scales": scales})
    v = np.array([-0.3, 0.02, 0.4])
    for k, lugre in enumerate(experiment.friction):
        for time, (sc, sv) in ((5.0, (1.0, 1.0)), (12.0, (0.8, 0.5))):
            sides = [lugre.core.positive if x >= 0 else lugre.core.negative for x in v]
            Fc = np.array([s.Fc for s in sides]) * sc
            Fs, vs = np.array([s.Fs for s in sides]), np.array([s.vs for s in sides])
            Fv = np.array([s.Fv for s in sides]) * sv
            expected = np.sign(v) * (Fc + (Fs - Fc) * np.exp(-np.abs(v) / vs)) + Fv * v
            np.testing.assert_allclose(curve(time, k, v), expected, rtol=1e-12)


def test_the_goals_of_a_document():
    document = {"rows": [
        {"controller": "recommended", "window_E_A": [3.0, 2.0, 1.1],
         "friction_tracking": {"windows": [{"relative": [0.5]}, {"relative": [0.05]}]}},
        {"controller": "friction_feedforward", "window_E_A": [1.0, 2.5, 1.0]}],
        "warm_constant": {"window_E_A": [2.0, 1.0, 1.0]}}
    goals = warmup_soak.goals(document)
    assert goals["last_window_over_warm"] == pytest.approx(1.1)
    assert goals["tracking_relative_last"] == [0.05]
    assert goals["beats_feedforward"] == [True, False]  # windows after the first


def test_the_goals_of_another_law_read_its_own_rows_and_warm_run():
    """goals(document, law): the variant's row and its warm_constants entry, not the
    recommended law's (whose key, warm_constant, the first studies wrote)."""
    document = {"rows": [
        {"controller": "recommended", "window_E_A": [3.0, 2.0, 1.1]},
        {"controller": "recommended_drift", "window_E_A": [3.0, 0.9, 0.6],
         "friction_tracking": {"windows": [{"relative": [0.2]}, {"relative": [0.07]}]}},
        {"controller": "friction_feedforward", "window_E_A": [1.0, 1.0, 1.0]}],
        "warm_constant": {"window_E_A": [2.0, 1.0, 1.0]},
        "warm_constants": {"recommended_drift": {"window_E_A": [1.0, 1.0, 0.5]}}}
    goals = warmup_soak.goals(document, "recommended_drift")
    assert goals["last_window_over_warm"] == pytest.approx(1.2)
    assert goals["tracking_relative_last"] == [0.07]
    assert goals["beats_feedforward"] == [True, True]
    assert warmup_soak.goals(document)["last_window_over_warm"] == pytest.approx(1.1)
    assert warmup_soak.goals(document, "paper") == {}  # no row, no warm run


def test_merge_keeps_each_laws_warm_run():
    first = {"robot": "panda", "sensing": "coarse_compensated", "payload_events": True,
             "history": {}, "rows": [{"controller": "recommended", "window_E_A": [1.0]}],
             "warm_constant": {"window_E_A": [1.0]}}
    later = {**first, "rows": [{"controller": "recommended_drift", "window_E_A": [3.0]}],
             "warm_constants": {"recommended_drift": {"window_E_A": [2.0]}}}
    del later["warm_constant"]
    [run] = warmup_soak.merge([first, later])
    assert run["warm_constant"] == {"window_E_A": [1.0]}
    assert run["warm_constants"] == {"recommended_drift": {"window_E_A": [2.0]}}
    assert warmup_soak.goals(run, "recommended_drift")["last_window_over_warm"] == 1.5


def test_merge_keeps_both_laws_curves_on_the_same_instants():
    """A later run of another law adds its implied curves beside the first's when both are
    on the same instants (a merged file's history is already every 10 s, to 6 digits); on
    other instants its history replaces the first's."""
    def run(history):
        return {"robot": "scara", "sensing": "good", "payload_events": True, "rows": [],
                "history": history}

    def first():
        return run({"t": [0.0, 10.0], "true": [[1.0], [0.9]],
                    "implied_recommended": [[0.5], [0.8]]})

    raw = run({"t": [5.0 * k for k in range(721)], "true": [[1.0]] * 721,
               "implied_recommended_drift": [[0.7]] * 721})  # an hour every 5 s, unmerged
    [merged] = warmup_soak.merge([first(), raw])
    assert merged["history"]["t"][:3] == [0.0, 10.0, 20.0]  # thinned to 10 s
    assert "implied_recommended" not in merged["history"]  # other instants: replaced
    same = run({"t": [0.0, 10.0], "true": [[1.0], [0.91]],
                "implied_recommended_drift": [[0.6], [0.85]]})
    [merged] = warmup_soak.merge([first(), same])
    assert merged["history"]["true"] == [[1.0], [0.9]]  # the first run's truth stays
    assert merged["history"]["implied_recommended"] == [[0.5], [0.8]]
    assert merged["history"]["implied_recommended_drift"] == [[0.6], [0.85]]


def test_a_short_warm_up_end_to_end(scara):
    hours = 0.01
    document = warmup_soak.arm(scara, "ideal", hours, ("friction_feedforward", "recommended"))
    rows = {r["controller"]: r for r in document["rows"]}
    assert set(rows) == {"friction_feedforward", "recommended"}
    n = scara.build().robot.nv
    for row in rows.values():
        assert row["status"] == "ok" and len(row["window_E_A"]) == 1
        temperature, scales = np.array(row["temperature_end"]), np.array(row["friction_scales_end"])
        assert temperature.shape == (n,) and np.all(temperature >= DEFAULT_AMBIENT)
        assert np.any(temperature > DEFAULT_AMBIENT + 1e-3)  # the moving joints warm
        # (12.4) with the default betas, from the cold start (T_ref = T_amb): exp(-beta dT),
        # the scales in force within the refresh tolerance of it (docs/method.md §12.4)
        rise = temperature - DEFAULT_AMBIENT
        within = REFRESH_TOLERANCE * 1.01
        np.testing.assert_allclose(scales[2::4], np.exp(-DEFAULT_BETA["Fv"] * rise), rtol=within)
        np.testing.assert_allclose(scales[0::4], np.exp(-DEFAULT_BETA["Fc"] * rise), rtol=within)
    tracking = rows["recommended"]["friction_tracking"]
    assert tracking is not None and len(tracking["windows"]) == 1
    relative = tracking["windows"][0]["relative"]
    assert len(relative) == n and all(r is None or (math.isfinite(r) and r >= 0) for r in relative)
    assert rows["friction_feedforward"].get("friction_tracking") is None
    warm = document["warm_constant"]
    assert warm["status"] == "ok" and len(warm["window_E_A"]) == 1
    assert "last_window_over_warm" in warmup_soak.goals(document)


def test_the_end_of_run_tracking_equals_the_constant_curves_when_nothing_drifts(scara):
    """friction_tracking_at_end (simulate's metric with drift) reads the log's truth; with
    effect_scale 0 the truth is the constant friction, so it must equal friction_tracking
    against constant_static_curve over the same last 60 s."""
    import apfc
    from apfc.simulation import metrics

    document = scara.model_dump(exclude={"source"})
    document["friction_thermal"] = {"effect_scale": 0.0}
    document["reference"]["period"] = document["timing"]["duration"]
    document["timing"]["duration"] = 3 * document["timing"]["duration"]
    scenario = Scenario.from_dict(document, source=PAPER_SCARA)
    experiment = scenario.build()
    result = apfc.simulate(experiment, "adaptive")
    t = result.t
    tail = t >= t[-1] - min(metrics.END_WINDOW, t[-1] - t[0])
    expected = metrics.friction_tracking(
        t[tail], result.estimate_history()["theta_FS"][tail], result.v_sw,
        metrics.constant_static_curve(experiment.friction), float(t[tail][-1] - t[tail][0]),
        experiment.reference.v[:t.size][tail], t[tail])["windows"][-1]["relative"]
    np.testing.assert_allclose(result.metrics["friction_tracking"], expected, rtol=1e-12)


def test_apfc_soak_warmup_writes_the_document(tmp_path, capsys):
    import json

    from apfc.cli import main

    code = main(["soak", str(PAPER_SCARA), "--warmup", "--hours", "0.005", "--sensing", "ideal",
                 "--controllers", "friction_feedforward,recommended", "--out", str(tmp_path)])
    assert code == 0
    document = json.loads((tmp_path / "warmup.json").read_text())
    assert [r["controller"] for r in document["rows"]] == ["friction_feedforward", "recommended"]
    assert "goals: " in capsys.readouterr().out
    assert document["goals"] == warmup_soak.goals(document)


def test_apfc_soak_warmup_prints_each_laws_goals(tmp_path, capsys):
    """With another adaptive variant, the command prints that law's goals too, which equal
    warmup_soak.goals of the written document for that law."""
    import json

    from apfc.cli import main

    code = main(["soak", str(PAPER_SCARA), "--warmup", "--hours", "0.005", "--sensing",
                 "coarse_compensated", "--controllers", "friction_feedforward,recommended_drift",
                 "--out", str(tmp_path)])
    assert code == 0
    document = json.loads((tmp_path / "warmup.json").read_text())
    printed = [line for line in capsys.readouterr().out.splitlines()
               if line.startswith("goals, recommended_drift: ")]
    assert len(printed) == 1
    assert json.loads(printed[0].split(": ", 1)[1]) == warmup_soak.goals(document,
                                                                         "recommended_drift")
    assert document["warm_constants"]["recommended_drift"]["status"] == "ok"


def test_the_study_and_the_command_print_the_same_goal_lines(monkeypatch):
    """warmup_soak.goal_lines: the recommended law's goals first, then each other law with a
    warm constant-friction run, each the JSON of warmup_soak.goals; the study prefixes its
    arm and sensing."""
    import json

    document = {"rows": [], "warm_constants": {"recommended_drift": {}, "paper": {}}}
    calls = []

    def fake_goals(doc, law="recommended"):
        calls.append(law)
        return {"law": law}

    monkeypatch.setattr(warmup_soak, "goals", fake_goals)
    lines = warmup_soak.goal_lines(document, "scara coarse ")
    assert lines == ["scara coarse goals: " + json.dumps({"law": "recommended"}),
                     "scara coarse goals, recommended_drift: "
                     + json.dumps({"law": "recommended_drift"}),
                     "scara coarse goals, paper: " + json.dumps({"law": "paper"})]
    assert calls == ["recommended", "recommended_drift", "paper"]


def test_merge_keeps_one_run_per_arm_and_lends_the_figure_history():
    first = {"robot": "panda", "sensing": "coarse", "payload_events": True,
             "history": {"t": [0], "estimates_paper": [[1]], "t_paper": [0]},
             "rows": [{"controller": "paper", "friction_tracking": {"windows": [
                 {"relative": [0.1], "v_range": [[0, 1]]}]}}]}
    figure = {"robot": "panda", "sensing": "coarse", "payload_events": True,
              "history": {"t": [0, 5], "implied_recommended": [[1.0], [2.0]]},
              "rows": [{"controller": "recommended", "window_E_A": [1.0, 2.0]}],
              "warm_constant": {"window_E_A": [1.0, 1.0]}}
    other = {**first, "sensing": "good", "history": {"t": [0]}, "rows": []}
    runs = warmup_soak.merge([first, other, figure])
    assert [(r["robot"], r["sensing"]) for r in runs] == [("panda", "coarse"), ("panda", "good")]
    assert runs[0]["history"] == {"t": [0, 5], "implied_recommended": [[1.0], [2.0]]}
    assert runs[0]["rows"][0]["friction_tracking"]["windows"] == [{"relative": [0.1]}]
    # the later run's controller is added (it replaces a row of the same controller)
    assert [r["controller"] for r in runs[0]["rows"]] == ["paper", "recommended"]
    assert runs[0]["goals"] == {"last_window_over_warm": 2.0}
