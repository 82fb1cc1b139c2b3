"""apfc.studies.identification at a reduced size: the pre-sliding round trip on the SCARA
with good sensing (35 s of log, three `apfc` commands in their own processes), its rows
against the files the commands wrote, and a failing command named in one error."""

import json
import tomllib

import pytest

from apfc.studies import identification


@pytest.fixture(scope="module")
def presliding(tmp_path_factory):
    out = tmp_path_factory.mktemp("identification")
    return out, identification.presliding_round_trip("scara", "good", out)


@pytest.mark.slow
def test_the_pre_sliding_round_trip_has_a_row_per_joint_from_the_files(presliding):
    out, summary = presliding
    directory = out / "scara_good"
    identified = json.loads((directory / "identified.json").read_text())
    truth = tomllib.loads((directory / "excite.toml").read_text())["friction"]
    assert summary["robot"] == "scara" and summary["sensing"] == "good"
    assert [row["joint"] for row in summary["joints"]] == [t["joint"] for t in truth]
    for row, table, fitted in zip(summary["joints"], truth,
                                  identified["identification"]["presliding"]):
        for key in ("sigma0", "sigma1"):
            # the study's error, recomputed from the two files it read
            assert row[key]["true"] == table[key]
            assert row[key]["error"] == pytest.approx(fitted[f"{key}_fitted"] / table[key] - 1,
                                                      rel=1e-12, abs=1e-15)
        # docs/identification.md: with good sensing sigma0 comes within 0.1 % of the truth
        assert abs(row["sigma0"]["error"]) < 1e-3


def test_a_failing_command_stops_the_study_with_its_command_line(tmp_path):
    missing = tmp_path / "missing.toml"
    with pytest.raises(RuntimeError, match=r"apfc simulate .*missing.toml exited with 2"):
        identification.apfc(["simulate", str(missing)])
