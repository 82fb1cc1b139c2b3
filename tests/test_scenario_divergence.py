"""Runs of a scenario that diverge raise SimulationDiverged (naming the time and the joint)
instead of returning a Result."""

from __future__ import annotations

import re

import pytest

from apfc.simulation import SimulationDiverged, simulate

from scenario_helpers import SHORT, doc, load  # noqa: F401 (doc is a fixture)


# -- divergence ----------------------------------------------------------------------------------


@pytest.mark.parametrize("controller", ["model_based", "adaptive_paper"])
def test_a_diverging_run_raises_instead_of_returning(tmp_path, doc, controller):
    # K_S = 1e7 with a 1 kHz zero-order hold: the loop gain K_S dt / H is far beyond the
    # discrete stability limit, so the error grows by a large factor every period.
    doc["controllers"]["K_S"] = 1e7
    scenario = load(tmp_path, doc)
    assert issubclass(SimulationDiverged, RuntimeError)
    with pytest.raises(SimulationDiverged) as caught:
        simulate(scenario, controller)
    message = str(caught.value)
    time = re.search(r"t = ([0-9.eE+-]+)", message)
    assert time is not None, message
    assert 0.0 <= float(time.group(1)) <= SHORT
    assert re.search(r"joint '?(joint[1-4])'?", message), message


def test_a_diverging_pid_run_raises(tmp_path, doc):
    doc["controllers"]["pid"]["Kd"] = 1e7
    with pytest.raises(SimulationDiverged, match=r"t = .*joint'? ?'?joint[1-4]"):
        simulate(load(tmp_path, doc), "pid")
