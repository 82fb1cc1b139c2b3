"""Every shipped scenario keeps every controller stable with a payload anywhere in
[0, 2x] its nominal mass and inertia (issue 12): `apfc check-gains` finds it safe over that
range, and runs at its corners and inside it do not diverge. The same scenarios as they
were before their rotor inertia (and the SCARA wrist's Gamma_FD) were set are flagged and
diverge, so the check can fail."""

import tomllib

import numpy as np
import pytest

from apfc.gains import check_scenario
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_ORDERING_SCARA, PICK_AND_PLACE, SCENARIOS
from apfc.simulation import CONTROLLERS, SimulationDiverged, simulate

SHIPPED = {**SCENARIOS, "pick_and_place": PICK_AND_PLACE,
           "paper_ordering_scara": PAPER_ORDERING_SCARA}
# (mass scale, inertia scale): the corners of [0, 2]^2, the nominal point and a point between
SCALES = [(0.0, 0.0), (2.0, 0.0), (0.0, 2.0), (2.0, 2.0), (1.0, 1.0), (0.5, 1.5)]


def scaled(path, mass_scale, inertia_scale, **robot) -> Scenario:
    document = tomllib.loads(path.read_text())
    document["payload"]["mass"] *= mass_scale
    document["payload"]["inertia"] *= inertia_scale
    document["robot"].update(robot)
    return Scenario.from_dict(document, source=path)


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_check_gains_finds_every_shipped_scenario_safe_over_twice_its_payload(name):
    report = check_scenario(Scenario.from_toml(SHIPPED[name]), payload_scale=2.0)
    assert not report.unsafe, report.format()


@pytest.mark.parametrize("name", sorted(SHIPPED))
@pytest.mark.parametrize("mass_scale, inertia_scale", SCALES)
def test_no_controller_diverges_anywhere_in_the_payload_range(name, mass_scale, inertia_scale):
    scenario = scaled(SHIPPED[name], mass_scale, inertia_scale)
    for controller in CONTROLLERS:
        result = simulate(scenario, controller)  # raises SimulationDiverged otherwise
        # and it stays near the reference: bounded, not merely not yet diverged. (The PID
        # and the model-based controller, which do not know a doubled payload, lag by up
        # to 14 % of the SCARA quill's 0.1 m stroke until the integral term catches up.)
        travel = np.ptp(result.q_d, axis=0)
        assert np.all(np.max(np.abs(result.q - result.q_d), axis=0) < 0.25 * travel), \
            (controller, mass_scale, inertia_scale)


def test_without_rotor_inertia_the_bare_scara_is_flagged_and_diverges():
    bare = scaled(SCENARIOS["scara"], 0.0, 0.0, armature=0.0)
    unsafe = {(margin.controller, margin.joint) for margin in check_scenario(bare).unsafe}
    assert ("pid", "joint4") in unsafe and ("model_based", "joint4") in unsafe
    with pytest.raises(SimulationDiverged) as caught:
        simulate(bare, "pid")
    assert caught.value.joint == 3  # the wrist
