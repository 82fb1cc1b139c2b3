"""apfc.studies.step_instructions, at a reduced size and without valgrind: `run` steps each
law in a child of its own and labels it; `summary` reads callgrind files (here written by
hand in callgrind's format, so the expected counts are known) through callgrind_annotate."""

import shutil

import pytest

from apfc.studies import step_instructions


def test_run_labels_one_child_per_robot_and_law(tmp_path):
    labels = step_instructions.run(tmp_path, 3, robots=("scara",), laws=("paper", "gradient"))
    assert labels == ["scara.paper", "scara.gradient"]
    lines = (tmp_path / "labels.txt").read_text().splitlines()
    assert [line.split()[1] for line in lines] == labels
    assert all(line.split()[0].isdigit() for line in lines)


def test_substeps_labels_the_plant_without_and_with_the_drift(tmp_path):
    labels = step_instructions.substeps(tmp_path, 3, robots=("scara",))
    assert labels == ["scara.constant", "scara.thermal"]
    assert [line.split()[1] for line in (tmp_path / "labels.txt").read_text().splitlines()] \
        == labels


def test_warmup_labels_the_run_without_drift_and_with_it_at_both_refresh_rules(tmp_path):
    labels = step_instructions.warmup(tmp_path, 20, robots=("scara",))
    assert labels == ["scara.constant", "scara.warmup_every_instant", "scara.warmup"]


def test_a_failing_child_is_an_error_naming_its_label(tmp_path):
    def fails():
        raise ValueError("no")
    with pytest.raises(RuntimeError, match="the child for a.b failed"):
        step_instructions._in_children(tmp_path, [("a.b", fails)])


def _callgrind_file(path, instructions: int) -> None:
    path.write_text("version: 1\ncreator: test\npid: 1\ncmd: x\npart: 1\n\npositions: line\n"
                    f"events: Ir\nsummary: {instructions}\n\nfl=a.c\nfn=f\n1 {instructions}\n")


@pytest.mark.skipif(shutil.which("callgrind_annotate") is None, reason="valgrind not installed")
def test_summary_divides_the_totals_by_the_steps_and_by_the_paper_law_s(tmp_path):
    (tmp_path / "labels.txt").write_text("11 scara.paper\n12 scara.least_squares\n")
    _callgrind_file(tmp_path / "cg.11.out", 1_234_000)
    _callgrind_file(tmp_path / "cg.12.out", 4_000_000)
    rows = step_instructions.summary(tmp_path, 1000)
    assert rows["scara.paper"] == {"per_step": 1234.0, "vs_first": 1.0, "first": "scara.paper"}
    assert rows["scara.least_squares"]["per_step"] == 4000.0
    assert rows["scara.least_squares"]["vs_first"] == pytest.approx(4000 / 1234)


def test_a_bad_annotation_and_bad_arguments_are_one_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="no PROGRAM TOTALS"):
        step_instructions.instructions("nothing here")
    assert step_instructions.main(["summary", str(tmp_path), "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "step_instructions: error: iterations must be at least 1, got 0"
    assert step_instructions.main(["summary", str(tmp_path / "missing"), "10"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
