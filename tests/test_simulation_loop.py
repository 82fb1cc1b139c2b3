"""apfc.simulation.build_plant and closed_loop: the plant and the C++ loop that simulate
runs, for a caller (a study) that steps the plant itself or keeps every k-th instant of an
hour. Checked against simulate's own run of the same scenario, and the plant's start
against the reference."""

import copy
import tomllib

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import build_plant, closed_loop, simulate
from apfc.trajectory import RepeatedReference


def scenario(**edits) -> Scenario:
    document = tomllib.loads(PAPER_SCARA.read_text())
    document["timing"]["duration"] = 0.3
    for table, fields in edits.items():
        document.setdefault(table, {}).update(fields)
    return Scenario.from_dict(copy.deepcopy(document), source=PAPER_SCARA)


def test_the_plant_is_at_rest_at_the_references_start_with_the_timings_tolerance():
    experiment = scenario(timing={"plant_method": "rosenbrock2", "plant_tolerance": 1e-7}).build()
    plant = build_plant(experiment)
    np.testing.assert_array_equal(plant.q, experiment.reference.q[0])
    np.testing.assert_array_equal(plant.v, np.zeros(experiment.robot.nv))
    assert plant.tolerance == 1e-7


def test_closed_loop_on_one_reference_is_simulates_run_bit_for_bit():
    experiment = scenario().build()
    log = closed_loop(experiment, experiment.controller("model_based"), build_plant(experiment))
    run = simulate(experiment, "model_based")
    np.testing.assert_array_equal(log["t"], run.t)
    np.testing.assert_array_equal(log["q"], run.q)
    np.testing.assert_array_equal(log["tau"], run.tau)


def test_a_repeated_reference_runs_from_one_cycle_and_keeps_every_kth_instant():
    # three 0.1 s cycles, warming (friction drift on the plant), a row every 20 ms
    experiment = scenario(reference={"period": 0.1},
                          friction_thermal={"time_constant": 0.05}).build()
    assert isinstance(experiment.reference, RepeatedReference)
    start = experiment.reference.cycle.q[0]
    plant = build_plant(experiment)
    np.testing.assert_array_equal(plant.q, start)
    log = closed_loop(experiment, experiment.controller("model_based"), plant, log_every=20)
    run = simulate(experiment, "model_based")  # the tiled reference, every instant logged
    np.testing.assert_allclose(log["t"], run.t[::20], atol=1e-12)
    np.testing.assert_allclose(log["q"], run.q[::20], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(log["temperature"], run.temperature[::20], rtol=1e-12)
    assert (log["temperature"][-1] > log["temperature"][0]).any()  # the drift is on


def test_bad_input_is_named():
    experiment = scenario().build()
    with pytest.raises(ValueError, match="unknown plant 'bullet'"):
        build_plant(experiment, "bullet")
    for bad in (-1, 2.5, True):
        with pytest.raises(ValueError, match="log_every must be a whole number"):
            closed_loop(experiment, experiment.controller("pid"), build_plant(experiment),
                        log_every=bad)

