"""The robot model: an arm without payload, and the payload-separated dynamics (docs/method.md §1, §4).

The heavy lifting is in the C++ core (cpp/src/payload_dynamics.cpp); this module parses
inputs, names errors, and keeps the Python `pinocchio.Model` so that anyone can check the
split independently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio

from apfc import _core
from apfc.errors import as_number, as_vector, did_you_mean
from apfc.errors import RobotError


@dataclass(frozen=True)
class PayloadTerms:
    """The terms of docs/method.md (4) at one state: H = H_R + m H_m + I H_I, and so on."""

    H_R: np.ndarray
    C_R: np.ndarray
    D_R: np.ndarray
    H_m: np.ndarray
    C_m: np.ndarray
    D_m: np.ndarray
    H_I: np.ndarray
    C_I: np.ndarray

    def H(self, m: float, I: float) -> np.ndarray:
        m, I = check_payload(m, I)
        return self.H_R + m * self.H_m + I * self.H_I

    def C(self, m: float, I: float) -> np.ndarray:
        m, I = check_payload(m, I)
        return self.C_R + m * self.C_m + I * self.C_I

    def D(self, m: float) -> np.ndarray:
        m, _ = check_payload(m, 0.0)
        return self.D_R + m * self.D_m


def check_payload(mass, inertia) -> tuple[float, float]:
    """A physical payload: finite, non-negative mass and inertia. ValueError names which."""
    mass = as_number(mass, "payload mass")
    inertia = as_number(inertia, "payload inertia")
    for value, name in ((mass, "payload mass"), (inertia, "payload inertia")):
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value}")
    return mass, inertia


class Regressors(NamedTuple):
    """docs/method.md §4: Y_R = H_R ar + C_R vr + D_R, Y_m = H_m ar + C_m vr + D_m, Y_I = H_I ar + C_I vr."""

    Y_R: np.ndarray
    Y_m: np.ndarray
    Y_I: np.ndarray


class Robot:
    """An arm whose payload (mass m, isotropic inertia I) sits at a point of a payload frame.

    Build one with `Robot.from_urdf`, `Robot.from_pinocchio` or `apfc.robot.builtin.load`.
    """

    def __init__(self, core: _core.RobotCore, model: pinocchio.Model):
        self._core = core
        self._model = model

    @classmethod
    def from_urdf(cls, path, payload_frame: str, payload_offset=(0.0, 0.0, 0.0),
                  frame_type: str | None = None, lock=()) -> "Robot":
        """Load the arm from a URDF file. Meshes are not read. Gravity is (0, 0, -9.81).

        Continuous joints are read as revolute joints without limits (the same dynamics,
        with nq = nv, which the controllers and both plants need). See from_pinocchio for
        frame_type and lock."""
        return cls.from_pinocchio(read_urdf(path), payload_frame, payload_offset, frame_type,
                                  lock)

    @classmethod
    def from_pinocchio(
        cls, model: pinocchio.Model, payload_frame: str, payload_offset=(0.0, 0.0, 0.0),
        frame_type: str | None = None, lock=(),
    ) -> "Robot":
        """Wrap a `pinocchio.Model` of the arm without payload (it is copied).

        frame_type ("body", "joint", "fixed_joint", "op_frame" or "sensor") chooses the
        payload frame when several frames share its name. lock: joint names (held at 0)
        or a {joint: position} mapping; those joints are removed from the model.
        A scenario needs nq = nv (see check_euclidean)."""
        if not isinstance(model, pinocchio.Model):
            raise ValueError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if not isinstance(payload_frame, str):
            raise ValueError(f"payload_frame must be a frame name, got {payload_frame!r}")
        offset = as_vector(payload_offset, "payload_offset", 3)
        model = _locked(model.copy(), lock)
        _select_frame(model, payload_frame, frame_type)
        return cls(_core.RobotCore.from_pinocchio(model, payload_frame, offset), model)

    # -- description --------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self._core.name

    @property
    def nq(self) -> int:
        return self._core.nq

    @property
    def nv(self) -> int:
        return self._core.nv

    @property
    def joint_names(self) -> list[str]:
        return list(self._core.joint_names)

    @property
    def payload_frame(self) -> str:
        return self._core.payload_frame

    @property
    def payload_offset(self) -> np.ndarray:
        return np.array(self._core.payload_offset)

    @property
    def gravity(self) -> np.ndarray:
        return np.array(self._core.gravity)

    @property
    def core(self) -> _core.RobotCore:
        """The C++ description, shared with controllers and plants."""
        return self._core

    def pinocchio_model(self) -> pinocchio.Model:
        """A fresh copy of the arm model, without payload."""
        return self._model.copy()

    # -- dynamics ------------------------------------------------------------------------
    def terms(self, q, v) -> PayloadTerms:
        """H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I at (q, v) (docs/method.md (4))."""
        return PayloadTerms(*self._core.terms(as_vector(q, "q"), as_vector(v, "v")))

    def regressors(self, q, v, vr, ar) -> Regressors:
        """(Y_R, Y_m, Y_I) for vr = qr', ar = qr'' (docs/method.md §4)."""
        return Regressors(
            *self._core.regressors(
                as_vector(q, "q"), as_vector(v, "v"), as_vector(vr, "vr"), as_vector(ar, "ar")
            )
        )

    def augmented_model(self, mass: float, inertia: float) -> pinocchio.Model:
        """The arm with its payload appended as a body (mass m, isotropic inertia I about
        its centre of mass at the payload point): the model whose dynamics the split (4)
        reproduces. Built with pinocchio's own API, so it is an independent check."""
        mass, inertia = check_payload(mass, inertia)
        model = self._model.copy()
        frame = model.frames[model.getFrameId(self.payload_frame)]
        com_in_joint = frame.placement.act(self.payload_offset)
        body = pinocchio.Inertia(mass, com_in_joint, inertia * np.eye(3))
        model.appendBodyToJoint(frame.parentJoint, body, pinocchio.SE3.Identity())
        return model

    @property
    def armature(self) -> np.ndarray:
        """The reflected rotor inertia of each joint (kg m^2, or kg on a prismatic joint),
        in pinocchio's model.armature: it adds diag(armature) to H_R."""
        return np.array(self._model.armature)

    def with_armature(self, armature) -> "Robot":
        """The same arm with model.armature = `armature` (one value per joint), in the
        plant's model and in the one the controllers know. ValueError naming the joint for
        a negative or non-finite value (checked by the C++ core)."""
        values = as_vector(armature, "armature", self.nv) if np.ndim(armature) else \
            np.full(self.nv, as_number(armature, "armature"))
        model = self._model.copy()
        model.armature = values
        return Robot(_core.RobotCore.from_pinocchio(model, self.payload_frame, self.payload_offset),
                     model)

    def with_payload_offset(self, payload_offset) -> "Robot":
        """The same arm with the payload's centre of mass at `payload_offset` (in the payload
        frame, m): e.g. the one `apfc identify --fit-offset` found."""
        offset = as_vector(payload_offset, "payload_offset", 3)
        model = self._model.copy()
        return Robot(_core.RobotCore.from_pinocchio(model, self.payload_frame, offset), model)

    def neutral_configuration(self) -> np.ndarray:
        return pinocchio.neutral(self._model)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nv={self.nv}, payload_frame={self.payload_frame!r}, "
            f"payload_offset={self.payload_offset.tolist()})"
        )


