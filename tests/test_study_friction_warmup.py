"""The published warm-up study (apfc.studies.friction_warmup, docs/method.md §12.5) at a
reduced size: a few cycles of the SCARA instead of an hour, a row every few seconds. Its
rows are checked against the same scenario run through apfc.simulate (every sample logged)
and its scales against the temperature functions (12.2) with the published betas."""

import math

import numpy as np
import pytest

from apfc.scenario.friction_drift import REFRESH_TOLERANCE
from apfc.simulation import simulate
from apfc.studies import friction_warmup

ROBOT = "scara"
HOURS = 10.0 / 3600.0  # rounded up to whole 2.2 s cycles: 11 s
EVERY_MINUTES = 0.05  # a row every 3 s
# docs/method.md §12.2: Fc, Fs -20 % and Fv -50 % at the 20 K warm rise, from T_ref = 20 °C
BETA_FC = math.log(1 / 0.8) / 20.0
BETA_FV = math.log(2.0) / 20.0
AMBIENT = 20.0


@pytest.fixture(scope="module")
def result():
    return friction_warmup.warmup(ROBOT, HOURS, every_minutes=EVERY_MINUTES)


@pytest.fixture(scope="module")
def full_run():
    return simulate(friction_warmup.warmup_scenario(ROBOT, HOURS), "model_based")


def test_rows_are_the_logged_instants_with_every_joints_temperature_and_scales(result, full_run):
    n = len(result["joint_names"])
    assert n == full_run.temperature.shape[1]
    expected_t = np.arange(0.0, full_run.t[-1] + 1e-9, EVERY_MINUTES * 60.0)
    np.testing.assert_allclose(result["t"], expected_t, atol=1e-9)
    assert result["temperature"].shape == (len(expected_t), n)
    assert result["friction_scales"].shape == (len(expected_t), 4 * n)
    assert len(result["time_constant"]) == len(result["resistance"]) == n
    table = friction_warmup.format_table(result).splitlines()
    assert len(table) == 1 + len(expected_t)
    assert all(len(line.split(" | ")) == 1 + 2 * n for line in table)


def test_the_temperatures_equal_the_full_log_of_the_same_scenario(result, full_run):
    """The study repeats one cycle in the C++ loop; apfc.simulate runs the tiled reference."""
    rows = np.searchsorted(full_run.t, result["t"] - 1e-9)
    np.testing.assert_allclose(full_run.t[rows], result["t"], atol=1e-9)
    np.testing.assert_allclose(result["temperature"], full_run.temperature[rows], rtol=1e-12)
    # a moving joint has warmed above the cold start within the few cycles
    assert (result["temperature"][-1] > AMBIENT).all()


def test_the_scales_follow_the_published_temperature_functions(result):
    """(12.2): Fc's scale exp(-beta_Fc (T - T_ref)), Fv's exp(-beta_Fv (T - T_ref)), the
    scales in force within the refresh tolerance of them ((12.4a): a difference of logs)."""
    rise = result["temperature"] - AMBIENT
    scales = result["friction_scales"]
    within = REFRESH_TOLERANCE * 1.01
    np.testing.assert_allclose(np.log(scales[:, 0::4]), -BETA_FC * rise, rtol=0, atol=within)
    np.testing.assert_allclose(np.log(scales[:, 1::4]), -BETA_FC * rise, rtol=0, atol=within)
    np.testing.assert_allclose(np.log(scales[:, 2::4]), -BETA_FV * rise, rtol=0, atol=within)
    np.testing.assert_allclose(scales[:, 3::4], 1.0)
