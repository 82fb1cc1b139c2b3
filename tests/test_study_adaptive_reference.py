"""The refactoring harness (apfc.studies.adaptive_reference, docs/performance.md "The runs
are the same") at a reduced size: one cycle of the SCARA, two variants and one registered
controller, no soak rows. Two recordings of the same build compare equal bit for bit; an
entry moved by one ulp is named at rtol 0 and passes at rtol 1e-12."""

import numpy as np
import pytest

from apfc.studies import adaptive_reference

KW = dict(soak_rows=False, robots=("scara",), variants=("paper", "pid"),
          controllers=("pid",), seconds=2.2)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    a, b = tmp_path_factory.mktemp("a"), tmp_path_factory.mktemp("b")
    adaptive_reference.record(a, **KW)
    adaptive_reference.record(b, **KW)
    return a, b


def test_the_record_holds_every_log_of_every_run(recorded):
    steps = np.load(recorded[0] / "steps_scara.npz")
    expected = {f"{run}/{key}" for run in ("paper", "pid", "registry:pid")
                for key in adaptive_reference.LOGS}
    assert expected <= set(steps.files)
    assert steps["paper/tau"].shape == (2201, 4)  # 2.2 s at 1 kHz, both ends
    assert not (recorded[0] / "soak.json").exists()


def test_two_records_of_one_build_are_equal_and_one_ulp_is_named(recorded, tmp_path, capsys):
    a, b = recorded
    assert adaptive_reference.compare(a, b, 0.0) == 0
    assert "OK: 0 entries differ" in capsys.readouterr().out
    arrays = dict(np.load(b / "steps_scara.npz"))
    arrays["paper/tau"] = arrays["paper/tau"].copy()
    arrays["paper/tau"][100, 1] = np.nextafter(arrays["paper/tau"][100, 1], np.inf)
    moved = tmp_path / "moved"
    moved.mkdir()
    np.savez(moved / "steps_scara.npz", **arrays)
    assert adaptive_reference.compare(a, moved, 0.0) == 1
    out = capsys.readouterr().out
    assert "steps_scara: paper/tau differs" in out and "DIFFERENT: 1 entries differ" in out
    assert adaptive_reference.compare(a, moved, 1e-12) == 0


def test_bad_input_is_named(tmp_path, recorded):
    with pytest.raises(ValueError, match="holds no steps_R.npz"):
        adaptive_reference.compare(tmp_path, recorded[1], 0.0)
    with pytest.raises(ValueError, match="unknown robot 'kuka'"):
        adaptive_reference.record(tmp_path, robots=("kuka",))
    assert adaptive_reference.compare(recorded[0], tmp_path, 0.0) == 1  # nothing recorded there
