"""Which plant a scenario runs on: the scenario's `plant` field unless the call names one;
an unknown controller or plant is a ValueError."""

from __future__ import annotations

import pytest

from apfc.simulation import simulate
from scenario_helpers import doc, load  # noqa: F401 (doc is a fixture)


def test_an_unknown_controller_or_plant_is_rejected(tmp_path, doc):
    scenario = load(tmp_path, doc)
    with pytest.raises(ValueError, match=r"unknown controller 'adaptve'"):
        simulate(scenario, "adaptve")
    with pytest.raises(ValueError, match=r"unknown plant 'bullet'"):
        simulate(scenario, "pid", plant="bullet")


def test_the_scenario_plant_field_chooses_the_plant_unless_the_call_names_one(tmp_path, doc):
    pytest.importorskip("mujoco")
    doc["timing"]["duration"] = 0.05
    doc["plant"] = "mujoco"
    scenario = load(tmp_path, doc)
    assert simulate(scenario, "pid").plant == "mujoco"
    assert simulate(scenario, "pid", plant="pinocchio").plant == "pinocchio"
