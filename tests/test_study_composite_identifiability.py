"""The composite identifiability study (apfc.studies.composite_identifiability, docs/soak.md
"Why the UR5's I^ stayed at 0") at a reduced size: one cycle of the SCARA instead of two.
Its Python-stepped record is checked against the C++ loop (apfc.simulate) on the same
scenario, its batch fit against scipy's least squares on the same weighted rows, and its
recursive least squares with the full P against the closed form it must equal: the batch
solution regularized by the start P0^-1, (P0^-1 + X'RX)^-1 X'Ry."""

import copy
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA
from apfc.simulation import simulate
from apfc.studies import composite_identifiability, soak

VARIANT = "recommended_friction"
CYCLES = 1
SKIP = 0.2


@pytest.fixture(scope="module")
def scenario():
    return Scenario.from_toml(PAPER_SCARA)


@pytest.fixture(scope="module")
def found(scenario):
    return composite_identifiability.analyse(scenario, VARIANT, SKIP, CYCLES)


def test_the_result_has_every_estimator_for_m_and_I(found, scenario):
    n = scenario.robot_model().nv
    assert found["unknowns"] == 2 + 8 * n
    for key in ("final", "fit", "bias", "truth"):
        assert found[key].shape == (2,)
    assert set(found["recursive"]) == {"full P", "block-diagonal P"}
    samples = round(CYCLES * scenario.timing.duration / scenario.timing.control_period)
    assert found["rows"].shape == (samples, n, 2 + 8 * n)
    assert found["y"].shape == (samples, n)


def test_the_python_stepped_record_is_the_c_plus_plus_loops_run(scenario, found):
    """The record steps the controller and plant from Python; its last estimates (before
    the last step) are the C++ loop's logged row of that instant."""
    document = copy.deepcopy(soak.variant_scenario(scenario, VARIANT, "ideal")
                             .model_dump(exclude={"source"}))
    document["reference"]["period"] = document["timing"]["duration"]
    document["timing"]["duration"] = CYCLES * document["reference"]["period"]
    run = simulate(Scenario.from_dict(document, source=Path(scenario.source)), "adaptive_paper")
    last = len(found["y"]) - 1
    np.testing.assert_allclose(found["final"], run.estimates[last, :2], rtol=1e-9)


def weighted(found):
    rows, y, start = found["rows"][found["start"]:], found["y"][found["start"]:], found["start"]
    assert start == round(SKIP / 1e-3)
    root = np.sqrt(found["weight"])
    return ((rows * root[None, :, None]).reshape(-1, rows.shape[2]),
            (y * root[None, :]).reshape(-1))


def test_the_batch_fit_and_its_condition_are_scipys_on_the_same_rows(found):
    A, b = weighted(found)
    used = np.abs(A).sum(axis=0) > 0
    solution, *_ = scipy.linalg.lstsq(A, b, lapack_driver="gelsy")
    np.testing.assert_allclose(found["fit"], solution[:2], rtol=1e-6)
    singular = scipy.linalg.svdvals(A[:, used])
    assert found["condition"] == pytest.approx(singular[0] / singular[-1], rel=1e-9)


def test_recursive_least_squares_with_the_full_P_is_the_regularized_batch_solution(found):
    X = found["rows"].reshape(-1, found["unknowns"])  # every row, no skip
    R = np.tile(found["weight"], len(found["rows"]))
    y = found["y"].reshape(-1)
    information = np.diag(1.0 / (found["P0"] + 1e-15)) + X.T @ (R[:, None] * X)
    closed_form = np.linalg.solve(information, X.T @ (R * y))
    np.testing.assert_allclose(found["recursive"]["full P"][:2], closed_form[:2], rtol=1e-6)
    # the block-diagonal P drops the cross terms: a different estimate
    assert not np.allclose(found["recursive"]["block-diagonal P"][:2], closed_form[:2],
                           rtol=1e-6)
