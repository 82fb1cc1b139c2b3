"""apfc.studies.step_replay, at a reduced size: the recording's shape, the identity that the
default law is the recommended variant with the covariance form of its gain (docs/default-law.md),
and compare's relative difference against one made by hand."""

import numpy as np

from apfc.studies import step_replay


def test_a_short_recording_has_every_law_and_the_default_is_the_recommended_variant(tmp_path):
    recording = step_replay.record(steps=25)
    assert len(recording) == 2 * len(step_replay.ROBOTS) * len(step_replay.LAWS)
    for robot, nv in (("scara", 4), ("panda", 7)):
        assert recording[f"{robot}.paper.tau"].shape == (25, nv)
        # the estimates vector: m, I, theta_FS (8 a joint), theta_FD (2 a joint)
        assert recording[f"{robot}.paper.est"].shape == (25, 2 + 10 * nv)
        for kind in ("tau", "est"):  # the default law is the recommended variant's table
            assert np.array_equal(recording[f"{robot}.default.{kind}"],
                                  recording[f"{robot}.recommended.{kind}"])
        # and the laws are not all one: the other forms of the gain and the paper's law
        # adapt otherwise
        for other in ("least_squares", "information", "paper"):
            assert not np.array_equal(recording[f"{robot}.default.est"],
                                      recording[f"{robot}.{other}.est"]), other


def test_compare_gives_zero_for_equal_arrays_and_the_relative_difference_otherwise(tmp_path):
    a = {"x": np.array([[1.0, -4.0], [2.0, 3.0]]), "y": np.ones(3)}
    b = {"x": a["x"].copy(), "y": a["y"].copy()}
    b["x"][1, 0] += 2e-9
    differences = step_replay.compare(a, b)
    assert differences["y"] == 0.0
    assert np.isclose(differences["x"], 2e-9 / 4.0, rtol=1e-6)
    assert step_replay.compare(a, {"x": a["x"]})["y"] == float("inf")


def test_the_command_round_trips_and_names_a_bad_file(tmp_path, capsys):
    a = tmp_path / "a.npz"
    np.savez(a, x=np.arange(3.0))
    assert step_replay.main(["compare", str(a), str(a)]) == 0
    assert "bit for bit" in capsys.readouterr().out
    bad = tmp_path / "bad.npz"
    bad.write_text("not numpy")
    assert step_replay.main(["compare", str(a), str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.npz: not a replay file" in err