FRAME_TYPES = {
    "op_frame": pinocchio.FrameType.OP_FRAME,
    "joint": pinocchio.FrameType.JOINT,
    "fixed_joint": pinocchio.FrameType.FIXED_JOINT,
    "body": pinocchio.FrameType.BODY,
    "sensor": pinocchio.FrameType.SENSOR,
}
_TYPE_NAMES = {value: key for key, value in FRAME_TYPES.items()}
UNBOUNDED_LIMIT = 1e6  # rad: the limits given to a continuous joint read as revolute


def read_urdf(path) -> pinocchio.Model:
    """The pinocchio.Model of a URDF file, continuous joints read as unbounded revolute."""
    path = Path(path)
    if not path.is_file():
        raise RobotError(f"URDF file '{path}' does not exist")
    try:
        return pinocchio.buildModelFromXML(_continuous_as_revolute(path.read_text()))
    except Exception as error:  # pinocchio or the XML parser: ValueError, RuntimeError
        raise RobotError(f"'{path}' is not a valid URDF: {error}") from None


def _continuous_as_revolute(text: str) -> str:
    """The URDF text with every continuous joint made revolute, limits +-UNBOUNDED_LIMIT."""
    import xml.etree.ElementTree as ElementTree

    if 'continuous' not in text:
        return text
    root = ElementTree.fromstring(text)
    for joint in root.iter("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ElementTree.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", str(-UNBOUNDED_LIMIT))
            limit.set("upper", str(UNBOUNDED_LIMIT))
    return ElementTree.tostring(root, encoding="unicode")


