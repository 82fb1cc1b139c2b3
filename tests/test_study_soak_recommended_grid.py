"""The R and lambda_0 grid of the recommended variant (apfc.studies.soak_recommended_grid,
docs/soak.md, docs/method.md §9.5) at a reduced size: the SCARA only, one grid point away
from the shipped setting, a two-cycle soak instead of 3 minutes. Its identification is
checked against a run whose [controllers.adaptive] is set by hand to that R and lambda_0
(the setting must reach the law), its E_A against numpy's mean |e| of the same soak run
through apfc.simulate, and its table cells are parsed back."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

from apfc.controllers import variants
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import soak, soak_recommended_grid

FACTOR, FORGETTING = 10.0, 0.5  # R = 10 / K_S, lambda_0 = 0.5 /s: neither the shipped value
HOURS = 4.4 / 3600.0  # two cycles


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def rows(scenario):
    return soak_recommended_grid.measure({"paper_scara": scenario}, [(FACTOR, FORGETTING)],
                                         "paper_scara", HOURS)


def by_hand(scenario: Scenario, cycles: int | None) -> Scenario:
    """recommended with R and lambda_0 written into its table, `cycles` cycles (None: the
    scenario's duration as it is)."""
    document = copy.deepcopy(variants.scenario_with(scenario, "recommended", "ideal")
                             .model_dump(exclude={"source"}))
    adaptive = document["controllers"]["adaptive"]
    assert adaptive["composite_forgetting"] != FORGETTING  # else the check could not fail
    adaptive["composite_weight"] = (FACTOR / np.asarray(scenario.controllers.K_S)).tolist()
    adaptive["composite_forgetting"] = FORGETTING
    if cycles is not None:
        document["reference"]["period"] = document["timing"]["duration"]
        document["timing"]["duration"] = cycles * document["reference"]["period"]
    return Scenario.from_dict(document, source=Path(scenario.source))


def test_the_grids_setting_reaches_the_law_and_is_restored(scenario, rows):
    assert variants.modifications is soak_recommended_grid._MODIFICATIONS
    [row] = rows
    assert (row["weight_factor"], row["forgetting"]) == (FACTOR, FORGETTING)
    found = row["identification"]["paper_scara"]
    final = simulate(by_hand(scenario, 2), "adaptive_paper").metrics["final_estimates"]
    assert found["m_error"] == pytest.approx(final["m"] / scenario.payload.mass - 1, rel=1e-12)
    assert found["I_error"] == pytest.approx(final["I"] / scenario.payload.inertia - 1,
                                             rel=1e-12)
    shipped = soak.identification(scenario, "recommended")  # outside the grid: as shipped
    assert shipped["m_error"] != found["m_error"]


def test_the_soaks_E_A_is_the_mean_error_of_the_same_soak(scenario, rows):
    tau_max = soak.torque_limits(scenario)
    soaked = soak.soak_scenario(scenario, "recommended", "coarse", HOURS, tau_max)
    document = soaked.model_dump(exclude={"source"})
    hand = by_hand(scenario, None).model_dump(exclude={"source"})
    document["controllers"]["adaptive"] = {
        **document["controllers"]["adaptive"],
        **{k: hand["controllers"]["adaptive"][k]
           for k in ("composite_weight", "composite_forgetting")}}
    run = simulate(Scenario.from_dict(document, source=Path(scenario.source)), "adaptive_paper")
    assert rows[0]["E_A"] == pytest.approx(np.abs(run.e).mean(), rel=1e-12)


def test_the_table_has_a_row_per_grid_point_and_its_cells_read_back(rows):
    lines = soak_recommended_grid.table(rows)
    assert lines[0] == "| R | lambda_0 | paper_scara: m^, I^ | SCARA coarse 3 min E_A |"
    assert len(lines) == 2 + len(rows) + 2  # the rows, then a blank line and the choice
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[:2] == ["10/K_S", "0.5/s"]
    m, inertia = (float(x) for x in re.findall(r"[-+][\d.e+-]+(?= %)", cells[2]))
    found = rows[0]["identification"]["paper_scara"]
    assert m == pytest.approx(100 * found["m_error"], rel=5e-3)
    assert inertia == pytest.approx(100 * found["I_error"], rel=5e-3)
    assert float(cells[3]) == pytest.approx(rows[0]["E_A"], rel=5e-3)


def test_the_choice_is_the_lowest_E_A_among_the_settings_that_meet_the_goal():
    """Made-up rows: the lowest E_A misses the goal's 20 % on I^ by a hair, so the second
    lowest is chosen; with no row meeting the goal there is no choice, and the page says so."""
    def row(factor, m_error, I_error, E_A):
        return {"weight_factor": factor, "forgetting": 0.1, "E_A": E_A,
                "identification": {"a": {"m_error": 0.0, "I_error": 0.0},
                                   "b": {"m_error": m_error, "I_error": I_error}}}

    rows = [row(1.0, 0.01, 0.10, 3e-4), row(0.1, -0.05, 0.20, 2e-4),
            row(0.01, 0.0, -0.2001, 1e-4)]
    assert soak_recommended_grid.chosen(rows) is rows[1]
    assert soak_recommended_grid.table(rows)[-1].endswith("R = 0.1/K_S, lambda_0 = 0.1/s.")
    assert soak_recommended_grid.chosen(rows[2:]) is None
    assert "none of the settings" in soak_recommended_grid.table(rows[2:])[-1]


def test_the_gain_option_reaches_the_law_and_has_its_own_markers(scenario):
    """--composite-gain: the grid's variant takes the other form of the gain (its two-cycle
    m^ differs from the variant's own form at the same R and lambda_0), and its table goes
    between markers of its own."""
    own = scenario.controllers.adaptive  # the scenario's table; the variant's form is the rule's
    forms = {}
    for gain in soak_recommended_grid.GAINS:
        [row] = soak_recommended_grid.measure({"paper_scara": scenario}, [(1.0, 0.1)],
                                              "paper_scara", HOURS, composite_gain=gain)
        forms[gain] = row["identification"]["paper_scara"]["m_error"]
    assert forms["least_squares"] != forms["information"]
    assert variants.modifications is soak_recommended_grid._MODIFICATIONS
    assert scenario.controllers.adaptive == own
    assert soak_recommended_grid.markers(None) == ("<!-- recommended grid: begin -->",
                                                   "<!-- recommended grid: end -->")
    assert soak_recommended_grid.markers("information")[0] == (
        "<!-- recommended grid information: begin -->")
