"""The torque-variation split (apfc.studies.soak_torque_variation, docs/soak.md) at a reduced
size: the SCARA, two cycles instead of a minute, one variant. The split's applied torque
variation and E_A are checked against the soak's streamed statistics (the C++ loop's own
sums), and its feedback part against -K_S S with S recomputed with numpy from the logged
state and the reference (docs/method.md §3, S = e' + Lambda e)."""

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import soak, soak_torque_variation

SECONDS = 4.4  # two cycles
VARIANT = "recommended"


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def tau_max(scenario):
    return soak.torque_limits(scenario)


def test_the_applied_variation_and_E_A_equal_the_soaks_streamed_statistics(scenario, tau_max):
    shares = soak_torque_variation.shares(scenario, VARIANT, "coarse", SECONDS, tau_max)
    assert set(shares) == {"applied", "feedback", "switching", "rest", "E_A"}
    streamed = soak.soak(scenario, VARIANT, "coarse", SECONDS / 3600.0, tau_max)
    assert streamed.diverged_at is None
    assert shares["applied"] == pytest.approx(streamed.torque_variation, rel=1e-12)
    assert shares["E_A"] == pytest.approx(streamed.window_E_A[0], rel=1e-12)
    assert min(shares["feedback"], shares["switching"], shares["rest"]) > 0


def test_the_feedback_part_is_K_S_times_the_sliding_variable_from_the_logged_state(
        scenario, tau_max):
    """Ideal sensing: the controller's S is the true state's (v - v_d) + Lambda (q - q_d)."""
    shares = soak_torque_variation.shares(scenario, VARIANT, "ideal", SECONDS, tau_max)
    run_scenario = soak.soak_scenario(scenario, VARIANT, "ideal", SECONDS / 3600.0, tau_max)
    run = simulate(run_scenario, "adaptive_paper")
    reference = run_scenario.build().reference
    S = (run.v - reference.v[:len(run.t)]) + scenario.controllers.Lambda * (run.q - run.q_d)
    K_S = np.asarray(scenario.controllers.K_S)
    feedback = np.abs(np.diff(-K_S * S, axis=0)).sum()
    assert shares["feedback"] == pytest.approx(feedback, rel=1e-9)


def test_the_printed_table_has_a_pid_row_and_a_row_per_variant_for_each_sensing(capsys):
    soak_torque_variation.main([str(PAPER_SCARA), "--seconds", "2.2", "--variants",
                                "recommended,composite_explicit", "--sensing", "ideal,coarse"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["sensing", "controller"]
    rows = [line.split() for line in lines[1:]]
    assert [row[:2] for row in rows] == [
        ["ideal", "pid"], ["ideal", "recommended"], ["ideal", "composite_explicit"],
        ["coarse", "pid"], ["coarse", "recommended"], ["coarse", "composite_explicit"]]
    for row in rows:
        if row[1] != "pid":  # the three shares of the summed parts' variation add to 1
            assert sum(float(x) for x in row[3:6]) == pytest.approx(1.0, abs=2e-3)