def _locked(model: pinocchio.Model, lock) -> pinocchio.Model:
    """The model with the joints of `lock` (names, or {name: position}) fixed."""
    if not lock:
        return model
    if isinstance(lock, str):
        raise RobotError(f"lock must be a list of joint names, got the string {lock!r}")
    positions = dict(lock) if isinstance(lock, dict) else {name: 0.0 for name in lock}
    movable = [name for name in list(model.names)[1:]]
    q_ref = pinocchio.neutral(model)
    ids = []
    for name, value in positions.items():
        if not isinstance(name, str) or name not in movable:
            raise RobotError(f"lock names unknown joint {name!r}{did_you_mean(name, movable)}; "
                             f"the robot's joints are {', '.join(movable)}")
        joint_id = model.getJointId(name)
        joint = model.joints[joint_id]
        if joint.nq != 1:
            raise RobotError(f"lock: joint {name!r} has {joint.nq} coordinates; only "
                             "one-coordinate joints can be locked at a value")
        value = as_number(value, f"lock position of {name}")
        if not math.isfinite(value):
            raise RobotError(f"lock position of {name} must be finite, got {value}")
        q_ref[joint.idx_q] = value
        ids.append(joint_id)
    if len(ids) == model.njoints - 1:
        raise RobotError("lock names every joint of the robot; at least one must move")
    # pinocchio's buildReducedModel looks each locked joint's frame up by name alone, and
    # fails where a link shares the joint's name ("Several frames match"): those other
    # frames carry a stand-in name through the reduction and get their own back after.
    renamed = {}
    for i, frame in enumerate(model.frames):
        if frame.name in positions and frame.type != pinocchio.FrameType.JOINT:
            renamed[f"{frame.name}\x00{i}"] = frame.name
            frame.name = f"{frame.name}\x00{i}"
            model.frames[i] = frame
    reduced = pinocchio.buildReducedModel(model, ids, q_ref)
    reduced.name = model.name
    for i, frame in enumerate(reduced.frames):
        if frame.name in renamed:
            frame.name = renamed[frame.name]
            reduced.frames[i] = frame
    return reduced


def check_euclidean(model: pinocchio.Model) -> None:
    """apfc's controllers and plants need q and v of the same size: no continuous,
    spherical or free joints. (A Robot with them still gives its terms and a MuJoCo model.)"""
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        if joint.nq != joint.nv:
            raise RobotError(
                f"joint {model.names[joint_id]!r} ({joint.shortname()}) has nq = {joint.nq} "
                f"but nv = {joint.nv}; the controllers and plants need nq = nv. Load the URDF with "
                "Robot.from_urdf, which reads continuous joints as unbounded revolute ones")


def _select_frame(model: pinocchio.Model, name: str, frame_type: str | None) -> None:
    """Make `name` name exactly one frame: the one of type frame_type when several share
    it (the others are renamed "<name>@<type>"). ValueError when it names none, or
    several and frame_type does not choose one."""
    if frame_type is not None and frame_type not in FRAME_TYPES:
        raise RobotError(f"frame_type must be one of {', '.join(FRAME_TYPES)}, got {frame_type!r}")
    matches = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not matches:
        names = list(dict.fromkeys(frame.name for frame in model.frames))
        raise RobotError(f"payload_frame {name!r} is not a frame of robot {model.name!r}"
                         f"{did_you_mean(name, names)}; its frames are "
                         f"{', '.join(_frame_names(model))} (`apfc init --list-frames` lists "
                         "them all, with their types)")
    types = [_TYPE_NAMES.get(model.frames[i].type, str(model.frames[i].type)) for i in matches]
    if frame_type is not None:
        chosen = [i for i, kind in zip(matches, types) if kind == frame_type]
        if len(chosen) != 1:
            raise RobotError(f"payload_frame {name!r} has {len(chosen)} frames of type "
                             f"{frame_type!r} (its types: {', '.join(types)})")
    elif len(matches) > 1:
        raise RobotError(f"payload_frame {name!r} names {len(matches)} frames (of types "
                         f"{', '.join(types)}); choose one with frame_type (apfc init --frame-type)")
    else:
        return
    for i, kind in zip(matches, types):
        if i != chosen[0]:
            frame = model.frames[i]
            frame.name = f"{name}@{kind}"
            model.frames[i] = frame


def _frame_names(model: pinocchio.Model, limit: int = 40) -> list[str]:
    names = list(dict.fromkeys(frame.name for frame in model.frames))
    return names[:limit] + ([f"... ({len(names) - limit} more)"] if len(names) > limit else [])


def frame_table(model: pinocchio.Model, lock=()) -> list[tuple[str, str, str]]:
    """Every frame of `model` (with the joints of `lock` fixed, as Robot.from_pinocchio
    does) as (name, type, parent joint), in the model's order: what `apfc init
    --list-frames` prints."""
    model = _locked(model.copy(), lock)
    return [(frame.name, _TYPE_NAMES.get(frame.type, str(frame.type)),
             model.names[frame.parentJoint]) for frame in model.frames]
