"""The long-run path of the closed loop (cpp/include/apfc/sim/simulation.hpp): a repeated
reference, a thinned sample log and the streamed RunStatistics, checked against numpy on
the full log of the same short run, and bit for bit against the default path."""

from pathlib import Path

import numpy as np
import pytest

from apfc import _core
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA, sensing_table
from apfc.simulation import RUNAWAY_SPEED

CYCLES = 3


@pytest.fixture(scope="module")
def experiment():
    """The paper's SCARA over three cycles, coarse sensing, torque limits, two events."""
    document = Scenario.from_toml(PAPER_SCARA).model_dump(exclude={"source"})
    period = document["timing"]["duration"]
    document["timing"]["duration"] = CYCLES * period
    document["reference"]["period"] = period
    document["sensing"] = sensing_table("coarse", [False, False, True, False])
    document["actuation"] = {"torque_limit": [60.0, 20.0, 80.0, 2.0]}
    m, inertia = document["payload"]["mass"], document["payload"]["inertia"]
    document["payload_events"] = [{"t": 2.5, "mass": 0.5 * m, "inertia": 0.5 * inertia},
                                  {"t": 5.0, "mass": 1.5 * m, "inertia": 1.5 * inertia}]
    return Scenario.from_dict(document, source=Path(PAPER_SCARA)).build()


def run(experiment, reference, **options):
    plant = _core.PinocchioPlant(experiment.robot.core, experiment.payload.mass,
                                 experiment.payload.inertia,
                                 [f.core for f in experiment.friction],
                                 experiment.timing.plant_step)
    plant.reset(reference[0][0], np.zeros(experiment.robot.nv))
    return _core.run_closed_loop(
        plant, experiment.controller("adaptive_paper"), *reference, experiment.timing.control_period,
        experiment.timing.substeps, RUNAWAY_SPEED, sensing=experiment.sensing,
        actuation=experiment.actuation, payload_events=list(experiment.payload_events),
        **options)


@pytest.fixture(scope="module")
def full(experiment):
    r = experiment.reference
    return run(experiment, (r.q, r.v, r.a), statistics_window=1000)


def test_statistics_equal_numpy_on_the_full_log(full):
    e = full["q"] - full["q_d"]
    samples = len(e)
    stats = full["statistics"]
    windows = -(-samples // 1000)
    assert stats["samples"] == samples
    assert stats["window_abs_error"].shape == (windows, e.shape[1])
    expected_counts = np.minimum(1000, samples - 1000 * np.arange(windows))
    np.testing.assert_array_equal(stats["window_samples"], expected_counts)
    for w in range(windows):
        chunk = e[1000 * w:1000 * (w + 1)]
        np.testing.assert_allclose(stats["window_abs_error"][w], np.abs(chunk).sum(axis=0),
                                   rtol=1e-12)
        np.testing.assert_allclose(stats["window_squared_error"][w], (chunk ** 2).sum(axis=0),
                                   rtol=1e-12)
    np.testing.assert_allclose(stats["torque_variation"],
                               np.abs(np.diff(full["tau_applied"], axis=0)).sum(axis=0),
                               rtol=1e-12)
    np.testing.assert_array_equal(stats["largest_estimate"],
                                  np.abs(full["estimates"]).max(axis=0))
    # The torque limits bound somewhere, or the applied torque would be the commanded one.
    assert full["saturated"].any()


def test_a_repeated_reference_equals_the_tiled_one_bit_for_bit(experiment, full):
    r = experiment.reference
    cycle = (len(r.q) - 1) // CYCLES
    one = (r.q[:cycle + 1], r.v[:cycle + 1], r.a[:cycle + 1])
    repeated = run(experiment, one, samples=len(r.q), statistics_window=1000)
    for key in ("q", "v", "q_measured", "tau", "tau_applied", "estimates", "q_d"):
        np.testing.assert_array_equal(repeated[key], full[key], err_msg=key)
    for key, value in full["statistics"].items():
        np.testing.assert_array_equal(repeated["statistics"][key], value, err_msg=key)


@pytest.mark.parametrize("every", [7, 0])
def test_a_thinned_log_keeps_every_kth_row_and_the_same_statistics(experiment, full, every):
    r = experiment.reference
    thinned = run(experiment, (r.q, r.v, r.a), log_every=every, statistics_window=1000)
    for key in ("t", "q", "tau", "tau_applied", "S", "estimates"):
        expected = full[key][::every] if every else full[key][:0]
        np.testing.assert_array_equal(thinned[key], expected, err_msg=key)
    for key, value in full["statistics"].items():
        np.testing.assert_array_equal(thinned["statistics"][key], value, err_msg=key)


@pytest.mark.parametrize("option", ["samples", "log_every", "statistics_window"])
def test_negative_long_run_options_are_refused(experiment, option):
    r = experiment.reference
    with pytest.raises(ValueError, match="samples, log_every and statistics_window"):
        run(experiment, (r.q, r.v, r.a), **{option: -1})


def test_a_payload_event_after_the_repeated_run_is_refused(experiment):
    """The events are checked against the run's length, not the reference's."""
    r = experiment.reference
    cycle = (len(r.q) - 1) // CYCLES
    one = (r.q[:cycle + 1], r.v[:cycle + 1], r.a[:cycle + 1])
    # 2.5 s and 5.0 s lie beyond one 2.2 s cycle: refused without samples, accepted with.
    with pytest.raises(ValueError, match="payload_events"):
        run(experiment, one)
    assert run(experiment, one, samples=len(r.q), log_every=0)["statistics"]["samples"] == len(r.q)


def test_statistics_stop_at_a_divergence(experiment):
    """A run stopped by the runaway check: the statistics count the instants up to it and
    equal numpy on the partial log the exception carries."""
    r = experiment.reference
    plant = _core.PinocchioPlant(experiment.robot.core, experiment.payload.mass,
                                 experiment.payload.inertia,
                                 [f.core for f in experiment.friction],
                                 experiment.timing.plant_step)
    plant.reset(r.q[0], np.zeros(experiment.robot.nv))
    with pytest.raises(_core.SimulationDiverged) as caught:
        _core.run_closed_loop(plant, experiment.controller("pid"), r.q, r.v, r.a,
                              experiment.timing.control_period, experiment.timing.substeps,
                              0.05, statistics_window=100)  # 0.05 rad/s: a "runaway"
    log = caught.value.log
    stats = log["statistics"]
    samples = len(log["t"])
    assert 1 < samples < len(r.q)
    assert stats["samples"] == samples
    e = log["q"] - log["q_d"]
    sums = np.array([np.abs(e[i:i + 100]).sum(axis=0) for i in range(0, len(r.q), 100)])
    np.testing.assert_allclose(stats["window_abs_error"], sums, rtol=1e-12, atol=0)
    np.testing.assert_allclose(stats["torque_variation"],
                               np.abs(np.diff(log["tau_applied"], axis=0)).sum(axis=0),
                               rtol=1e-12)
