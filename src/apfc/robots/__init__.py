"""Built-in robots: the SCARA of the paper (shipped here), and a Panda and a UR5 from
example-robot-data. `load(name)` returns an `apfc.Robot` with its payload frame set."""

from __future__ import annotations

import site
import sys
from pathlib import Path

import pinocchio

from apfc.robot import Robot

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
}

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
    raise FileNotFoundError(
        "example-robot-data is not installed (pip install example-robot-data): "
        "the panda and ur5 robots come from it"
    )


def load(name: str, payload_offset=(0.0, 0.0, 0.0)) -> Robot:
    """One of the built-in robots: 'scara', 'panda' or 'ur5'."""
    if name == "scara":
        return scara(payload_offset)
    if name not in _EXAMPLE_ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(NAMES)}")
    relative_path, payload_frame, locked_joints = _EXAMPLE_ROBOTS[name]
    model = pinocchio.buildModelFromUrdf(str(example_robot_data_dir() / relative_path))
    if locked_joints:
        locked_ids = [model.getJointId(joint) for joint in locked_joints]
        model = pinocchio.buildReducedModel(model, locked_ids, pinocchio.neutral(model))
    model.name = name
    return Robot.from_pinocchio(model, payload_frame, payload_offset)


__all__ = ["ARMATURE", "NAMES", "SCARA_URDF", "load", "scara", "example_robot_data_dir"]
