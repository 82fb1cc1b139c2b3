"""A scenario that `apfc init` writes loads from any folder: example-robot-data's URDFs by
that package's locator, others by an absolute path or relative to APFC_ROBOT_PATH, and the
file says which. Wrong names get "did you mean"; `--list-frames` lists every frame; a lock
names a joint even where a link has the same name; plot-friction picks the scenario's joint.

Independent expectations: the frames and joints as pinocchio reads them, the files' bytes."""

from __future__ import annotations

import re
import shutil

import pinocchio as pin
import pytest

from apfc.robot import builtin as robots
from apfc.cli import main
from apfc.scenario import Scenario
from apfc.scenario.shipped import PAPER_SCARA


def _init(tmp_path, capsys, *argv, name="arm.toml"):
    out = tmp_path / "made" / name
    assert main(["init", *argv, "-o", str(out)]) == 0, capsys.readouterr().err
    return out


def _copied_elsewhere(path, tmp_path):
    elsewhere = tmp_path / "elsewhere" / "deeper"
    elsewhere.mkdir(parents=True)
    return shutil.copy(path, elsewhere / path.name)


def _urdf_line(text: str) -> str:
    return re.search(r'^urdf = "(.*)"$', text, flags=re.M).group(1)


def test_an_example_robot_data_urdf_is_recorded_by_the_package_locator(tmp_path, capsys):
    urdf = robots.urdf_path("ur3")
    path = _init(tmp_path, capsys, "--urdf", str(urdf), "--payload-frame", "tool0")
    text = path.read_text()
    assert _urdf_line(text) == "example-robot-data:ur_description/urdf/ur3_robot.urdf"
    assert "# the URDF: example-robot-data's own file" in text
    copy = _copied_elsewhere(path, tmp_path)
    assert Scenario.from_toml(copy).robot_model().joint_names == \
        robots.load("ur3").joint_names


def test_any_other_urdf_gets_an_absolute_path_and_loads_from_another_folder(
        tmp_path, capsys, monkeypatch):
    monkeypatch.delenv(robots.ROBOT_PATH, raising=False)
    mine = tmp_path / "my_robots" / "scara.urdf"
    mine.parent.mkdir()
    shutil.copy(robots.SCARA_URDF, mine)
    path = _init(tmp_path, capsys, "--urdf", str(mine), "--payload-frame", "tool_flange")
    text = path.read_text()
    assert _urdf_line(text) == str(mine.resolve())
    assert "# the URDF: an absolute path" in text
    copy = _copied_elsewhere(path, tmp_path)
    assert Scenario.from_toml(copy).robot_model().nv == 4


def test_a_urdf_on_the_search_path_is_recorded_relative_to_it(tmp_path, capsys, monkeypatch):
    library = tmp_path / "library"
    (library / "scara").mkdir(parents=True)
    shutil.copy(robots.SCARA_URDF, library / "scara" / "scara.urdf")
    monkeypatch.setenv(robots.ROBOT_PATH, f"{tmp_path / 'nothing_here'}:{library}")
    path = _init(tmp_path, capsys, "--urdf", str(library / "scara" / "scara.urdf"),
                 "--payload-frame", "tool_flange")
    text = path.read_text()
    assert _urdf_line(text) == "scara/scara.urdf"
    assert f"relative to {library}, a directory of APFC_ROBOT_PATH" in text
    copy = _copied_elsewhere(path, tmp_path)
    assert Scenario.from_toml(copy).robot_model().nv == 4
    # Without the search path the relative file is not found, and the error says where it looked.
    monkeypatch.delenv(robots.ROBOT_PATH)
    with pytest.raises(ValueError, match=r"does not exist .*APFC_ROBOT_PATH: unset"):
        Scenario.from_toml(copy)


