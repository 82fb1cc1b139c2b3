"""Scenario files (TOML): the robot and its true payload, the true joint friction, the
reference, the controllers' gains, the timing, and the real-world conditions of one
experiment (sensing, actuation limits, payload events).

A Scenario is the description; `Scenario.build()` makes the Experiment from it once: the
robot, the friction models, the truth, the reference, the sensing and actuation settings
and the payload events, each converted and checked in one place (numeric rules by the C++
core's constructors). `Scenario.from_toml(path)` validates the whole file and builds it;
an invalid file raises ValueError naming the field and what is wrong. See
scenarios/paper_scara.toml for a commented example.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError,
                      ValidationInfo, field_validator, model_validator)

from apfc import _core, controllers, robots, trajectory
from apfc.errors import FrictionError, GainsError, RobotError, ScenarioError, TrajectoryError
from apfc.friction import LuGre, PiecewiseLinearFriction
from apfc.controllers import Part
from apfc.robot import Robot, check_euclidean

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
# A gain given once for every joint, or once per joint.
PositiveGain = Union[PositiveFloat, list[PositiveFloat]]
NonNegativeGain = Union[NonNegativeFloat, list[NonNegativeFloat]]
# One number for every joint, or one per joint; the C++ core checks the values' range.
PerJoint = Union[float, list[float]]
# A directional value: one number, or [positive, negative].
PositivePair = Union[PositiveFloat, Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]]


class _Strict(BaseModel):
    # strict: a quoted number or a boolean is an error, not silently a float.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class RobotSpec(_Strict):
    name: str | None = None  # a built-in robot: apfc.robots.NAMES
    urdf: str | None = None  # or a URDF file (relative to the scenario file)
    payload_frame: str | None = None  # default: the built-in robot's
    # Which frame payload_frame means when several frames share the name (a URDF link and
    # joint often do): "body", "joint", "fixed_joint", "op_frame" or "sensor".
    frame_type: Literal["body", "joint", "fixed_joint", "op_frame", "sensor"] | None = None
    payload_offset: Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    # Joints held fixed and removed from the model: names (held at 0) or {joint = position}.
    lock: Union[list[str], dict[str, FiniteFloat]] = []
    # The reflected rotor inertia of each joint (kg m^2, or kg on a prismatic joint), in
    # the plant and in the arm model the controllers know. Default: the built-in robot's
    # (robots/data/SCARA.md; class values for the Panda and UR5), zero for a URDF.
    armature: PerJoint | None = None

    @model_validator(mode="after")
    def _one_source(self, info: ValidationInfo):
        if info.context and info.context.get("robot_given"):
            return self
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


# Each field of AdaptiveSpec is one option of the adaptive law, declared here once: its
# annotation's controllers.Part names the C++ sub-struct of _core.AdaptiveGains it fills,
# under the same name (docs/method.md §9; controllers.fill_gains does it field by field).
Law, Joints, Rows = Part("law"), Part("law", "joints"), Part("law", "rows", 8)
Matrix8 = Union[NonNegativeFloat, list[NonNegativeFloat], list[list[NonNegativeFloat]]]
FiniteSides = Annotated[list[Union[FiniteFloat, list[FiniteFloat], list[list[FiniteFloat]]]],
                        Field(min_length=2, max_length=2)]
Interval = Annotated[list[FiniteFloat], Field(min_length=2, max_length=2)]


class AdaptiveSpec(_Strict):
    # The paper's law (17)-(18).
    Phi: Annotated[PositiveGain, Joints]
    D_FM: Annotated[NonNegativeGain, Joints] = 0.0
    gamma_m: Annotated[NonNegativeFloat, Law]
    gamma_I: Annotated[NonNegativeFloat, Law]
    Gamma_FS: Annotated[Matrix8, Rows]
    Gamma_FD: Annotated[Matrix8, Part("law", "rows", 2)]
    v_sw: Annotated[Union[PositiveFloat, list[PositiveFloat], list[list[PositiveFloat]]],
                    Part("law", "rows", 2)]
    friction_velocity: Annotated[Literal["measured", "desired"], Part("law", "choice")] = "measured"
    # false: the paper's model without the C_I term (ablation)
    include_C_I: Annotated[bool, Law] = True
    # Modifications beyond the paper (docs/method.md §9). The defaults are the paper's law.
    # The C++ core checks the numbers (min <= max, sigma >= 0, time constant > 0).
    # desired: Sadegh & Horowitz
    regressor: Annotated[Literal["measured", "desired"], Part("law", "choice")] = "measured"
    desired_feedback: Annotated[FiniteFloat, Law] = 0.0  # k_e of -k_e |e|^2 S (regressor = "desired")
    # delta on S, per joint
    dead_zone: Annotated[Union[FiniteFloat, list[FiniteFloat], None], Part("dead_zone", "joints")] = None
    # Projection boxes [min, max]; theta_FS / theta_FD sides may be per joint or nv x 8 / 2.
    m_bounds: Annotated[Interval | None, Part("box", "bounds")] = None
    I_bounds: Annotated[Interval | None, Part("box", "bounds")] = None
    theta_FS_bounds: Annotated[FiniteSides | None, Part("box", "row_bounds", 8)] = None
    theta_FD_bounds: Annotated[FiniteSides | None, Part("box", "row_bounds", 2)] = None
    # sigma- or e-modification
    leakage: Annotated[Literal["none", "sigma", "e"], Part("leakage", "choice")] = "none"
    sigma_m: Annotated[FiniteFloat, Part("leakage")] = 0.0
    sigma_I: Annotated[FiniteFloat, Part("leakage")] = 0.0
    sigma_FS: Annotated[FiniteFloat, Part("leakage")] = 0.0
    sigma_FD: Annotated[FiniteFloat, Part("leakage")] = 0.0
    m_nominal: Annotated[FiniteFloat, Part("leakage")] = 0.0  # the leakage's target; friction targets are 0
    I_nominal: Annotated[FiniteFloat, Part("leakage")] = 0.0
    # Slotine & Li composite adaptation of m^ and I^
    composite: Annotated[bool, Part("composite")] = False
    # T_f of the filter 1/(T_f s + 1) [s]
    composite_time_constant: Annotated[FiniteFloat, Part("composite")] = 0.05
    composite_weight: Annotated[Union[FiniteFloat, list[FiniteFloat]],
                                Part("composite", "joints")] = 1.0  # R, per joint
    # "implicit": the prediction-error term at the new estimates (backward Euler)
    composite_step: Annotated[Literal["explicit", "implicit"],
                              Part("composite", "choice")] = "explicit"
    # true: theta^_FS joins the composite regression (F[xi_FS] theta_FS in the prediction)
    composite_friction: Annotated[bool, Part("composite")] = False
    # a joint's prediction-error row counts only after |q'| >= this for 3 T_f [rad/s or m/s]
    composite_min_speed: Annotated[Union[FiniteFloat, list[FiniteFloat], None],
                                   Part("composite", "joints")] = None
    # ... how long |q'| must have held above it, in T_f: the filter's memory of a reversal
    composite_gate_memory: Annotated[FiniteFloat, Part("composite")] = 3.0
    # the composite target's torque: "applied" (after [actuation]'s limits) or "commanded"
    composite_input: Annotated[Literal["commanded", "applied"],
                               Part("composite", "choice")] = "commanded"
    # "least_squares": Slotine & Li's gain P(t) on (m, I, theta_FS), with bounded-gain
    # forgetting at composite_forgetting [1/s] (needs composite_friction)
    composite_gain: Annotated[Literal["gradient", "least_squares"],
                              Part("gain", "choice")] = "gradient"
    composite_forgetting: Annotated[FiniteFloat, Part("gain")] = 0.0

    @classmethod
    def of(cls, **options) -> "AdaptiveSpec":
        """The spec of keyword options (numbers, sequences or numpy arrays; None: the
        field's default). ValueError naming the field for a bad or unknown one."""
        values = {name: _plain(value) for name, value in options.items() if value is not None}
        try:
            return cls.model_validate(values)
        except ValidationError as error:
            raise GainsError("controllers.adaptive: " + "; ".join(
                f"{'.'.join(str(p) for p in item['loc'])}: {item['msg']}"
                for item in error.errors())) from None


def _plain(value):
    """numpy arrays and tuples as the lists (and numbers) the spec validates."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


class ControllersSpec(_Strict):
    # Shared by the model-based and adaptive controllers (docs/method.md §7: a fair comparison).
    Lambda: PositiveGain
    K_S: PositiveGain
    pid: PidSpec
    adaptive: AdaptiveSpec


class SensingSpec(_Strict):
    """What the controller sees (docs/method.md §9). Without the table: the exact state."""

    encoder_resolution: PerJoint = 0.0  # rad or m per count; 0: not quantized
    position_noise: PerJoint = 0.0      # standard deviation of white noise on q
    seed: Annotated[int, Field(ge=0)] = 0
    velocity: Literal["exact", "difference"] = "exact"  # or the backward difference of q
    velocity_filter: PerJoint = 0.0     # first-order low-pass cutoff, Hz; 0: none
    delay: int = 0                      # control periods between measurement and torque


class ActuationSpec(_Strict):
    """The drives' limits. Without the table: any torque is applied."""

    torque_limit: PerJoint = math.inf       # N m or N
    torque_rate_limit: PerJoint = math.inf  # N m/s or N/s


class PayloadEventSpec(_Strict):
    """At the first control instant >= t the true payload becomes (mass, inertia, offset);
    the controllers are not told."""

    t: float
    mass: float
    inertia: float
    offset: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None  # default: robot.payload_offset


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
    sensing: SensingSpec | None = None    # none: the controllers see the exact state
    actuation: ActuationSpec | None = None  # none: no torque or rate limits
    payload_events: list[PayloadEventSpec] = []
    source: str | None = None  # the file it was read from (set by from_toml)
    _experiment: Any = PrivateAttr(default=None)
    _given_robot: Any = PrivateAttr(default=None)  # an apfc.Robot passed to from_dict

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
            raise ScenarioError(f"scenario file '{path}' "
                                f"{'is a directory' if path.is_dir() else 'does not exist'}")
        try:
            document = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
            raise ScenarioError(f"scenario file '{path}' is not valid TOML: {error}") from None
        return cls.from_dict(document, source=path)

    @classmethod
    def from_dict(cls, document: dict, source: Path | None = None, robot=None) -> "Scenario":
        """A scenario from its TOML tables as a dict. robot: an apfc.Robot to use instead
        of a [robot] table (then the document has none)."""
        where = f"scenario '{source}'" if source else "scenario"
        context = None
        if robot is not None:
            if not isinstance(robot, Robot):
                raise ScenarioError(f"{where}: robot must be an apfc.Robot, got "
                                 f"{type(robot).__name__}")
            if document.get("robot"):
                raise ScenarioError(f"{where}: give an apfc.Robot or a [robot] table, not both")
            document = {**document, "robot": {"payload_frame": robot.payload_frame,
                                              "payload_offset": robot.payload_offset.tolist()}}
            context = {"robot_given": True}
        try:
            scenario = cls.model_validate({**document, "source": str(source) if source else None},
                                          context=context)
        except ValidationError as error:
            raise ScenarioError(f"{where} is invalid:\n{_describe(error)}") from None
        scenario._given_robot = robot
        # Everything that needs the robot is checked now, not at the first run: unknown
        # robots, frames and friction joints, gains, the reference, sensing and events.
        scenario.build()
        return scenario

    def build(self) -> "Experiment":
        """The Experiment of this description, made once (and cached). ValueError naming
        the field for anything the schema alone cannot check."""
        if self._experiment is None:
            self._experiment = _build(self)
        return self._experiment

    # The parts of the experiment, for callers that need one of them.
    def robot_model(self) -> Robot:
        """The apfc.Robot of the scenario, with its armature."""
        return self.build().robot

    def friction_models(self) -> list[LuGre]:
        """One LuGre per joint in the robot's joint order, or [] for no friction."""
        return list(self.build().friction)

    def true_friction_parameters(self) -> tuple[np.ndarray, np.ndarray]:
        """theta_FS (nv x 8) of the true friction's two-line model, and theta_FD = 0
        (the truth used in V; zero when there is no friction)."""
        experiment = self.build()
        return experiment.true_theta_FS.copy(), experiment.true_theta_FD.copy()

    def reference_samples(self) -> trajectory.Reference:
        """The reference sampled at the control instants (read-only)."""
        return self.build().reference

    def _relative(self, path: str) -> Path:
        base = Path(self.source).parent if self.source else Path.cwd()
        return (base / path).resolve()


@dataclass(frozen=True, eq=False)
class Experiment:
    """A scenario built once: everything a run needs, converted and checked. Make it with
    `Scenario.build()`; `apfc.simulate` takes one (or a Scenario, which it builds)."""

    scenario: Scenario
    robot: Robot
    friction: tuple[LuGre, ...]  # one per joint, or () for a frictionless plant
    true_theta_FS: np.ndarray    # (nv, 8): the true friction's two-line model
    true_theta_FD: np.ndarray    # (nv, 2): zero
    reference: trajectory.Reference
    v_sw: np.ndarray             # (nv, 2): the adaptive controller's guess, (+, -)
    sensing: _core.SensingSettings
    actuation: _core.ActuationSettings
    payload_events: tuple[_core.PayloadEvent, ...]

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def timing(self) -> TimingSpec:
        return self.scenario.timing

    @property
    def payload(self) -> PayloadSpec:
        return self.scenario.payload

    @property
    def plant(self) -> str:
        return self.scenario.plant

    def controller(self, name: str):
        """A fresh C++ controller `name` with the scenario's gains."""
        gains = self.scenario.controllers
        dt = self.timing.control_period
        if name == "pid":
            p = gains.pid
            return controllers.pid(self.robot.nv, p.Kp, p.Ki, p.Kd, p.integral_limit, dt)
        if name == "model_based":
            return controllers.model_based(self.robot, gains.Lambda, gains.K_S)
        if name in CONTROLLERS[2:]:
            return controllers.adaptive(
                self.robot, gains.Lambda, gains.K_S, dt=dt, spec=gains.adaptive,
                adaptation="robust" if name == "adaptive_robust" else "paper")
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")


CONTROLLERS = ("pid", "model_based", "adaptive", "adaptive_robust")


def _build(scenario: Scenario) -> Experiment:
    where = f"scenario '{scenario.source}'" if scenario.source else "scenario"

    def fail(field: str, error: Exception, kind: type[ValueError] = ScenarioError):
        raise kind(f"{where}: {field}{': ' if field else ''}{error}") from None

    try:
        robot, robot_key = _robot(scenario)
    except ValueError as error:
        fail("robot", error, RobotError)
    n = robot.nv
    try:
        friction = _friction(scenario.friction, robot.joint_names)
    except ValueError as error:
        fail("", error, FrictionError)
    theta_FS = np.zeros((n, 8))
    for i, (spec, lugre) in enumerate(zip(_in_joint_order(scenario.friction, robot), friction)):
        theta_FS[i] = PiecewiseLinearFriction.from_lugre(lugre, spec.v_max).theta_FS
    try:
        reference = _reference(scenario, n)
    except ValueError as error:
        fail("reference", error, TrajectoryError)
    try:
        v_sw = controllers.per_joint_rows(scenario.controllers.adaptive.v_sw, n, 2,
                                          "controllers.adaptive.v_sw")
    except ValueError as error:
        fail("", error, GainsError)
    experiment = Experiment(
        scenario=scenario, robot=robot, friction=tuple(friction), true_theta_FS=theta_FS,
        true_theta_FD=np.zeros((n, 2)), reference=reference, v_sw=v_sw,
        sensing=_sensing(scenario.sensing, n, scenario.timing.control_period, fail),
        actuation=_actuation(scenario.actuation, n, fail),
        payload_events=_payload_events(scenario, robot, fail))
    for array in (theta_FS, v_sw):
        array.setflags(write=False)
    # The gains are checked where they are used: by building each controller once. A
    # check that passed holds for the same robot, gains and period (a sweep's points that
    # vary neither): those skip it.
    gains_key = None if robot_key is None else (
        robot_key, scenario.controllers.model_dump_json(), scenario.timing.control_period)
    if gains_key not in _GAINS_CHECKED:
        for name in CONTROLLERS:
            try:
                experiment.controller(name)
            except ValueError as error:
                fail("", error, GainsError)
        if gains_key is not None:
            if len(_GAINS_CHECKED) >= _ROBOT_CACHE_SIZE:
                _GAINS_CHECKED.pop(next(iter(_GAINS_CHECKED)))
            _GAINS_CHECKED[gains_key] = True
    return experiment


def _robot(scenario: Scenario) -> tuple[Robot, tuple | None]:
    """The scenario's robot and its cache key (None for a robot given as an object)."""
    spec = scenario.robot
    if scenario._given_robot is not None:  # it carries its own armature
        robot = scenario._given_robot
        check_euclidean(robot.pinocchio_model())
        return robot, None
    # A Robot is immutable (its pinocchio model is only handed out as copies, the C++
    # description has no setters), so one built robot serves every scenario with the same
    # [robot] table: a sweep's points then skip the URDF parse. A URDF file is keyed by
    # its content, so an edited file is never served stale.
    urdf = None if spec.urdf is None else scenario._relative(spec.urdf)
    key = (spec.model_dump_json(), None if urdf is None else str(urdf),
           None if urdf is None or not urdf.is_file() else hashlib.sha1(urdf.read_bytes()).digest())
    robot = _ROBOT_CACHE.get(key)
    if robot is None:
        robot = _build_robot(spec, urdf)
        if len(_ROBOT_CACHE) >= _ROBOT_CACHE_SIZE:
            _ROBOT_CACHE.pop(next(iter(_ROBOT_CACHE)))
        _ROBOT_CACHE[key] = robot
    return robot, key


_ROBOT_CACHE: dict = {}
_ROBOT_CACHE_SIZE = 16  # robots, and references (_REFERENCE_CACHE), kept per process
_REFERENCE_CACHE: dict = {}
_GAINS_CHECKED: dict = {}  # (robot key, gains, control period) whose controllers all built


def _build_robot(spec: RobotSpec, urdf: Path | None) -> Robot:
    if urdf is not None:
        robot = Robot.from_urdf(urdf, spec.payload_frame, spec.payload_offset,
                                spec.frame_type, spec.lock)
    else:
        robot = robots.load(spec.name, spec.payload_offset, spec.payload_frame,
                            spec.frame_type, spec.lock)
    check_euclidean(robot.pinocchio_model())
    armature = spec.armature
    if armature is None and spec.name is not None:
        armature = robots.default_armature(spec.name, robot.joint_names)
    if armature is not None:
        robot = robot.with_armature(controllers.per_joint(armature, robot.nv, "armature"))
    return robot


def _in_joint_order(friction: list[FrictionSpec], robot: Robot) -> list[FrictionSpec]:
    by_joint = {f.joint: f for f in friction}
    return [by_joint[j] for j in robot.joint_names] if friction else []


def _friction(friction: list[FrictionSpec], joints: list[str]) -> list[LuGre]:
    if not friction:
        return []
    by_joint = {f.joint: f for f in friction}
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


def _reference(scenario: Scenario, n: int) -> trajectory.Reference:
    spec, timing = scenario.reference, scenario.timing
    if spec.kind == "csv":
        reference = trajectory.Reference.from_csv(scenario._relative(spec.path),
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
        # A Reference is read-only: the same table and timing share one (a sweep's points).
        key = (spec.model_dump_json(), timing.duration, timing.control_period)
        reference = _REFERENCE_CACHE.get(key)
        if reference is None:
            reference = trajectory.back_and_forth(
                spec.start, spec.amplitude, duration=period,
                dt=timing.control_period, accel_fraction=spec.accel_fraction
            ).repeated(int(round(cycles)))
            if len(_REFERENCE_CACHE) >= _ROBOT_CACHE_SIZE:
                _REFERENCE_CACHE.pop(next(iter(_REFERENCE_CACHE)))
            _REFERENCE_CACHE[key] = reference
    if reference.n_joints != n:
        raise ValueError(f"the reference has {reference.n_joints} joints, the robot {n}")
    return reference


def _per_joint_or_off(value, n: int, name: str, off: float) -> np.ndarray:
    """A per-joint vector, or an empty one when every joint is `off` (so that the C++
    stage is skipped and the loop stays the ideal one bit for bit)."""
    vector = controllers.per_joint(value, n, name)
    return np.zeros(0) if np.all(vector == off) else vector


def _sensing(spec: SensingSpec | None, n: int, control_period: float, fail) -> _core.SensingSettings:
    settings = _core.SensingSettings()
    if spec is None:
        return settings
    try:
        settings.encoder_resolution = _per_joint_or_off(spec.encoder_resolution, n,
                                                        "sensing.encoder_resolution", 0.0)
        settings.position_noise = _per_joint_or_off(spec.position_noise, n,
                                                    "sensing.position_noise", 0.0)
        settings.velocity_filter = _per_joint_or_off(spec.velocity_filter, n,
                                                     "sensing.velocity_filter", 0.0)
        settings.seed = spec.seed
        settings.velocity = VELOCITY_ESTIMATES[spec.velocity]
        settings.delay = spec.delay
        settings.check(n, control_period)
    except ValueError as error:
        fail("sensing", error)
    return settings


def _actuation(spec: ActuationSpec | None, n: int, fail) -> _core.ActuationSettings:
    settings = _core.ActuationSettings()
    if spec is None:
        return settings
    try:
        settings.torque_limit = _per_joint_or_off(spec.torque_limit, n,
                                                  "actuation.torque_limit", math.inf)
        settings.torque_rate_limit = _per_joint_or_off(spec.torque_rate_limit, n,
                                                       "actuation.torque_rate_limit", math.inf)
        settings.check(n)
    except ValueError as error:
        fail("actuation", error)
    return settings


def _payload_events(scenario: Scenario, robot: Robot, fail) -> tuple[_core.PayloadEvent, ...]:
    events = []
    for spec in scenario.payload_events:
        event = _core.PayloadEvent()
        event.time, event.mass, event.inertia = spec.t, spec.mass, spec.inertia
        event.offset = np.asarray(spec.offset if spec.offset is not None
                                  else scenario.robot.payload_offset, dtype=float)
        events.append(event)
    try:
        _core.check_payload_events(events, scenario.timing.duration)
    except ValueError as error:
        fail("payload_events", error)
    return tuple(events)


VELOCITY_ESTIMATES = {"exact": _core.VelocityEstimate.exact,
                      "difference": _core.VelocityEstimate.difference}


def _describe(error: ValidationError) -> str:
    lines = []
    for item in error.errors():
        location = ".".join(str(part) for part in item["loc"])
        lines.append(f"  {location}: {item['msg']}")
    return "\n".join(lines)
