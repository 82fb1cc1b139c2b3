"""Scenario files (TOML): the robot and its true payload, the true joint friction, the
reference, the controllers' gains, the timing, and the real-world conditions of one
experiment (sensing, actuation limits, payload events).

A Scenario is the description; `Scenario.build()` makes the Experiment from it once: the
robot, the friction models, the truth, the reference, the sensing and actuation settings
and the payload events, each converted and checked in one place (numeric rules by the C++
core's constructors). `Scenario.from_toml(path)` validates the whole file and builds it;
an invalid file raises ValueError naming the field and what is wrong. See
shipped/paper_scara.toml for a commented example.
"""

from __future__ import annotations

import hashlib
import math
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationError,
                      ValidationInfo, field_validator, model_validator)

from apfc import _core, controllers, trajectory
from apfc.robot import builtin as robots
from apfc.errors import did_you_mean
from apfc.errors import FrictionError, GainsError, RobotError, ScenarioError, TrajectoryError
from apfc.friction import LuGre, PiecewiseLinearFriction
from apfc.controllers import Part
from apfc.robot import Robot, check_euclidean
from apfc.scenario import friction_drift
from apfc.scenario.friction_drift import FrictionEventSpec, FrictionThermalSpec, FrictionWearSpec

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

# What one run may ask for (docs/reliability.md, "Limits"). Beyond these a scenario is
# rejected with the size it would take, instead of overflowing an integer, running out of
# memory or running for days.
MAX_SUBSTEPS = 100_000         # plant steps per control period
MAX_CONTROL_STEPS = 10**9      # control periods in one run (11.6 days at 1 kHz)
MAX_PLANT_STEPS = 10**10       # plant steps in one run (hours of CPU)
MAX_DELAY = 100_000            # sensing.delay, in control periods
MAX_RUN_BYTES = 4 * 2**30      # the reference samples and the logs of one run, in memory
MAX_FILE_BYTES = 16 * 2**20    # a scenario (or sweep spec) TOML file
MAX_SEED = 2**64 - 1           # sensing.seed: the core's unsigned 64-bit seed

# The friction parameters' physical ranges (docs/reliability.md, "Friction ranges"), SI
# units per joint and direction: wider than any real joint's, and narrow enough that
# g(v), its slope (Fs - Fc)/vs and the two lines (8)-(11) of docs/method.md §3 stay finite.
FRICTION_RANGES = {
    "sigma0": (1e-2, 1e9),   # N m/rad (N/m): bristle stiffness
    "sigma1": (1e-6, 1e6),   # N m s/rad: bristle damping
    "Fc": (1e-6, 1e5),       # N m (N): Coulomb level
    "Fs": (1e-6, 1e5),       # N m (N): static level
    "vs": (1e-5, 1e2),       # rad/s (m/s): Stribeck velocity
    "Fv": (1e-6, 1e5),       # N m s/rad: viscous coefficient
    "v_max": (1e-4, 1e3),    # rad/s (m/s): the tangent d2's speed, at most the runaway speed
}


def _in_range(name: str):
    low, high = FRICTION_RANGES[name]
    return Annotated[float, Field(ge=low, le=high, allow_inf_nan=False)]


def _pair_in_range(name: str):
    one = _in_range(name)
    return Union[one, Annotated[list[one], Field(min_length=2, max_length=2)]]


