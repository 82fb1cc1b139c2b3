"""Scenario files (TOML): the robot and its true payload, the true joint friction, the
reference, the controllers' gains and the timing of one experiment.

`Scenario.from_toml(path)` validates the whole file; an invalid file raises ValueError
naming the field and what is wrong. See scenarios/paper_scara.toml for a commented example.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError,
                      field_validator, model_validator)

from apfc.friction import LuGre, PiecewiseLinearFriction

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
# A gain given once for every joint, or once per joint.
PositiveGain = Union[PositiveFloat, list[PositiveFloat]]
NonNegativeGain = Union[NonNegativeFloat, list[NonNegativeFloat]]
# A directional value: one number, or [positive, negative].
PositivePair = Union[PositiveFloat, Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]]


class _Strict(BaseModel):
    # strict: a quoted number or a boolean is an error, not silently a float.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class RobotSpec(_Strict):
    name: str | None = None  # a built-in robot: scara, panda, ur5
    urdf: str | None = None  # or a URDF file (relative to the scenario file)
    payload_frame: str | None = None  # default: the built-in robot's
    payload_offset: Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]

    @model_validator(mode="after")
    def _one_source(self):
        if (self.name is None) == (self.urdf is None):
            raise ValueError("give exactly one of robot.name (built-in) or robot.urdf")
        if self.urdf is not None and self.payload_frame is None:
            raise ValueError("robot.payload_frame is required with robot.urdf")
        return self


class PayloadSpec(_Strict):
    mass: NonNegativeFloat
    inertia: NonNegativeFloat


class TimingSpec(_Strict):
    duration: PositiveFloat = 2.2
    control_period: PositiveFloat = 1e-3
    plant_step: PositiveFloat = 1e-4

    @model_validator(mode="after")
    def _commensurate(self):
        substeps = self.control_period / self.plant_step
        if abs(substeps - round(substeps)) > 1e-9 * substeps or round(substeps) < 1:
            raise ValueError(
                f"timing.control_period ({self.control_period}) must be a whole multiple of "
                f"timing.plant_step ({self.plant_step})")
        samples = self.duration / self.control_period
        if abs(samples - round(samples)) > 1e-9 * samples:
            raise ValueError(f"timing.duration ({self.duration}) must be a whole multiple of "
                             f"timing.control_period ({self.control_period})")
        return self

    @property
    def substeps(self) -> int:
        return int(round(self.control_period / self.plant_step))


class BackAndForthSpec(_Strict):
    kind: Literal["back_and_forth"]
    start: list[FiniteFloat]
    amplitude: list[FiniteFloat]
    accel_fraction: Annotated[float, Field(gt=0, le=0.5)] = 0.25
    # Length of one out-and-back cycle; the cycle repeats to fill timing.duration.
    # Default: one cycle lasting the whole duration.
    period: PositiveFloat | None = None


class CsvReferenceSpec(_Strict):
    kind: Literal["csv"]
    path: str  # relative to the scenario file


class FrictionSpec(_Strict):
    joint: str
    sigma0: PositiveFloat
    sigma1: PositiveFloat
    Fc: PositivePair
    Fs: PositivePair
    vs: PositivePair
    Fv: PositivePair
    v_max: PositivePair  # the largest speed expected: where the tangent d2 touches (9)

    def lugre(self) -> LuGre:
        return LuGre(self.sigma0, self.sigma1, self.Fv, self.Fc, self.Fs, self.vs)


class PidSpec(_Strict):
    Kp: PositiveGain
    Ki: NonNegativeGain
    Kd: PositiveGain
    integral_limit: NonNegativeGain = math.inf


class AdaptiveSpec(_Strict):
    Phi: PositiveGain
    D_FM: NonNegativeGain = 0.0
    gamma_m: NonNegativeFloat
    gamma_I: NonNegativeFloat
    Gamma_FS: Union[NonNegativeFloat, list[NonNegativeFloat], list[list[NonNegativeFloat]]]
    Gamma_FD: Union[NonNegativeFloat, list[NonNegativeFloat], list[list[NonNegativeFloat]]]
    v_sw: Union[PositiveFloat, list[PositiveFloat], list[list[PositiveFloat]]]
    friction_velocity: Literal["measured", "desired"] = "measured"
    include_C_I: bool = True  # false: the paper's model without the C_I term (ablation)
    # Modifications beyond the paper (docs/method.md §9). The defaults are the paper's law.
    # The C++ core checks the numbers (min <= max, sigma >= 0, time constant > 0).
    regressor: Literal["measured", "desired"] = "measured"  # desired: Sadegh & Horowitz
    desired_feedback: FiniteFloat = 0.0  # k_e of -k_e |e|^2 S (regressor = "desired")
    dead_zone: Union[FiniteFloat, list[FiniteFloat], None] = None  # delta on S, per joint
    # Projection boxes [min, max]; theta_FS / theta_FD sides may be per joint or nv x 8 / 2.
    m_bounds: Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)] | None = None
    I_bounds: Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)] | None = None
    theta_FS_bounds: Annotated[list[Union[FiniteFloat, list[FiniteFloat], list[list[FiniteFloat]]]],
                               Field(min_length=2, max_length=2)] | None = None
    theta_FD_bounds: Annotated[list[Union[FiniteFloat, list[FiniteFloat], list[list[FiniteFloat]]]],
                               Field(min_length=2, max_length=2)] | None = None
    leakage: Literal["none", "sigma", "e"] = "none"  # sigma- or e-modification
    sigma_m: FiniteFloat = 0.0
    sigma_I: FiniteFloat = 0.0
    sigma_FS: FiniteFloat = 0.0
    sigma_FD: FiniteFloat = 0.0
    m_nominal: FiniteFloat = 0.0  # the leakage's target; friction targets are 0
    I_nominal: FiniteFloat = 0.0
    composite: bool = False  # Slotine & Li composite adaptation of m^ and I^
    composite_time_constant: FiniteFloat = 0.05  # T_f of the filter 1/(T_f s + 1) [s]
    composite_weight: Union[FiniteFloat, list[FiniteFloat]] = 1.0  # R, per joint

    def modifications(self) -> dict:
        """The keyword arguments of apfc.controllers.adaptive for the modifications."""
        return {name: getattr(self, name) for name in ADAPTIVE_MODIFICATIONS}


ADAPTIVE_MODIFICATIONS = (
    "regressor", "desired_feedback", "dead_zone", "m_bounds", "I_bounds",
    "theta_FS_bounds", "theta_FD_bounds", "leakage", "sigma_m", "sigma_I",
    "sigma_FS", "sigma_FD", "m_nominal", "I_nominal", "composite",
    "composite_time_constant", "composite_weight")


class ControllersSpec(_Strict):
    # Shared by the model-based and adaptive controllers (METHOD §7: a fair comparison).
    Lambda: PositiveGain
    K_S: PositiveGain
    pid: PidSpec
    adaptive: AdaptiveSpec


class Scenario(_Strict):
    name: str
    description: str = ""
    robot: RobotSpec
    payload: PayloadSpec
    timing: TimingSpec = TimingSpec()
    reference: Annotated[Union[BackAndForthSpec, CsvReferenceSpec], Field(discriminator="kind")]
    friction: list[FrictionSpec] = []  # empty: a frictionless plant
    controllers: ControllersSpec
    # The plant simulate() uses when called without one: "pinocchio" (the C++ plant) or
    # "mujoco" (MuJoCo with the same friction step; apfc.mujoco_plant).
    plant: Literal["pinocchio", "mujoco"] = "pinocchio"
    source: str | None = None  # the file it was read from (set by from_toml)
    _robot: Any = PrivateAttr(default=None)
    _reference: Any = PrivateAttr(default=None)

    @field_validator("friction")
    @classmethod
    def _unique_joints(cls, friction):
        names = [f.joint for f in friction]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"friction lists joint(s) {', '.join(duplicates)} more than once")
        return friction

    # -- reading ---------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path) -> "Scenario":
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"scenario file '{path}' does not exist")
        try:
            document = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
            raise ValueError(f"scenario file '{path}' is not valid TOML: {error}") from None
        return cls.from_dict(document, source=path)

    @classmethod
    def from_dict(cls, document: dict, source: Path | None = None) -> "Scenario":
        where = f"scenario '{source}'" if source else "scenario"
        try:
            scenario = cls.model_validate({**document, "source": str(source) if source else None})
        except ValidationError as error:
            raise ValueError(f"{where} is invalid:\n{_describe(error)}") from None
        # Everything that needs the robot is checked now, not at the first run: unknown
        # robots, frames and friction joints, gain sizes, the reference.
        scenario.robot_model()
        scenario.friction_models()
        scenario.check_gains()
        try:
            scenario.reference_samples()
        except ValueError as error:
            raise ValueError(f"{where}: reference: {error}") from None
        return scenario

    def check_gains(self) -> None:
        """Every per-joint gain has one value or one per joint (or per joint and line)."""
        from apfc.controllers import per_joint, per_joint_rows

        n = self.robot_model().nv
        c = self.controllers
        try:
            for name, value in (("Lambda", c.Lambda), ("K_S", c.K_S), ("pid.Kp", c.pid.Kp),
                                ("pid.Ki", c.pid.Ki), ("pid.Kd", c.pid.Kd),
                                ("pid.integral_limit", c.pid.integral_limit),
                                ("adaptive.Phi", c.adaptive.Phi),
                                ("adaptive.D_FM", c.adaptive.D_FM)):
                per_joint(value, n, f"controllers.{name}")
            per_joint_rows(c.adaptive.Gamma_FS, n, 8, "controllers.adaptive.Gamma_FS")
            per_joint_rows(c.adaptive.Gamma_FD, n, 2, "controllers.adaptive.Gamma_FD")
            per_joint_rows(c.adaptive.v_sw, n, 2, "controllers.adaptive.v_sw")
        except ValueError as error:
            raise ValueError(f"scenario '{self.source}': {error}") from None

    # -- building ----------------------------------------------------------------------------
    def _relative(self, path: str) -> Path:
        base = Path(self.source).parent if self.source else Path.cwd()
        return (base / path).resolve()

    def robot_model(self):
        """The apfc.Robot of the scenario (cached)."""
        if self._robot is not None:
            return self._robot
        from apfc import robots
        from apfc.robot import Robot

        spec = self.robot
        try:
            if spec.urdf is not None:
                robot = Robot.from_urdf(self._relative(spec.urdf), spec.payload_frame,
                                        spec.payload_offset)
            else:
                robot = robots.load(spec.name, payload_offset=spec.payload_offset)
                if spec.payload_frame is not None and spec.payload_frame != robot.payload_frame:
                    robot = Robot.from_pinocchio(robot.pinocchio_model(), spec.payload_frame,
                                                 spec.payload_offset)
        except ValueError as error:
            raise ValueError(f"scenario robot: {error}") from None
        self._robot = robot
        return robot

    def friction_models(self) -> list[LuGre]:
        """One LuGre per joint in the robot's joint order, or [] for no friction."""
        if not self.friction:
            return []
        joints = self.robot_model().joint_names
        by_joint = {f.joint: f for f in self.friction}
        unknown = sorted(set(by_joint) - set(joints))
        if unknown:
            raise ValueError(f"friction names unknown joint(s) {', '.join(unknown)}; "
                             f"the robot's joints are {', '.join(joints)}")
        missing = [j for j in joints if j not in by_joint]
        if missing:
            raise ValueError(f"friction is missing joint(s) {', '.join(missing)} "
                             "(give every joint, or none for a frictionless plant)")
        models = []
        for joint in joints:
            try:
                models.append(by_joint[joint].lugre())
            except ValueError as error:
                raise ValueError(f"friction of {joint}: {error}") from None
        return models

    def true_friction_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """theta_FS (nv x 8) of the true friction's two-line model, and theta_FD = 0
        (the truth used in V; zero when there is no friction)."""
        robot = self.robot_model()
        theta_FS = np.zeros((robot.nv, 8))
        by_joint = {f.joint: f for f in self.friction}
        for i, (joint, lugre) in enumerate(zip(robot.joint_names, self.friction_models())):
            theta_FS[i] = PiecewiseLinearFriction.from_lugre(lugre, by_joint[joint].v_max).theta_FS
        return theta_FS, np.zeros((robot.nv, 2))

    def reference_samples(self):
        """The reference sampled at the control instants (an apfc.trajectory.Reference,
        read-only; built or read once, when the scenario is loaded)."""
        from apfc import trajectory

        if self._reference is not None:
            return self._reference
        spec, timing = self.reference, self.timing
        n = self.robot_model().nv
        if spec.kind == "csv":
            reference = trajectory.Reference.from_csv(self._relative(spec.path),
                                                      dt=timing.control_period)
            if abs(reference.duration - timing.duration) > 1e-9 * timing.duration:
                raise ValueError(f"reference CSV lasts {reference.duration} s but "
                                 f"timing.duration is {timing.duration} s")
        else:
            for field in ("start", "amplitude"):
                if len(getattr(spec, field)) != n:
                    raise ValueError(f"reference.{field} needs {n} values (one per joint)")
            period = spec.period or timing.duration
            cycles = timing.duration / period
            if abs(cycles - round(cycles)) > 1e-9 * cycles or round(cycles) < 1:
                raise ValueError(f"timing.duration ({timing.duration}) must be a whole number "
                                 f"of reference.period ({period})")
            reference = trajectory.back_and_forth(
                spec.start, spec.amplitude, duration=period,
                dt=timing.control_period, accel_fraction=spec.accel_fraction
            ).repeated(int(round(cycles)))
        if reference.n_joints != n:
            raise ValueError(f"the reference has {reference.n_joints} joints, the robot {n}")
        self._reference = reference
        return reference


def _describe(error: ValidationError) -> str:
    lines = []
    for item in error.errors():
        location = ".".join(str(part) for part in item["loc"])
        lines.append(f"  {location}: {item['msg']}")
    return "\n".join(lines)
