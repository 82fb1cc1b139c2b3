"""Without [sensing], [actuation] and payload events, the closed loop is the ideal one of
before they existed, bit for bit: E_A of every controller on every shipped scenario (rotor
inertia set to zero, the SCARA wrist's Gamma_FD at 1.0 and the semi-implicit Euler step at
1e-4 s, as the scenarios were then)
equals to the last bit the value the loop gave before (captured from commit 58330f1 with
`simulate(Scenario.from_toml(...), controller)`)."""

import tomllib

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import SimulationDiverged, simulate

BEFORE = {
    "scara": {"pid": 0.0026303929941164025, "model_based": 0.003493911893004656,
              "adaptive_paper": 0.0002526705961877983, "adaptive_robust": 0.0011287381831991304},
    "panda": {"pid": 0.005967689117022055, "model_based": 0.006121571058880302,
              "adaptive_paper": 0.0008519677503298415, "adaptive_robust": 0.00224040993973921},
    "ur5": {"pid": 0.0029620187171840277, "model_based": 0.004730896452195709,
            "adaptive_paper": 0.0006214246851121702, "adaptive_robust": 0.0014655806114981951},
}


def as_before(robot: str) -> Scenario:
    """The shipped scenario as it was at 58330f1: no rotor inertia, and the SCARA wrist's
    Gamma_FD at 1.0 (both changed so that every controller is stable over the payload
    range [0, 2x], tests/test_payload_range.py)."""
    document = tomllib.loads(SCENARIOS[robot].read_text())
    document["robot"]["armature"] = 0.0
    # the plant step of then: semi-implicit Euler at 1e-4 s (docs/method.md §2)
    # (without the plant_tolerance the SCARA's timing has had since, which it cannot take)
    document["timing"] = {**document.get("timing", {}), "plant_method": "semi_implicit_euler",
                          "plant_step": 1e-4}
    document["timing"].pop("plant_tolerance", None)
    if robot == "scara":
        document["controllers"]["adaptive"]["Gamma_FD"] = [10.0, 10.0, 100.0, 1.0]
    return Scenario.from_dict(document, source=SCENARIOS[robot])


@pytest.mark.parametrize("robot", sorted(BEFORE))
# the controllers of then (the paper's law is now adaptive_paper; the default law is new)
@pytest.mark.parametrize("controller", list(BEFORE["scara"]))
def test_ideal_loop_reproduces_the_results_of_before_bit_for_bit(robot, controller):
    result = simulate(as_before(robot), controller)
    assert result.metrics["E_A"] == BEFORE[robot][controller]
    # and the controller saw exactly the plant's state, the plant got exactly its torque
    np.testing.assert_array_equal(result.q_measured, result.q)
    np.testing.assert_array_equal(result.v_measured, result.v)
    np.testing.assert_array_equal(result.tau_applied, result.tau)
    assert not result.saturated.any() and not result.rate_limited.any()


def test_a_divergence_keeps_time_joint_and_the_logs_up_to_it():
    document = tomllib.loads(SCENARIOS["scara"].read_text())
    document["robot"]["armature"] = 0.0
    document["payload"] = {"mass": 0.0, "inertia": 0.0}  # no payload, no armature: unstable wrist
    with pytest.raises(SimulationDiverged) as caught:
        simulate(Scenario.from_dict(document), "pid")
    error = caught.value
    log = error.log
    assert 0.0 < error.time < 2.2 and 0 <= error.joint < 4
    assert f"t = {error.time:g}" in str(error) or f"{error.time:.4g}"[:4] in str(error)
    samples = len(log["t"])
    assert 1 <= samples < 2201
    assert log["t"][-1] <= error.time < log["t"][-1] + 1e-3 + 1e-12
    for name in ("q", "v", "q_measured", "tau", "tau_applied", "S", "estimates"):
        assert log[name].shape[0] == samples, name
    assert np.all(np.isfinite(log["q"]))
    partial = error.result  # the same logs as a Result
    np.testing.assert_array_equal(partial.q, log["q"])
    assert partial.controller == "pid" and partial.t[-1] == log["t"][-1]