class _Strict(BaseModel):
    # strict: a quoted number or a boolean is an error, not silently a float.
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class RobotSpec(_Strict):
    name: str | None = None  # a built-in robot: apfc.robot.builtin.NAMES
    # or a URDF file: "example-robot-data:<path in its robots/>", an absolute path, or a path
    # relative to the scenario's folder or to a directory of APFC_ROBOT_PATH
    urdf: str | None = None
    payload_frame: str | None = None  # default: the built-in robot's
    # Which frame payload_frame means when several frames share the name (a URDF link and
    # joint often do): "body", "joint", "fixed_joint", "op_frame" or "sensor".
    frame_type: Literal["body", "joint", "fixed_joint", "op_frame", "sensor"] | None = None
    payload_offset: Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.0]
    # Joints held fixed and removed from the model: names (held at 0) or {joint = position}.
    lock: Union[list[str], dict[str, FiniteFloat]] = []
    # The reflected rotor inertia of each joint (kg m^2, or kg on a prismatic joint), in
    # the plant and in the arm model the controllers know. Default: the built-in robot's
    # (apfc/robot/builtin/data/SCARA.md; class values for the Panda and UR5), zero for a URDF.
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
    """The true payload, unknown to the controllers. The rated payload is what the
    controllers are designed for: the default law's box [0, 2 x rated], the gains check's
    range and the status rule's physical bounds (docs/method.md §8). It is the true payload
    unless given, so a sweep or a study that varies the true payload fixes it first."""

    mass: NonNegativeFloat
    inertia: NonNegativeFloat
    rated_mass: NonNegativeFloat | None = None
    rated_inertia: NonNegativeFloat | None = None

    @property
    def rated(self) -> tuple[float, float]:
        """(mass, inertia) the controllers are designed for."""
        return (self.mass if self.rated_mass is None else self.rated_mass,
                self.inertia if self.rated_inertia is None else self.rated_inertia)


class TimingSpec(_Strict):
    duration: PositiveFloat = 2.2
    control_period: PositiveFloat = 1e-3
    plant_step: PositiveFloat = 1e-4
    # The plant's step (docs/method.md §2, §2.1): "rosenbrock2", second order, or
    # "semi_implicit_euler", the first-order step of every run before it (bit for bit).
    plant_method: Literal["semi_implicit_euler", "rosenbrock2"] = "semi_implicit_euler"
    # With rosenbrock2: each plant_step split into 2^k steps whose error estimates meet it
    # (docs/method.md §2.1, (2.1e)); a run reports whether every substep met it (`apfc
    # simulate`'s `plant:` line); none: every plant_step taken whole.
    plant_tolerance: PositiveFloat | None = None

    @model_validator(mode="after")
    def _commensurate(self):
        if self.plant_tolerance is not None and self.plant_method == "semi_implicit_euler":
            raise ValueError(
                "timing.plant_tolerance needs timing.plant_method = \"rosenbrock2\": "
                "semi_implicit_euler takes a fixed step with no error estimate")
        substeps = self.control_period / self.plant_step
        if not math.isfinite(substeps) or substeps > MAX_SUBSTEPS + 0.5:
            raise ValueError(
                f"timing.control_period / timing.plant_step is {substeps:.3g} plant steps per "
                f"control period, over the limit of {MAX_SUBSTEPS}")
        samples = self.duration / self.control_period
        if not math.isfinite(samples) or samples > MAX_CONTROL_STEPS:
            raise ValueError(
                f"timing.duration / timing.control_period is {samples:.3g} control periods, "
                f"over the limit of {MAX_CONTROL_STEPS:.0e}")
        if samples * substeps > MAX_PLANT_STEPS:
            raise ValueError(
                f"the run would take {samples * substeps:.3g} plant steps (timing.duration / "
                f"timing.plant_step), over the limit of {MAX_PLANT_STEPS:.0e}")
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


class LogReferenceSpec(_Strict):
    """A recorded motion replayed as the reference (apfc.logs.replay): a .csv, .mcap or
    .db3 log, its first timing.duration seconds."""

    kind: Literal["log"]
    path: str  # relative to the scenario file
    source: Literal["measured", "desired"] = "measured"  # the log's measured positions, or its desired state
    cutoff: PositiveFloat = 10.0  # Hz: the zero-phase low-pass on measured positions


