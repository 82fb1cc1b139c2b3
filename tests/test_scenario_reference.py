"""Scenario references: a back-and-forth reference of the wrong size or range is rejected,
and a CSV reference is checked against the timing and the robot, then drives the run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from apfc.simulation import simulate

from scenario_helpers import (  # noqa: F401 (doc is a fixture)
    csv_document, doc, gentle_reference, load, load_and_run)


# -- the reference -------------------------------------------------------------------------------


@pytest.mark.parametrize("field, value", [
    ("start", [-0.5, 0.6, 0.05]),
    ("start", [0.0] * 5),
    ("amplitude", [0.02, 0.02, 0.02]),
])
def test_a_reference_start_or_amplitude_of_the_wrong_length_is_rejected(
        tmp_path, doc, field, value):
    doc["reference"][field] = value
    with pytest.raises(ValueError, match=rf"reference\.{field} needs 4 values \(one per joint\)"):
        load_and_run(tmp_path, doc, "pid")


@pytest.mark.parametrize("field, value, match", [
    ("start", [0.0, math.nan, 0.0, 0.0], r"reference\.back_and_forth\.start\.1: .*finite"),
    ("amplitude", [0.0, 0.0, math.inf, 0.0],
     r"reference\.back_and_forth\.amplitude\.2: .*finite"),
    ("accel_fraction", 0.6, r"reference\.back_and_forth\.accel_fraction: .*less than or equal "
                            r"to 0\.5"),
    ("accel_fraction", 0.0, r"reference\.back_and_forth\.accel_fraction: .*greater than 0"),
])
def test_a_non_finite_or_out_of_range_reference_is_rejected(tmp_path, doc, field, value, match):
    doc["reference"][field] = value
    with pytest.raises(ValueError, match=match):
        load(tmp_path, doc)


def test_an_unknown_reference_kind_is_rejected(tmp_path, doc):
    doc["reference"]["kind"] = "sine"
    with pytest.raises(ValueError, match=r"reference: Input tag 'sine' found using 'kind' does "
                                         r"not match any of the expected tags: "
                                         r"'back_and_forth', 'csv'"):
        load(tmp_path, doc)


def test_a_reference_without_a_kind_is_rejected(tmp_path, doc):
    del doc["reference"]["kind"]
    with pytest.raises(ValueError, match=r"reference: Unable to extract tag using "
                                         r"discriminator 'kind'"):
        load(tmp_path, doc)


def test_a_csv_reference_with_back_and_forth_fields_is_rejected(tmp_path, doc):
    doc["reference"]["kind"] = "csv"
    with pytest.raises(ValueError, match=r"reference\.csv\.start: Extra inputs") as caught:
        load(tmp_path, doc)
    assert "reference.csv.path: Field required" in caught.value.details  # --verbose's list


def test_a_csv_reference_whose_file_is_missing_is_rejected(tmp_path, doc):
    csv_document(doc, "no_such_reference.csv")
    with pytest.raises(ValueError, match=r"cannot read reference CSV '.*no_such_reference\.csv'"):
        load_and_run(tmp_path, doc, "pid")


@pytest.mark.parametrize("row, column, cell", [(5, "q1", "nan"), (1, "t", "nan"),
                                               (201, "a3", "inf")])
def test_a_reference_with_nan_is_rejected(tmp_path, doc, row, column, cell):
    path = tmp_path / "reference.csv"
    gentle_reference().to_csv(path)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = cell
    lines[row] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    csv_document(doc)
    with pytest.raises(ValueError, match=rf"reference CSV '.*reference\.csv', line {row + 1}, "
                                         rf"column '{column}': '{cell}' is not finite"):
        load_and_run(tmp_path, doc, "pid")


def test_a_csv_reference_of_another_duration_is_rejected(tmp_path, doc):
    gentle_reference(duration=0.3).to_csv(tmp_path / "reference.csv")
    csv_document(doc)
    with pytest.raises(ValueError, match=r"reference CSV lasts 0\.3 s but timing\.duration is "
                                         r"0\.2 s"):
        load_and_run(tmp_path, doc, "pid")


def test_a_csv_reference_of_another_sample_step_is_rejected(tmp_path, doc):
    gentle_reference(dt=2e-3).to_csv(tmp_path / "reference.csv")
    csv_document(doc)
    with pytest.raises(ValueError, match=r"reference CSV '.*' has sample step .*, expected "
                                         r"dt = 0\.001"):
        load_and_run(tmp_path, doc, "pid")


def test_a_csv_reference_for_another_number_of_joints_is_rejected(tmp_path, doc):
    gentle_reference(n=3).to_csv(tmp_path / "reference.csv")
    csv_document(doc)
    with pytest.raises(ValueError, match=r"the reference has 3 joints, the robot 4"):
        load_and_run(tmp_path, doc, "pid")


@pytest.mark.parametrize("case", ["start", "csv", "K_S", "Gamma_FS"])
def test_loading_alone_rejects_a_bad_reference_or_gain_length(tmp_path, doc, case):
    if case == "start":
        doc["reference"]["start"] = [0.0, 0.0, 0.0]
    elif case == "csv":
        csv_document(doc, "no_such_reference.csv")
    elif case == "K_S":
        doc["controllers"]["K_S"] = [1.0, 2.0, 3.0]
    else:
        doc["controllers"]["adaptive"]["Gamma_FS"] = [[1.0] * 8] * 3
    with pytest.raises(ValueError):
        load(tmp_path, doc)


def test_a_valid_csv_reference_drives_the_run(tmp_path, doc):
    reference = gentle_reference()
    reference.to_csv(tmp_path / "reference.csv")
    csv_document(doc)
    scenario = load(tmp_path, doc)
    samples = scenario.reference_samples()
    np.testing.assert_array_equal(samples.q, reference.q)
    for controller in ("pid", "model_based"):
        result = simulate(scenario, controller)
        assert result.q_d.shape == reference.q.shape
        np.testing.assert_array_equal(result.q_d, reference.q)
        np.testing.assert_allclose(result.t, reference.t, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(result.q[0], reference.q[0])  # starts at q_d(0)
        assert result.metrics["max_error"] < 0.05


def test_a_csv_reference_with_positions_only_drives_the_run(tmp_path, doc):
    reference = gentle_reference()
    with open(tmp_path / "reference.csv", "w") as stream:
        stream.write("t,q0,q1,q2,q3\n")
        for t, q in zip(reference.t.tolist(), reference.q.tolist()):
            stream.write(",".join(repr(x) for x in [t, *q]) + "\n")
    csv_document(doc)
    result = simulate(load(tmp_path, doc), "pid")
    np.testing.assert_array_equal(result.q_d, reference.q)
