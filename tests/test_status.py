"""A finished run's status (apfc.simulation.status, docs/method.md §8): the rule against a numpy
re-statement of it, and on runs."""

import tomllib

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation.status import ESTIMATE_FACTOR, TRACKING_FACTOR, run_status
from apfc.controllers.variants import RATED_LOAD_FACTOR

DOCUMENT = tomllib.loads(PAPER_SCARA.read_text())


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


def bound(scenario):
    # Phi_i / Lambda_i straight from the file's numbers
    adaptive = DOCUMENT["controllers"]["adaptive"]
    return np.asarray(adaptive["Phi"]) / DOCUMENT["controllers"]["Lambda"]


@pytest.mark.parametrize("joint", range(4))
def test_a_joint_beyond_ten_times_its_layer_bound_lost_tracking(scenario, joint):
    below = 0.9 * TRACKING_FACTOR * bound(scenario)
    assert run_status(scenario, below)[0] == "ok"
    above = below.copy()
    above[joint] = 1.1 * TRACKING_FACTOR * bound(scenario)[joint]
    status, why = run_status(scenario, above)
    assert status == "tracking_lost" and scenario.robot_model().joint_names[joint] in why


@pytest.mark.parametrize("group", ["m", "I", "theta_FD", "theta_FS"])
def test_an_estimate_beyond_ten_times_its_physical_range_ran_away(scenario, group):
    m, inertia = DOCUMENT["payload"]["mass"], DOCUMENT["payload"]["inertia"]
    D_FM = np.asarray(DOCUMENT["controllers"]["adaptive"]["D_FM"])
    v_sw = DOCUMENT["controllers"]["adaptive"]["v_sw"]
    limits = {"m": RATED_LOAD_FACTOR * m, "I": RATED_LOAD_FACTOR * inertia,
              "theta_FD": D_FM.max(), "theta_FS": (4 * D_FM / v_sw).max()}
    inside = {k: 0.9 * ESTIMATE_FACTOR * v for k, v in limits.items()}
    tracking = np.zeros(4)
    assert run_status(scenario, tracking, inside)[0] == "ok"
    outside = {**inside, group: -1.1 * ESTIMATE_FACTOR * limits[group]}
    status, why = run_status(scenario, tracking, outside)
    assert status == "estimates_runaway" and f"|{group}^|" in why
    # lost tracking is said first
    lost = 2 * TRACKING_FACTOR * bound(scenario)
    assert run_status(scenario, lost, outside)[0] == "tracking_lost"


def test_the_shipped_runs_are_ok_and_a_law_that_cannot_track_says_so():
    from apfc.simulation import simulate

    document = {**DOCUMENT, "timing": {**DOCUMENT["timing"], "duration": 1.1}}
    good = simulate(Scenario.from_dict(document, source=PAPER_SCARA))
    assert good.metrics["status"] == "ok" and good.metrics["status_reason"] == ""
    # a PID with a hundredth of its gains follows nothing: the errors are its own
    weak = {**document, "controllers": {**document["controllers"], "pid": {
        k: (np.asarray(v) / 100).tolist() for k, v in document["controllers"]["pid"].items()}}}
    run = simulate(Scenario.from_dict(weak, source=PAPER_SCARA), "pid")
    per_joint = np.asarray(run.metrics["per_joint"]["E_A"])
    expected = "tracking_lost" if (per_joint > TRACKING_FACTOR * bound(None)).any() else "ok"
    assert run.metrics["status"] == expected == "tracking_lost"


def test_a_sweep_row_carries_the_runs_status_and_its_reason():
    from types import SimpleNamespace

    from apfc.sweep.results import FINISHED, STATUSES, ok_row
    from apfc.sweep.spec import Run

    run = Run("id", (("payload", 1.0),), "adaptive", "pinocchio")
    metrics = {"E_A": 1.0, "per_joint": {"E_A": [1.0]}, "rms_error": 1.0, "max_error": 1.0,
               "friction_share": 0.1, "status": "tracking_lost", "status_reason": "joint1: ..."}
    row = ok_row(run, SimpleNamespace(metrics=metrics))
    assert row["status"] == "tracking_lost" and row["message"] == "joint1: ..."
    assert row["E_A"] == 1.0 and set(FINISHED) < set(STATUSES)


def test_the_estimate_bounds_follow_the_rated_payload_not_the_true_one():
    """A near-zero true payload with the rated one given: an I^ at the rated inertia is no
    runaway; beyond ten times twice the rated inertia it is."""
    import copy

    document = copy.deepcopy(DOCUMENT)
    rated_mass, rated_inertia = document["payload"]["mass"], document["payload"]["inertia"]
    document["payload"].update(mass=0.01 * rated_mass, inertia=0.01 * rated_inertia,
                               rated_mass=rated_mass, rated_inertia=rated_inertia)
    tiny = Scenario.from_dict(document, source=PAPER_SCARA)
    errors = np.zeros(4)
    at_rated = {"m": rated_mass, "I": rated_inertia, "theta_FS": 0.0, "theta_FD": 0.0}
    assert run_status(tiny, errors, at_rated)[0] == "ok"
    beyond = {**at_rated, "I": 1.01 * ESTIMATE_FACTOR * RATED_LOAD_FACTOR * rated_inertia}
    assert run_status(tiny, errors, beyond)[0] == "estimates_runaway"


@pytest.mark.parametrize("field, value", [("rated_mass", -1.0), ("rated_inertia", float("nan"))])
def test_a_bad_rated_payload_is_named(field, value):
    import copy

    from apfc.errors import ScenarioError

    document = copy.deepcopy(DOCUMENT)
    document["payload"][field] = value
    with pytest.raises(ScenarioError, match=f"payload.{field}"):
        Scenario.from_dict(document, source=PAPER_SCARA)


def test_the_status_reads_the_largest_estimates_from_the_cores_statistics(monkeypatch):
    """simulate takes the largest |estimate| per group from the core's RunStatistics
    (every instant) instead of the logs: the same numbers as from the logged estimates."""
    import apfc.simulation as simulation
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import PAPER_SCARA
    from apfc.simulation.status import estimate_groups, largest_estimates

    logs = []
    run_closed_loop = simulation._core.run_closed_loop

    def keep(*args, **kwargs):
        logs.append(run_closed_loop(*args, **kwargs))
        return logs[-1]

    monkeypatch.setattr(simulation._core, "run_closed_loop", keep)
    scenario = Scenario.from_toml(PAPER_SCARA)
    for controller in ("adaptive_paper", "pid"):
        result = simulation.simulate(scenario, controller)
        from_core = estimate_groups(logs[-1]["statistics"]["largest_estimate"], 4)
        assert from_core == largest_estimates(result.estimates, 4)
        assert (from_core is None) == (controller == "pid")