class FrictionSpec(_Strict):
    # Each parameter within FRICTION_RANGES.
    joint: str
    sigma0: _in_range("sigma0")
    sigma1: _in_range("sigma1")
    Fc: _pair_in_range("Fc")
    Fs: _pair_in_range("Fs")
    vs: _pair_in_range("vs")
    Fv: _pair_in_range("Fv")
    v_max: _pair_in_range("v_max")  # the largest speed expected: where the tangent d2 touches (9)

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
    # R, per joint: the weight of each joint's prediction-error row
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
    # how the filter sees the measured signals between samples: "zero_order" (each sample
    # held, half a period early: a bias of ~dt/(2 T_f) in the inertial rows) or
    # "first_order" (linear between samples; docs/method.md (9.3a))
    composite_signal_hold: Annotated[Literal["zero_order", "first_order"],
                                     Part("composite", "choice")] = "zero_order"
    # the filter F: "first_order" 1/(T_f s + 1), or "second_order" 1/(T_f s + 1)^2, whose
    # filtered acceleration (F1[p] - F[p]) / T_f rolls the measured velocity's noise off
    # in the payload's regressors W (docs/method.md (9.3b))
    composite_filter: Annotated[Literal["first_order", "second_order"],
                                Part("composite", "choice")] = "first_order"
    # at each [[payload_events]] time the program reports, every prediction-error row waits
    # composite_gate_memory T_f: the filtered signals mix the two payloads until then
    composite_event_gate: Annotated[bool, Part("composite")] = False
    # the state the composite regression reads: "measured"; "instrument", the measured W
    # with the reference's W as the gain's instrument Z, free of the measured velocity's
    # noise, so (m^, I^) settle where Z^T R eps = 0; or "desired", W and y on the reference
    # (both need the friction rows at q_d'; docs/method.md (9.5e))
    composite_regression: Annotated[Literal["measured", "instrument", "desired"],
                                    Part("composite", "choice")] = "measured"
    # "least_squares": Slotine & Li's gain P(t) on (m, I, theta_FS), with bounded-gain
    # forgetting at composite_forgetting [1/s] (needs composite_friction); "information":
    # the same law kept as Omega = P^-1 (arrow-shaped, cheaper; forgets in Omega)
    composite_gain: Annotated[Literal["gradient", "least_squares", "information"],
                              Part("gain", "choice")] = "gradient"
    composite_forgetting: Annotated[FiniteFloat, Part("gain")] = 0.0
    # "information" only: forget at composite_forgetting times max_j Omega_jj P0_jj, the
    # covariance form's rate on the most informed coordinate (docs/method.md §9.5)
    composite_forgetting_scaled: Annotated[bool, Part("gain")] = False
    # composite_gain = "information": the forgetting rate of theta_FS's blocks, below
    # composite_forgetting so that the friction (which drifts over minutes) forgets slower
    # than the payload (which steps); absent: composite_forgetting for every block
    # (docs/method.md (9.5c))
    composite_friction_forgetting: Annotated[FiniteFloat | None, Part("gain")] = None
    # composite_gain = "information": at each [[payload_events]] time (a grasp or a release
    # the robot program knows of) m^ and I^ restart their information, the friction keeps
    # its own (docs/method.md (9.5d)); the new payload itself stays unknown
    composite_payload_restart: Annotated[bool, Part("gain")] = False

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



# The fields of the paper's law (17)-(18); every other field of AdaptiveSpec is a
# modification of docs/method.md §9, which the named variants (apfc.controllers.variants) set.
PAPER_LAW_FIELDS = ("Phi", "D_FM", "gamma_m", "gamma_I", "Gamma_FS", "Gamma_FD", "v_sw",
                    "friction_velocity", "include_C_I")
ADAPTIVE_MODIFICATIONS = tuple(name for name in AdaptiveSpec.model_fields
                               if name not in PAPER_LAW_FIELDS)

