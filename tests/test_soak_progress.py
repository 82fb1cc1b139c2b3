"""`apfc soak` shows progress with the simulated time (issue 22): run_closed_loop's progress
callback, and the soak's tqdm bar per controller.

Independent expectations: the control instants k dt of the run (the callback's times), the
same run without a callback (bit for bit), the soak's own length in whole cycles."""

from __future__ import annotations

import io

import numpy as np
import pytest
from tqdm import tqdm

from apfc import _core
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import RUNAWAY_SPEED
from apfc.studies import soak as soak_study


@pytest.fixture(scope="module")
def experiment():
    return Scenario.from_toml(PAPER_SCARA).build()


def run(experiment, progress=None, controller="adaptive", **options):
    """The paper's SCARA from rest, as apfc.simulation.simulate sets it up."""
    timing, reference, payload = experiment.timing, experiment.reference, experiment.payload
    plant = _core.PinocchioPlant(experiment.robot.core, payload.mass, payload.inertia,
                                 [f.core for f in experiment.friction], timing.plant_step,
                                 timing.plant_method)
    if timing.plant_tolerance is not None:
        plant.tolerance = timing.plant_tolerance
    plant.reset(reference.q[0], np.zeros(experiment.robot.nv))
    return _core.run_closed_loop(
        plant, experiment.controller(controller), reference.q, reference.v, reference.a,
        timing.control_period, timing.substeps, RUNAWAY_SPEED, None,
        sensing=experiment.sensing, actuation=experiment.actuation,
        payload_events=list(experiment.payload_events), progress=progress, **options)


def test_the_callback_gets_every_kth_instant_and_the_last(experiment):
    times = []
    log = run(experiment, times.append, progress_every=250)
    dt, last = experiment.timing.control_period, len(experiment.reference.t) - 1
    expected = [k * dt for k in range(250, last + 1, 250)]
    if last % 250:
        expected.append(last * dt)
    assert times == expected
    assert np.all(np.diff(times) > 0) and times[-1] == log["t"][-1]
    assert times[-1] == pytest.approx(experiment.timing.duration, rel=1e-12)


def test_by_default_the_callback_comes_about_every_simulated_second(experiment):
    times = []
    run(experiment, times.append)
    dt = experiment.timing.control_period
    second = round(1.0 / dt) * dt
    assert times[:-1] == pytest.approx([second * (i + 1) for i in range(len(times) - 1)])
    assert times[-1] == pytest.approx(experiment.timing.duration, rel=1e-12)


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


@pytest.mark.parametrize("controller", ["pid", "adaptive"])
def test_a_run_with_the_callback_is_the_run_without_bit_for_bit(experiment, controller):
    plain = run(experiment, controller=controller)
    reported = run(experiment, lambda t: None, controller=controller, progress_every=7)
    assert _equal(plain, reported)
    assert plain["estimates"].size == 0 or np.isfinite(plain["estimates"]).all()


class Stop(Exception):
    pass


@pytest.mark.parametrize("error", [Stop, KeyboardInterrupt])
def test_an_exception_in_the_callback_stops_the_run_and_propagates(experiment, error):
    times = []

    def progress(t):
        times.append(t)
        if t >= 1.0:
            raise error("stopped at 1 s")

    with pytest.raises(error, match="stopped at 1 s"):
        run(experiment, progress, progress_every=100)
    assert times[-1] == pytest.approx(1.0)  # the loop stopped at the call that raised
    assert len(times) == 10
    # Nothing is left broken: the next run is whole.
    assert _equal(run(experiment), run(experiment, lambda t: None))


def test_ctrl_c_during_a_run_stops_it_with_keyboard_interrupt(experiment):
    # The signal as a terminal's Ctrl-C sends it, from inside the run's third progress call,
    # under Python's own SIGINT handler, which a user's interpreter has (a pytest-xdist
    # worker replaces it).
    import signal

    times = []

    def progress(t):
        times.append(t)
        if len(times) == 3:
            signal.raise_signal(signal.SIGINT)

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            run(experiment, progress, progress_every=100)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(times) == 3


def test_a_negative_progress_every_is_refused(experiment):
    with pytest.raises(ValueError, match="progress_every"):
        run(experiment, lambda t: None, progress_every=-1)


# -- the soak ----------------------------------------------------------------------------------
HOURS = 4.0 / 3600.0  # two cycles of the paper's 2.2 s reference: 4.4 s


def test_the_soak_reports_its_simulated_time_up_to_its_duration():
    scenario = Scenario.from_toml(PAPER_SCARA)
    duration = soak_study.soak_duration(scenario, HOURS)
    assert duration == pytest.approx(2 * 2.2)  # whole cycles, at least the hours asked
    times = []
    soak_study.soak(scenario, "pid", "ideal", HOURS, np.full(4, 1e3), progress=times.append)
    assert np.all(np.diff(times) > 0) and times[-1] == duration  # the bar's total, exactly


def test_the_soak_bar_per_controller_reaches_the_simulated_duration():
    scenario = Scenario.from_toml(PAPER_SCARA)
    duration = soak_study.soak_duration(scenario, HOURS)
    stream = io.StringIO()
    names = ["pid", "paper"]
    results = soak_study.soak_all(scenario, names, "ideal", HOURS, np.full(4, 1e3),
                                  progress=True, file=stream)
    assert [r.controller for r in results] == names
    bars = [line for line in stream.getvalue().split("\n") if line.strip()]
    assert len(bars) == len(names)  # one bar a controller, each left on its own line
    total = tqdm.format_sizeof(duration)
    for index, (name, bar) in enumerate(zip(names, bars), start=1):
        final = bar.split("\r")[-1]
        assert final.startswith(f"soak {index}/{len(names)} {name}")
        assert "100%" in final and f"{total}/{total} [" in final and "sim s/s" in final
