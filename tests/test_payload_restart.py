"""composite_payload_restart (docs/method.md (9.5d)): at each [[payload_events]] time the
default law's information form restarts (m, I)'s information and keeps the friction's. The
closed loop tells the controller at the control instant of the event, and nothing else
changes: without the field, or before the first event, the run is the default law's bit for
bit."""
from __future__ import annotations

import numpy as np
import pytest

from apfc.controllers import variants
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.simulation import build_plant, closed_loop

PICK_AND_PLACE = SCENARIO_DIR / "pick_and_place.toml"


def _estimates(restart: bool | None) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """(t, estimates at every control instant, the events' times) of the default law on the
    shipped pick-and-place scenario, with the field set to `restart` (None: absent)."""
    scenario = Scenario.from_toml(PICK_AND_PLACE)
    document = variants.scenario_document(scenario)
    if restart is not None:
        document["controllers"]["adaptive"]["composite_payload_restart"] = restart
    experiment = Scenario.from_dict(document, source=PICK_AND_PLACE).build()
    log = closed_loop(experiment, experiment.controller("adaptive"), build_plant(experiment),
                      log_every=1)
    return (np.asarray(log["t"]), np.asarray(log["estimates"]),
            [e.t for e in scenario.payload_events])


@pytest.fixture(scope="module")
def runs():
    return {key: _estimates(key) for key in (None, False, True)}


def test_without_the_field_or_with_it_false_the_run_is_the_default_law_s(runs):
    np.testing.assert_array_equal(runs[None][1], runs[False][1])


def test_the_restart_acts_at_the_first_event_s_control_instant(runs):
    t, plain, events = runs[None]
    restarted = runs[True][1]
    assert events, "the shipped pick-and-place scenario has payload events"
    dt = float(t[1] - t[0])
    first_event = int(np.ceil(events[0] / dt - 1e-9))  # the first instant at or after it
    differs = np.flatnonzero(np.any(restarted != plain, axis=1))
    # the estimates logged at instant k are those before step k: the restart at the event's
    # instant changes the estimates logged one instant later, and not one before
    assert differs.size and differs[0] == first_event + 1
    # the estimates are not touched by the restart itself: only the gain is
    np.testing.assert_array_equal(restarted[first_event], plain[first_event])
