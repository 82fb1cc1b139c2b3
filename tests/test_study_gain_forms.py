"""The forms of the least-squares gain side by side (apfc.studies.gain_forms,
docs/method.md §9.5) at a reduced size: one cycle of paper_scara, ideal sensing. The
information form with the scaled forgetting is the recommended variant's own run (its
table's form), read from the run's logged estimates; the covariance form and the plain
forgetting are different laws."""

import numpy as np
import pytest

from apfc.controllers import variants
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import gain_forms


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def rows(scenario):
    return {form: gain_forms.two_cycles(scenario, "ideal", form, cycles=1)
            for form in gain_forms.FORMS}


def test_each_form_gives_the_errors_of_m_and_I_and_E_A(rows):
    for form, row in rows.items():
        assert set(row) == {"m", "I", "E_A", "status"}, form
        assert row["status"] == "ok" and np.isfinite(row["E_A"]) and row["E_A"] > 0
    assert len({row["I"] for row in rows.values()}) == len(rows)


def test_the_scaled_information_row_is_the_recommended_variants_run(scenario, rows):
    recommended = variants.scenario_with(scenario, "recommended", "ideal")
    assert recommended.controllers.adaptive.composite_gain == "information"
    assert recommended.controllers.adaptive.composite_forgetting_scaled
    document = recommended.model_dump(exclude={"source"})
    document["payload_events"] = []  # one cycle of 2.2 s: the ideal rows drop the events
    run = simulate(Scenario.from_dict(document, source=PAPER_SCARA), "adaptive_paper")
    assert rows["information_scaled"]["m"] == pytest.approx(
        run.estimates[-1, 0] / scenario.payload.mass - 1, rel=1e-12)
    assert rows["information_scaled"]["I"] == pytest.approx(
        run.estimates[-1, 1] / scenario.payload.inertia - 1, rel=1e-12)


def test_an_unknown_form_is_named(scenario):
    with pytest.raises(ValueError, match="unknown gain form 'gradient'"):
        gain_forms.two_cycles(scenario, "ideal", "gradient")