def test_a_relative_urdf_next_to_the_scenario_still_loads(tmp_path, monkeypatch):
    # The shipped layout and hand-written scenarios: relative to the scenario's folder.
    monkeypatch.delenv(robots.ROBOT_PATH, raising=False)
    shutil.copy(robots.SCARA_URDF, tmp_path / "scara.urdf")
    text = PAPER_SCARA \
        .read_text().replace('name = "scara"', 'urdf = "scara.urdf"\npayload_frame = "tool_flange"', 1)
    (tmp_path / "s.toml").write_text(text)
    assert Scenario.from_toml(tmp_path / "s.toml").robot.urdf == "scara.urdf"


# -- names -----------------------------------------------------------------------------------
def test_a_misspelt_payload_frame_gets_did_you_mean(tmp_path, capsys):
    assert main(["init", "--urdf", str(robots.SCARA_URDF), "--payload-frame", "tool_flang",
                 "-o", str(tmp_path / "a.toml")]) == 2
    err = capsys.readouterr().err
    assert "did you mean 'tool_flange'" in err and "--list-frames" in err


def test_a_frame_beyond_the_listed_ones_is_still_suggested(tmp_path, capsys):
    urdf = robots.example_robot_data_dir() / MANY_FRAMES
    last = pin.buildModelFromUrdf(str(urdf)).frames[-1].name
    assert main(["init", "--urdf", str(urdf), "--payload-frame", last + "x",
                 "-o", str(tmp_path / "a.toml")]) == 2
    err = capsys.readouterr().err
    assert f"did you mean '{last}'" in err and "more)" in err


def test_a_misspelt_lock_gets_did_you_mean(tmp_path, capsys):
    assert main(["init", "--robot", "ur3", "--lock", "elbow_jiont",
                 "-o", str(tmp_path / "a.toml")]) == 2
    assert "did you mean 'elbow_joint'" in capsys.readouterr().err


# A quadruped of example-robot-data: more frames than an error message lists (40).
MANY_FRAMES = "a1_description/urdf/a1.urdf"


def test_list_frames_prints_every_frame_and_joint(capsys):
    urdf = robots.example_robot_data_dir() / MANY_FRAMES
    assert main(["init", "--urdf", str(urdf), "--list-frames"]) == 0
    out = capsys.readouterr().out
    model = pin.buildModelFromUrdf(str(urdf))
    assert len(model.frames) > 40  # more than the error message shows
    for frame in model.frames:
        assert re.search(rf"^  {re.escape(frame.name)}\s", out, flags=re.M), frame.name
    assert f"{model.njoints - 1} joints: " + ", ".join(list(model.names)[1:]) in out


SHARED_NAME = """<?xml version="1.0"?>
<robot name="shared">
  <link name="base"/>
  <link name="arm"><inertial><mass value="1"/><origin xyz="0.2 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="wrist"><inertial><mass value="0.5"/><origin xyz="0.1 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"><inertial><mass value="0.2"/>
    <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="2"/></joint>
  <joint name="wrist" type="revolute"><parent link="arm"/><child link="wrist"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="20" velocity="2"/></joint>
  <joint name="tool_joint" type="revolute"><parent link="wrist"/><child link="tool"/>
    <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
</robot>
"""


def test_a_lock_names_a_joint_where_a_link_has_the_same_name(tmp_path, capsys):
    urdf = tmp_path / "shared.urdf"
    urdf.write_text(SHARED_NAME)
    model = pin.buildModelFromUrdf(str(urdf))
    assert sum(frame.name == "wrist" for frame in model.frames) == 2  # the case
    path = _init(tmp_path, capsys, "--urdf", str(urdf), "--payload-frame", "tool",
                 "--lock", "wrist")
    assert Scenario.from_toml(path).robot_model().joint_names == ["shoulder", "tool_joint"]


# -- plot-friction on a user's scenario ------------------------------------------------------
def test_plot_friction_defaults_to_a_joint_of_the_scenario(tmp_path, capsys):
    path = _init(tmp_path, capsys, "--robot", "ur3")
    capsys.readouterr()
    assert main(["plot-friction", "--scenario", str(path), "--out", str(tmp_path / "f.png")]) == 0
    first = Scenario.from_toml(path).robot_model().joint_names[0]
    assert capsys.readouterr().out.startswith(f"{first}: theta_FS")