def _plain(value):
    """numpy arrays and tuples as the lists (and numbers) the spec validates."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    return value


class FrictionFeedforwardSpec(_Strict):
    # docs/method.md §7.1: the fixed model of the friction feedforward, identified once:
    # "true" (the scenario's own [[friction]]) or the path, relative to the scenario file,
    # of apfc identify's identified.toml or its --json output (apfc.controllers.friction_model).
    model: Annotated[str, Field(min_length=1)] = "true"


class ControllersSpec(_Strict):
    # Shared by the model-based and adaptive controllers (docs/method.md §7: a fair comparison).
    Lambda: PositiveGain
    K_S: PositiveGain
    pid: PidSpec
    adaptive: AdaptiveSpec
    friction_feedforward: FrictionFeedforwardSpec = FrictionFeedforwardSpec()


class SensingSpec(_Strict):
    """What the controller sees (docs/method.md §9). Without the table: the exact state."""

    encoder_resolution: PerJoint = 0.0  # rad or m per count; 0: not quantized
    position_noise: PerJoint = 0.0      # standard deviation of white noise on q
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] = 0
    velocity: Literal["exact", "difference"] = "exact"  # or the backward difference of q
    velocity_filter: PerJoint = 0.0     # first-order low-pass cutoff, Hz; 0: none
    delay: Annotated[int, Field(ge=0, le=MAX_DELAY)] = 0  # control periods between measurement and torque
    # true: the controllers see v^ + delta a_d, delta the velocity estimate's own lag (half a
    # period for the difference, the filter's group delay), a_d the reference's acceleration
    # (docs/method.md §9.2)
    velocity_lag_compensation: bool = False
    # 2: the compensation also takes out the estimate's second-order error, lag2 times the
    # reference's jerk (docs/method.md §9.2); 1: the group delay alone
    velocity_lag_order: Literal[1, 2] = 1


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
    # default: robot.payload_offset
    offset: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None


class Scenario(_Strict):
    name: str
    description: str = ""
    robot: RobotSpec
    payload: PayloadSpec
    timing: TimingSpec = TimingSpec()
    reference: Annotated[Union[BackAndForthSpec, CsvReferenceSpec, LogReferenceSpec],
                         Field(discriminator="kind")]
    friction: list[FrictionSpec] = []  # empty: a frictionless plant
    controllers: ControllersSpec
    # The plant simulate() uses when called without one: "pinocchio" (the C++ plant) or
    # "mujoco" (MuJoCo with the same friction step; apfc.simulation.mujoco_plant).
    plant: Literal["pinocchio", "mujoco"] = "pinocchio"
    sensing: SensingSpec | None = None    # none: the controllers see the exact state
    actuation: ActuationSpec | None = None  # none: no torque or rate limits
    payload_events: list[PayloadEventSpec] = []
    # Friction that drifts (docs/method.md §12; apfc.scenario.friction_drift). None / []:
    # the friction is constant.
    friction_thermal: FrictionThermalSpec | None = None
    friction_events: list[FrictionEventSpec] = []
    friction_wear: FrictionWearSpec | None = None
    source: str | None = None  # the file it was read from (set by from_toml)
    _experiment: Any = PrivateAttr(default=None)
    _given_robot: Any = PrivateAttr(default=None)  # an apfc.Robot passed to from_dict

    @field_validator("name")
    @classmethod
    def _a_file_stem(cls, name):
        # The name is the stem of the run's output files (<name>_<controller>_<plant>.npz).
        if not name or name in (".", "..") or len(name) > 100 or any(
                c in "/\\" or ord(c) < 32 or ord(c) == 127 for c in name):
            raise ValueError(f"name {name!r} must be 1-100 characters usable in a file name "
                             "(no '/', '\\' or control characters)")
        return name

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
        problem = file_problem(path, MAX_FILE_BYTES)
        if problem:
            raise ScenarioError(f"scenario file '{path}' {problem}")
        try:
            document = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
            raise ScenarioError(f"scenario file '{path}' is not valid TOML: "
                                f"{' '.join(str(error).split())}") from None
        except OSError as error:
            raise ScenarioError(f"scenario file '{path}' cannot be read: "
                                f"{error.strerror or error}") from None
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
            summary, details = _describe(error)
            raise ScenarioError(f"{where} is invalid: {summary}", details) from None
        scenario._given_robot = robot
        # Everything that needs the robot is checked now, not at the first run: unknown
        # robots, frames and friction joints, gains, the reference, sensing and events.
        scenario.build()
        return scenario

    def with_tables(self, tables: dict) -> "Scenario":
        """A copy with the top-level tables of `tables` replaced, each validated by the
        field validators a whole validation runs (pydantic's validate_assignment), then
        built as from_dict builds: for many scenarios that differ from one in a few tables
        (a sweep's points), without validating the unchanged ones again. A table the schema
        rejects raises pydantic's ValidationError, unworded: from_dict of the whole
        document words it."""
        scenario = self.model_copy()  # shallow: the unchanged tables are this one's
        scenario._experiment = None   # not this one's experiment
        for key, table in tables.items():  # in place, before anyone sees the (frozen) copy
            type(self).__pydantic_validator__.validate_assignment(scenario, key, table)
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
    # The plant's friction drift (docs/method.md §12), None without one.
    friction_drift: Any = None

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
        """A fresh C++ controller `name` (apfc.controllers.registry) with the scenario's gains."""
        from apfc.controllers import registry
        return registry.get(name).build(self)


def __getattr__(name):  # CONTROLLERS: the registry's names now, whatever was added since
    if name == "CONTROLLERS":
        from apfc.controllers import registry
        return registry.names()
    raise AttributeError(f"module 'apfc.scenario' has no attribute {name!r}")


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
        friction = lugre_models(scenario.friction, robot.joint_names)
    except ValueError as error:
        fail("", error, FrictionError)
    theta_FS = np.zeros((n, 8))
    for i, (spec, lugre) in enumerate(zip(_in_joint_order(scenario.friction, robot), friction)):
        theta_FS[i] = PiecewiseLinearFriction.from_lugre(lugre, spec.v_max).theta_FS
        if not np.all(np.isfinite(theta_FS[i])):  # FRICTION_RANGES should make this unreachable
            fail("", ValueError(f"friction of {spec.joint}: the two-line model (8)-(9) is not "
                                f"finite ({theta_FS[i].tolist()})"), FrictionError)
    try:
        reference = _reference(scenario, n, robot.joint_names)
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
        payload_events=_payload_events(scenario, robot, fail),
        friction_drift=_friction_drift(scenario, friction, reference, robot, fail))
    for array in (theta_FS, v_sw):
        array.setflags(write=False)
    # The gains are checked where they are used: by building each controller once. A
    # check that passed holds for the same robot, gains and period (a sweep's points that
    # vary neither): those skip it.
    gains_key = None if robot_key is None else (
        robot_key, scenario.controllers.model_dump_json(), scenario.timing.control_period)
    if gains_key not in _GAINS_CHECKED:
        from apfc.controllers import registry
        from apfc.controllers.variants import LawFieldError

        for name in registry.names():
            try:
                experiment.controller(name)
            except LawFieldError:
                # a field for another law: an error when that law is run, not of the
                # scenario (the default law or adaptive_paper may run it)
                gains_key = None
            except ScenarioError as error:  # a controller's input file (a friction model)
                fail("", error, ScenarioError)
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
    # robot.urdf: example-robot-data's locator, an absolute path, or a path relative to the
    # scenario's folder or to APFC_ROBOT_PATH (apfc.robot.builtin.resolve_urdf).
    urdf = None if spec.urdf is None else robots.resolve_urdf(spec.urdf, scenario._relative("."))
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


def lugre_models(friction: list[FrictionSpec], joints: list[str]) -> list[LuGre]:
    """The [[friction]] tables as LuGre models in the order of `joints` (every joint named
    once, none unknown: a ValueError names them otherwise); [] without friction."""
    if not friction:
        return []
    by_joint = {f.joint: f for f in friction}
    unknown = sorted(set(by_joint) - set(joints))
    if unknown:
        raise ValueError(f"friction names unknown joint(s) {', '.join(unknown)}; "
                         f"the robot's joints are {', '.join(joints)}"
                         + "".join(f"; {name}{did_you_mean(name, joints)}" for name in unknown
                                   if did_you_mean(name, joints)))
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


def _reference(scenario: Scenario, n: int, joints=()) -> trajectory.Reference:
    spec, timing = scenario.reference, scenario.timing
    if spec.kind == "log":
        from apfc.logs.replay import reference_from_log

        lock = scenario.robot.lock
        reference = reference_from_log(scenario._relative(spec.path), joints,
                                       timing.control_period, timing.duration, spec.source,
                                       spec.cutoff, ignore=tuple(lock))
    elif spec.kind == "csv":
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
        if not math.isfinite(cycles) or cycles > MAX_CONTROL_STEPS:
            raise ValueError(f"timing.duration / reference.period is {cycles:.3g} cycles, over "
                             f"the limit of {MAX_CONTROL_STEPS:.0e}")
        if abs(cycles - round(cycles)) > 1e-9 * cycles or round(cycles) < 1:
            raise ValueError(f"timing.duration ({timing.duration}) must be a whole number "
                             f"of reference.period ({period})")
        # One cycle is sampled at build time (q, v, a): bound its memory.
        cycle_bytes = (period / timing.control_period + 1) * (3 * n + 1) * 8
        if cycle_bytes > MAX_RUN_BYTES:
            raise ValueError(f"one reference cycle of {period:g} s at timing.control_period "
                             f"{timing.control_period:g} s would take {format_bytes(cycle_bytes)}, over "
                             f"the limit of {format_bytes(MAX_RUN_BYTES)}")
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
        settings.velocity_lag_compensation = spec.velocity_lag_compensation
        settings.velocity_lag_order = spec.velocity_lag_order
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


def _friction_drift(scenario: Scenario, friction, reference, robot: Robot, fail):
    """The core's FrictionDrift of the drift tables (docs/method.md §12), or None."""
    try:
        drift = friction_drift.build(
            scenario.friction_thermal, scenario.friction_events, scenario.friction_wear,
            friction, reference, list(robot.joint_names), scenario.timing.duration,
            scenario.timing.substeps)
    except ValueError as error:
        fail("", error, FrictionError)
    return drift


VELOCITY_ESTIMATES = {"exact": _core.VelocityEstimate.exact,
                      "difference": _core.VelocityEstimate.difference}


def _describe(error: ValidationError) -> tuple[str, str]:
    """One line for the most telling schema error, and every error one per line. First
    an unknown key (a typo, whose missing twin is then also reported), then a bad value,
    a missing field, a wrong type (a union's alternatives each report one); the union's
    tags ("float", "list[...]") are left out of the field's path."""

    def rank(item) -> int:
        kind = item["type"]
        return (0 if kind == "extra_forbidden" else 2 if kind == "missing"
                else 3 if kind.endswith("_type") else 1)

    items = sorted(error.errors(), key=rank)
    lines = []
    for item in items:
        location = ".".join(str(part) for part in item["loc"]
                            if not _is_union_tag(part)) or "(the document)"
        lines.append(f"{location}: {item['msg'].removeprefix('Value error, ')}")
    unique = list(dict.fromkeys(lines))
    more = f" (and {len(unique) - 1} more; --verbose lists them)" if len(unique) > 1 else ""
    return unique[0] + more, "\n".join(f"  {line}" for line in unique)


def _is_union_tag(part) -> bool:
    return isinstance(part, str) and (part in ("float", "int", "str", "bool", "dict", "list")
                                      or "[" in part or part.startswith("constrained-"))


def file_problem(path: Path, max_bytes: int) -> str | None:
    """Why `path` cannot be read as an input file, or None: it must be a regular file (not
    a directory, a device or a pipe) of at most `max_bytes`."""
    try:
        status = path.stat()
    except FileNotFoundError:
        return "does not exist"
    except OSError as error:
        return f"cannot be read: {error.strerror or error}"
    if stat.S_ISDIR(status.st_mode):
        return "is a directory"
    if not stat.S_ISREG(status.st_mode):
        return "is not a regular file"
    if status.st_size > max_bytes:
        return f"is {format_bytes(status.st_size)}, over the limit of {format_bytes(max_bytes)}"
    return None


def format_bytes(n_bytes: float) -> str:
    """A size for an error message: "1.5 GiB", "12 KiB", "300 bytes"."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.3g} {unit}"
    return f"{n_bytes:.0f} bytes"
