"""apfc.studies.payload_excitation: the batch fit's floor on (m, I), against independent
expectations: exact recovery when the true friction is two lines per direction, and the
own-torque residual of a column against a QR projection."""

import tomllib

import numpy as np
import pytest

from apfc.scenario import Scenario
from apfc.scenario import shipped
from apfc.studies import payload_excitation


def test_exact_recovery_when_the_friction_is_two_lines():
    """With Fs = Fc (no Stribeck dip; the schema wants Fs > Fc, so Fs = Fc (1 + 1e-12))
    each direction's static curve is the line Fc + Fv v, which the two-line model holds:
    the fit of the exact torque then recovers m and I and leaves no residual, to the
    1e-12 left of the dip and round-off."""
    document = tomllib.loads(shipped.PANDA.read_text())
    for table in document["friction"]:
        table["Fs"] = [fc * (1 + 1e-12) for fc in table["Fc"]]
    scenario = Scenario.from_dict(document, source=shipped.PANDA)
    result = payload_excitation.excitation(scenario)
    assert abs(result["m_error"]) < 1e-6 and abs(result["I_error"]) < 1e-6
    _, y, _ = payload_excitation.regression_rows(scenario)
    assert result["residual_rms"] < 1e-8 * np.sqrt(np.mean(y ** 2))
    # With the Stribeck dip the lines leave a residual, and m and I take part of it.
    dipped = payload_excitation.excitation(Scenario.from_toml(shipped.PANDA))
    assert dipped["residual_rms"] > 1e3 * result["residual_rms"]


def test_own_torque_is_the_column_orthogonal_to_the_others():
    """The I column's share that no other column can take, by an orthonormal basis of the
    others (numpy QR), equals the study's ratio times the fit's residual."""
    scenario = Scenario.from_toml(shipped.PANDA)
    X, y, truth = payload_excitation.regression_rows(scenario)
    X = X[:, np.abs(X).max(axis=0) > 0.0]
    Q, R = np.linalg.qr(np.delete(X, 1, axis=1))
    Q = Q[:, np.abs(np.diag(R)) > 1e-10 * np.abs(np.diag(R)).max()]
    own = (X[:, 1] - Q @ (Q.T @ X[:, 1])) * truth[1]
    result = payload_excitation.excitation(scenario)
    assert np.sqrt(np.mean(own ** 2)) == pytest.approx(
        result["I_ratio"] * result["residual_rms"], rel=1e-6)
    # Least squares leaves a residual orthogonal to every column.
    fit = np.linalg.lstsq(X, y, rcond=None)[0]
    assert np.abs(X.T @ (y - X @ fit)).max() < 1e-8 * np.abs(X.T @ y).max()
