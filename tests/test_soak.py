"""The soak run (apfc.soak): the emulated sensing against numpy, a shortened soak under
coarse sensing with payload events, and the command line. The full hour is
`apfc soak src/apfc/scenarios/paper_scara.toml --hours 1` (docs/method.md §9)."""

import json

import numpy as np
import pytest

from apfc import _core, controllers, soak
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenarios import PAPER_SCARA


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


def test_sensed_controller_quantizes_differentiates_filters_and_saturates(rng):
    """A PD law behind the emulated sensing equals the PD of numpy's quantized position,
    backward difference through the first-order filter, with the torque clamped."""
    n, dt, cutoff = 3, 1e-3, 150.0
    Kp, Kd = np.array([50.0, 80.0, 20.0]), np.array([2.0, 5.0, 1.0])
    resolution = np.array([1e-3, 0.0, 5e-4])  # joint 1: exact
    tau_max = np.array([0.5, 10.0, 0.2])
    inner = controllers.pid(n, Kp, 0.0, Kd, dt=dt)
    sensed = _core.SensedController(inner, resolution, cutoff, tau_max, dt)
    alpha = 1 - np.exp(-2 * np.pi * cutoff * dt)
    q_prev, v_m = None, np.zeros(n)
    for k in range(40):
        q = 0.1 * np.sin(0.3 * k + np.arange(n)) + rng.normal(0, 1e-3, n)
        q_d, v_d = 0.05 * np.ones(n), 0.1 * np.ones(n)
        q_m = np.where(resolution > 0, resolution * np.round(q / np.where(resolution > 0,
                                                                           resolution, 1)), q)
        q_prev = q_m if q_prev is None else q_prev
        v_m = v_m + alpha * ((q_m - q_prev) / dt - v_m)
        q_prev = q_m
        expected = np.clip(-(Kp * (q_m - q_d) + Kd * (v_m - v_d)), -tau_max, tau_max)
        tau, _ = sensed.step(0.0, q, np.full(n, 99.0), q_d, v_d, np.zeros(n))
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)


def test_sensed_controller_rejects_bad_sensing(scenario):
    inner = controllers.pid(2, 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="resolution"):
        _core.SensedController(inner, np.array([-1.0, 0.0]), 100.0, np.ones(2), 1e-3)
    with pytest.raises(ValueError, match="torque limit"):
        _core.SensedController(inner, np.zeros(2), 100.0, np.array([1.0, 0.0]), 1e-3)


def test_short_soak_under_coarse_sensing(scenario):
    """Three payload events (90 s) with 14-bit encoders, a 200 Hz filter and torque limits:
    the recommended variant stays in its box and tracks better than the PID; the paper's
    law, unmodified, lets its estimates run far outside any physical range (the drift of
    docs/method.md §9)."""
    tau_max = soak.torque_limits(scenario)
    hours = 90.0 / 3600.0
    runs = {name: soak.soak(scenario, name, "coarse", hours, tau_max)
            for name in ("pid", "recommended", "paper")}
    for run in runs.values():
        assert run.diverged_at is None
    m, inertia = scenario.payload.mass, scenario.payload.inertia
    best = runs["recommended"]
    assert best.largest["m"] <= soak.RATED_LOAD_FACTOR * m
    assert best.largest["I"] <= soak.RATED_LOAD_FACTOR * inertia
    assert best.largest["theta_FD"] <= max(scenario.controllers.adaptive.D_FM)
    assert best.window_E_A[0] < runs["pid"].window_E_A[0]
    assert runs["paper"].largest["m"] > 10 * soak.RATED_LOAD_FACTOR * m
    # The estimate history is sampled every second, with the payload's truth beside it.
    assert len(best.history["t"]) == 90
    assert set(np.round(best.history["m_true"] / m, 6)) == {1.0, 0.5, 1.5}


def test_soak_command_writes_the_table_json_and_plot(tmp_path, capsys):
    out = tmp_path / "soak"
    code = main(["soak", str(PAPER_SCARA), "--hours", str(35.0 / 3600.0), "--sensing", "good",
                 "--controllers", "pid,projection", "--out", str(out)])
    assert code == 0
    document = json.loads((out / "soak.json").read_text())
    assert [row["controller"] for row in document["rows"]] == ["pid", "projection"]
    assert (out / "estimates.png").stat().st_size > 10_000
    assert "projection" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--controllers", "pid,bogus"], "unknown controller"),
    (["--hours", "0"], "--hours must be > 0"),
])
def test_soak_command_rejects_bad_options(tmp_path, capsys, argv, message):
    code = main(["soak", str(PAPER_SCARA), "--out", str(tmp_path), *argv])
    assert code == 2
    assert message in capsys.readouterr().err
