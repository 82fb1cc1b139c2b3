"""The default law (docs/method.md §9.6, docs/default-law.md) on every shipped scenario:
under 14-bit encoders with one period of delay, and over the payload range [0, 2x], it
finishes with status ok and below the PID's E_A."""

import pytest

from apfc.controllers import registry
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIO_DIR, with_sensing
from apfc.simulation import simulate
from apfc.controllers.variants import scenario_document

SHIPPED = sorted(SCENARIO_DIR.glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_under_coarse_sensing_with_a_delay_it_tracks_and_beats_the_pid(path):
    scenario = with_sensing(path, "coarse_delay1")
    assert scenario.build().sensing.delay == 1
    pid = simulate(scenario, "pid").metrics
    default = simulate(scenario).metrics
    assert default["status"] == "ok", default["status_reason"]
    assert default["E_A"] < pid["E_A"]


@pytest.mark.parametrize("scale", [0.0, 2.0])
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_over_the_payload_range_it_tracks_and_beats_the_pid(path, scale):
    """The true payload scaled at t = 0 (an event): the controllers keep the nominal one."""
    scenario = Scenario.from_toml(path)
    document = scenario_document(scenario)
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    document["payload_events"] = [{"t": 0.0, "mass": scale * m, "inertia": scale * inertia}] + [
        {**e, "mass": scale * e["mass"], "inertia": scale * e["inertia"]}
        for e in document.get("payload_events") or []]
    run = Scenario.from_dict(document, source=path)
    default = simulate(run, registry.DEFAULT).metrics
    assert default["status"] == "ok", default["status_reason"]
    assert default["E_A"] < simulate(run, "pid").metrics["E_A"]
