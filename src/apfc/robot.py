"""The robot model: an arm without payload, and the payload-separated dynamics (METHOD §1, §4).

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
from apfc._validation import as_number, as_vector


@dataclass(frozen=True)
class PayloadTerms:
    """The terms of METHOD (4) at one state: H = H_R + m H_m + I H_I, and so on."""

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
    """METHOD §4: Y_R = H_R ar + C_R vr + D_R, Y_m = H_m ar + C_m vr + D_m, Y_I = H_I ar + C_I vr."""

    Y_R: np.ndarray
    Y_m: np.ndarray
    Y_I: np.ndarray


class Robot:
    """An arm whose payload (mass m, isotropic inertia I) sits at a point of a payload frame.

    Build one with `Robot.from_urdf`, `Robot.from_pinocchio` or `apfc.robots.load`.
    """

    def __init__(self, core: _core.RobotCore, model: pinocchio.Model):
        self._core = core
        self._model = model

    @classmethod
    def from_urdf(cls, path, payload_frame: str, payload_offset=(0.0, 0.0, 0.0)) -> "Robot":
        """Load the arm from a URDF file. Meshes are not read. Gravity is (0, 0, -9.81)."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"URDF file '{path}' does not exist")
        try:
            model = pinocchio.buildModelFromUrdf(str(path))
        except Exception as error:  # pinocchio raises ValueError or RuntimeError
            raise ValueError(f"'{path}' is not a valid URDF: {error}") from None
        return cls.from_pinocchio(model, payload_frame, payload_offset)

    @classmethod
    def from_pinocchio(
        cls, model: pinocchio.Model, payload_frame: str, payload_offset=(0.0, 0.0, 0.0)
    ) -> "Robot":
        """Wrap a `pinocchio.Model` of the arm without payload (it is copied)."""
        if not isinstance(model, pinocchio.Model):
            raise ValueError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if not isinstance(payload_frame, str):
            raise ValueError(f"payload_frame must be a frame name, got {payload_frame!r}")
        offset = as_vector(payload_offset, "payload_offset", 3)
        model = model.copy()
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
        """H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I at (q, v) (METHOD (4))."""
        return PayloadTerms(*self._core.terms(as_vector(q, "q"), as_vector(v, "v")))

    def regressors(self, q, v, vr, ar) -> Regressors:
        """(Y_R, Y_m, Y_I) for vr = qr', ar = qr'' (METHOD §4)."""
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

    def neutral_configuration(self) -> np.ndarray:
        return pinocchio.neutral(self._model)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nv={self.nv}, payload_frame={self.payload_frame!r}, "
            f"payload_offset={self.payload_offset.tolist()})"
        )
