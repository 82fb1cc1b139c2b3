"""Built-in robots: the SCARA of the paper (shipped here), and arms from example-robot-data
(Panda, UR3, UR5, UR10, xArm7, Z1, SO-101, Kinova Jaco 2). `load(name)` returns an
`apfc.Robot` with its payload frame set; `urdf_path(name)` is the URDF it reads."""

from __future__ import annotations

import functools
import os
import site
import sys
from pathlib import Path

from apfc.errors import RobotError
from apfc.robot import Robot, read_urdf

DATA_DIR = Path(__file__).parent / "data"
SCARA_URDF = DATA_DIR / "scara.urdf"

# name -> (URDF path inside example-robot-data, payload frame, joints locked at zero)
_EXAMPLE_ROBOTS = {
    # The Panda's two finger joints are locked: the controller drives the 7-DOF arm.
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", ()),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0", ()),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0", ()),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef", ()),
    # Grippers locked (closed, at 0): the payload rides on the arm's last link.
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",)),
    "so101": ("so_arm_description/urdf/so101.urdf", "gripper_frame_link", ("gripper",)),
    # Continuous joints, read as unbounded revolute ones (apfc.Robot.from_urdf).
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", ()),
}
# Where a default payload frame's name is shared by several frames: the one to take.
_FRAME_TYPES = {"z1": "body"}

NAMES = ("scara",) + tuple(_EXAMPLE_ROBOTS)

# The reflected rotor inertia of each joint (kg m^2; kg on the SCARA's prismatic joint 3),
# which scenarios use unless they give robot.armature. load() returns the bare arm.
# SCARA: class values of harmonic-drive / ball-screw SCARA actuators (data/SCARA.md).
# Panda, UR5: 0.1 kg m^2 on every joint, the class value of the MuJoCo Menagerie models of
# both arms (a rotor of about 1e-5 kg m^2 behind a harmonic drive of about 100:1); neither
# maker publishes its rotor inertias.
ARMATURE = {
    "scara": (0.32, 0.075, 3.9, 0.004),
    "panda": (0.1,) * 7,
    "ur5": (0.1,) * 6,
}


def scara(payload_offset=(0.0, 0.0, 0.0)) -> Robot:
    """The built-in SCARA, R-R-P-R, 0.6 m reach (see data/SCARA.md for its figures)."""
    return Robot.from_urdf(SCARA_URDF, payload_frame="tool_flange", payload_offset=payload_offset)


def example_robot_data_dir() -> Path:
    """Where the example-robot-data package put its robots (inside the cmeel prefix)."""
    roots = [*sys.path, *site.getsitepackages(), site.getusersitepackages()]
    for root in roots:
        candidate = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise RobotError(
        "example-robot-data is not installed (pip install example-robot-data): "
        "the panda and ur5 robots come from it"
    )


def urdf_path(name: str) -> Path:
    """The URDF file of a built-in robot."""
    if name == "scara":
        return SCARA_URDF
    if name not in _EXAMPLE_ROBOTS:
        raise RobotError(f"unknown robot {name!r}; known robots: {', '.join(NAMES)}")
    return example_robot_data_dir() / _EXAMPLE_ROBOTS[name][0]


def default_payload_frame(name: str) -> tuple[str, str | None]:
    """(payload frame, frame type or None) of a built-in robot."""
    if name == "scara":
        return "tool_flange", None
    urdf_path(name)  # names an unknown robot
    return _EXAMPLE_ROBOTS[name][1], _FRAME_TYPES.get(name)


def load(name: str, payload_offset=(0.0, 0.0, 0.0), payload_frame: str | None = None,
         frame_type: str | None = None, lock=()) -> Robot:
    """One of the built-in robots (NAMES). payload_frame and frame_type default to the
    robot's; lock adds joints to the ones the robot locks anyway (see Robot.from_pinocchio)."""
    path = urdf_path(name)
    default_frame, default_type = default_payload_frame(name)
    if payload_frame is None:
        payload_frame, frame_type = default_frame, frame_type or default_type
    locked = () if name == "scara" else _EXAMPLE_ROBOTS[name][2]
    if isinstance(lock, dict):
        lock = {**{joint: 0.0 for joint in locked}, **lock}
    else:
        lock = list(dict.fromkeys([*locked, *lock]))
    model = read_urdf(path)
    if name != "scara":
        model.name = name
    return Robot.from_pinocchio(model, payload_frame, payload_offset, frame_type, lock)


