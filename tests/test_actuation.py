"""The actuation stage (cpp/src/sim/sensing.cpp, docs/method.md §9): the delay between
measurement and applied torque, the rate limit and the torque limit, alone (against a
numpy reimplementation) and in the closed loop, and the input checks."""

import tomllib

import numpy as np
import pytest

from apfc import _core
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate

DT = 1e-3


def actuation(limit=None, rate=None, delay=0, n=3):
    s = _core.ActuationSettings()
    if limit is not None:
        s.torque_limit = np.asarray(limit, dtype=float)
    if rate is not None:
        s.torque_rate_limit = np.asarray(rate, dtype=float)
    return _core.Actuation(s, n, delay, DT)


def reference_drive(commands, limit, rate, delay):
    """The drive, written again: delay (primed with the first command), then rate, then
    magnitude limit."""
    delayed = np.vstack([np.repeat(commands[:1], delay, axis=0), commands])[:len(commands)]
    out = np.empty_like(commands)
    previous = None
    for k, wanted in enumerate(delayed):
        x = wanted.copy()
        if previous is not None:
            x = np.clip(x, previous - rate * DT, previous + rate * DT)
        x = np.clip(x, -limit, limit)
        out[k] = previous = x
    return out


def test_the_drive_matches_its_numpy_reimplementation_and_never_exceeds_its_limits():
    rng = np.random.default_rng(4)
    commands = np.cumsum(rng.normal(0, 3.0, size=(2000, 3)), axis=0)
    limit, rate = np.array([20.0, 5.0, np.inf]), np.array([1000.0, np.inf, 300.0])
    drive = actuation(limit, rate, delay=2)
    applied = np.array([np.array(drive.apply(c)) for c in commands])
    np.testing.assert_array_equal(applied, reference_drive(commands, limit, rate, 2))
    assert np.all(np.abs(applied) <= limit)
    assert np.all(np.abs(np.diff(applied, axis=0)) <= rate * DT * (1 + 1e-12))
    assert np.any(np.abs(applied[:, 0]) == limit[0])  # the limits did bind
    assert np.any(np.isclose(np.abs(np.diff(applied[:, 2])), rate[2] * DT, rtol=1e-9, atol=0))


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_a_delay_of_k_periods_shifts_the_torque_by_exactly_k_samples(delay):
    drive = actuation(delay=delay, n=2)
    commands = np.arange(20.0).reshape(10, 2) + 1.0
    applied = np.array([np.array(drive.apply(c)) for c in commands])
    np.testing.assert_array_equal(applied[delay:], commands[:len(commands) - delay])
    np.testing.assert_array_equal(applied[:delay], np.repeat(commands[:1], delay, axis=0))


def paper(**tables) -> Scenario:
    document = tomllib.loads(PAPER_SCARA.read_text())
    document.update(tables)
    return Scenario.from_dict(document)


def test_in_the_closed_loop_a_delay_shifts_the_applied_torque_by_exactly_k_samples():
    k = 3
    result = simulate(paper(sensing={"delay": k}), "pid")
    np.testing.assert_array_equal(result.tau_applied[k:], result.tau[:-k])
    np.testing.assert_array_equal(result.tau_applied[:k], np.repeat(result.tau[:1], k, axis=0))
    # the controller still sees the exact state
    np.testing.assert_array_equal(result.q_measured, result.q)


def test_in_the_closed_loop_the_applied_torque_respects_limit_and_rate_and_is_logged():
    limit = np.array([40.0, 8.0, 120.0, 0.5])
    rate = np.array([1000.0, 1000.0, 4000.0, 50.0])
    result = simulate(paper(actuation={"torque_limit": limit.tolist(),
                                       "torque_rate_limit": rate.tolist()}), "model_based")
    applied = result.tau_applied
    assert np.all(np.abs(applied) <= limit)
    assert np.all(np.abs(np.diff(applied, axis=0)) <= rate * DT * (1 + 1e-12))
    np.testing.assert_array_equal(applied, reference_drive(result.tau, limit, rate, 0))
    # the flags say where the magnitude limit bound; the share is their time average
    bound = np.abs(applied) == limit
    np.testing.assert_array_equal(result.saturated.astype(bool)[bound], True)
    share = np.array(result.metrics["saturated_share"])
    np.testing.assert_allclose(share, result.saturated[:-1].mean(axis=0))
    assert share.max() > 0.0  # this case saturates


@pytest.mark.parametrize("table, match", [
    ({"torque_limit": 0.0}, r"actuation.*torque_limit\[0\].*> 0"),
    ({"torque_limit": [10.0, -1.0, 10.0, 10.0]}, r"actuation.*torque_limit\[1\].*> 0"),
    ({"torque_rate_limit": [1e3, 1e3, 1e3, float("nan")]}, r"actuation.*torque_rate_limit\[3\]"),
    ({"torque_limit": [1.0, 2.0]}, r"actuation\.torque_limit.*4 numbers"),
    ({"torque_limits": 1.0}, r"actuation\.torque_limits.*Extra inputs"),
])
def test_a_bad_actuation_table_is_a_value_error_naming_the_field(table, match):
    with pytest.raises(ValueError, match=match):
        paper(actuation=table)