def default_armature(name: str, joint_names) -> list[float] | None:
    """ARMATURE of a built-in robot for the joints it has (some may be locked), or None."""
    if name not in ARMATURE:
        return None
    by_joint = dict(zip(_built_in_joint_names(name), ARMATURE[name]))
    return [by_joint[joint] for joint in joint_names]


@functools.lru_cache(maxsize=None)
def _built_in_joint_names(name: str) -> tuple[str, ...]:
    # The joints ARMATURE lists, in order: the built-in robot as `load` gives it. Read once per
    # process, not once per scenario build (loading parses the URDF).
    return tuple(load(name).joint_names)


# -- where a scenario's robot.urdf points (docs/own-robot.md, "Where the URDF is found") ----
# "example-robot-data:<path>": a file of that package, found wherever it is installed.
EXAMPLE_ROBOT_DATA = "example-robot-data:"
# Directories, separated by os.pathsep, where a relative robot.urdf is also looked up.
ROBOT_PATH = "APFC_ROBOT_PATH"


def robot_path() -> list[Path]:
    """The directories of APFC_ROBOT_PATH, in order (none when it is unset)."""
    return [Path(entry).expanduser() for entry in os.environ.get(ROBOT_PATH, "").split(os.pathsep)
            if entry]


def resolve_urdf(urdf: str, base: Path) -> Path:
    """The file a scenario's robot.urdf names: "example-robot-data:<path>" inside that
    package's robots/; an absolute path as it is; a relative path next to the scenario
    file (`base`, its folder) or else in the first directory of APFC_ROBOT_PATH holding it.
    RobotError naming every place looked in when there is no such file."""
    if urdf.startswith(EXAMPLE_ROBOT_DATA):
        return example_robot_data_dir() / urdf.removeprefix(EXAMPLE_ROBOT_DATA)
    path = Path(urdf).expanduser()
    if path.is_absolute():
        return path
    places = [Path(base), *robot_path()]
    for place in places:
        if (place / path).is_file():
            return (place / path).resolve()
    searched = ", ".join(f"'{place}'" for place in places[1:]) or "unset"
    raise RobotError(f"URDF file '{(Path(base) / path).resolve()}' does not exist (robot.urdf "
                     f"= '{urdf}' is looked up next to the scenario, then on {ROBOT_PATH}: "
                     f"{searched})")


def urdf_locator(urdf) -> tuple[str, str]:
    """(robot.urdf, the comment saying how it is found) for a scenario that must load from
    any folder: example-robot-data's files by that package's locator, files under a
    directory of APFC_ROBOT_PATH relative to it, any other file by its absolute path."""
    urdf = Path(urdf).resolve()
    try:
        package = example_robot_data_dir().resolve()
    except RobotError:
        package = None
    if package is not None and urdf.is_relative_to(package):
        return (EXAMPLE_ROBOT_DATA + urdf.relative_to(package).as_posix(),
                "example-robot-data's own file, found wherever that package is installed")
    for place in robot_path():
        if urdf.is_relative_to(place.resolve()):
            return (urdf.relative_to(place.resolve()).as_posix(),
                    f"relative to {place}, a directory of {ROBOT_PATH}")
    return (str(urdf), f"an absolute path (put its folder on {ROBOT_PATH} for a relative one)")


__all__ = ["ARMATURE", "EXAMPLE_ROBOT_DATA", "NAMES", "ROBOT_PATH", "SCARA_URDF",
           "default_armature", "default_payload_frame", "example_robot_data_dir", "load",
           "resolve_urdf", "robot_path", "scara", "urdf_locator", "urdf_path"]
