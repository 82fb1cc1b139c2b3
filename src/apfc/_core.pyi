"""
apfc C++ core: payload-separated dynamics, LuGre friction, controllers, plant
"""

from collections.abc import Callable, Sequence
import enum
from typing import Annotated, overload

import numpy
from numpy.typing import NDArray

from apfc._core import adaptation as adaptation, bench as bench


class RobotCore:
    @staticmethod
    def from_urdf(path: str, payload_frame: str, payload_offset: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]) -> RobotCore: ...

    @staticmethod
    def from_pinocchio(model: object, payload_frame: str, payload_offset: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]) -> RobotCore: ...

    @property
    def nq(self) -> int: ...

    @property
    def nv(self) -> int: ...

    @property
    def name(self) -> str: ...

    @property
    def payload_frame(self) -> str: ...

    @property
    def payload_offset(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]: ...

    @property
    def gravity(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]: ...

    @property
    def joint_names(self) -> list[str]: ...

    def terms(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> tuple:
        """(H_R, C_R, D_R, H_m, C_m, D_m, H_I, C_I) at (q, v), docs/method.md (4)"""

    def momentum(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> tuple:
        """
        (H_x v, D_x - C_x^T v) for x = R, m, I as nv x 3 columns, by the O(n) pass of the composite filter (docs/method.md §9.3)
        """

    def regressors(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], vr: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], ar: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> tuple:
        """(Y_R, Y_m, Y_I), docs/method.md §4"""

class DirectionalFriction:
    @overload
    def __init__(self) -> None: ...

    @overload
    def __init__(self, Fc: float, Fs: float, vs: float, Fv: float) -> None: ...

    @property
    def Fc(self) -> float: ...

    @Fc.setter
    def Fc(self, arg: float, /) -> None: ...

    @property
    def Fs(self) -> float: ...

    @Fs.setter
    def Fs(self, arg: float, /) -> None: ...

    @property
    def vs(self) -> float: ...

    @vs.setter
    def vs(self, arg: float, /) -> None: ...

    @property
    def Fv(self) -> float: ...

    @Fv.setter
    def Fv(self, arg: float, /) -> None: ...

class LuGreCore:
    def __init__(self, sigma0: float, sigma1: float, positive: DirectionalFriction, negative: DirectionalFriction) -> None: ...

    @property
    def sigma0(self) -> float: ...

    @property
    def sigma1(self) -> float: ...

    @property
    def positive(self) -> DirectionalFriction: ...

    @property
    def negative(self) -> DirectionalFriction: ...

    @property
    def z_bound(self) -> float: ...

    def g(self, v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    def static_torque(self, v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    def static_torque_slope(self, v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    def steady_state_z(self, v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    def torque(self, z: float, v: float) -> float: ...

    def step_z(self, z: float, v1: float, h: float) -> float: ...

    def linearize_step(self, z: float, v0: float, h: float) -> tuple[float, float]: ...

    def simulate(self, t: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], z0: float) -> tuple: ...

class FrictionScales:
    """a factor (or rate) per LuGre parameter"""

    @overload
    def __init__(self) -> None: ...

    @overload
    def __init__(self, Fc: float, Fs: float, Fv: float, vs: float) -> None: ...

    @property
    def Fc(self) -> float: ...

    @Fc.setter
    def Fc(self, arg: float, /) -> None: ...

    @property
    def Fs(self) -> float: ...

    @Fs.setter
    def Fs(self, arg: float, /) -> None: ...

    @property
    def Fv(self) -> float: ...

    @Fv.setter
    def Fv(self, arg: float, /) -> None: ...

    @property
    def vs(self) -> float: ...

    @vs.setter
    def vs(self, arg: float, /) -> None: ...

class JointThermal:
    """one joint's thermal model (docs/method.md §12.1)"""

    def __init__(self) -> None: ...

    @property
    def time_constant(self) -> float: ...

    @time_constant.setter
    def time_constant(self, arg: float, /) -> None: ...

    @property
    def resistance(self) -> float: ...

    @resistance.setter
    def resistance(self, arg: float, /) -> None: ...

    @property
    def ambient(self) -> float: ...

    @ambient.setter
    def ambient(self, arg: float, /) -> None: ...

    @property
    def initial(self) -> float: ...

    @initial.setter
    def initial(self, arg: float, /) -> None: ...

    @property
    def copper_loss(self) -> float: ...

    @copper_loss.setter
    def copper_loss(self, arg: float, /) -> None: ...

    @property
    def reference(self) -> float: ...

    @reference.setter
    def reference(self, arg: float, /) -> None: ...

    @property
    def beta(self) -> FrictionScales: ...

    @beta.setter
    def beta(self, arg: FrictionScales, /) -> None: ...

class FrictionEvent:
    """a step of one joint's parameters (§12.3)"""

    def __init__(self) -> None: ...

    @property
    def time(self) -> float: ...

    @time.setter
    def time(self, arg: float, /) -> None: ...

    @property
    def joint(self) -> int: ...

    @joint.setter
    def joint(self, arg: int, /) -> None: ...

    @property
    def factors(self) -> FrictionScales: ...

    @factors.setter
    def factors(self, arg: FrictionScales, /) -> None: ...

class FrictionDrift:
    """thermal model, events and wear (§12)"""

    def __init__(self) -> None: ...

    @property
    def thermal(self) -> list[JointThermal]: ...

    @thermal.setter
    def thermal(self, arg: Sequence[JointThermal], /) -> None: ...

    @property
    def events(self) -> list[FrictionEvent]: ...

    @events.setter
    def events(self, arg: Sequence[FrictionEvent], /) -> None: ...

    @property
    def wear(self) -> list[FrictionScales]: ...

    @wear.setter
    def wear(self, arg: Sequence[FrictionScales], /) -> None: ...

    @property
    def refresh_every(self) -> int: ...

    @refresh_every.setter
    def refresh_every(self, arg: int, /) -> None: ...

    @property
    def refresh_tolerance(self) -> float: ...

    @refresh_tolerance.setter
    def refresh_tolerance(self, arg: float, /) -> None: ...

    @property
    def active(self) -> bool: ...

def check_friction_drift(drift: FrictionDrift, nv: int) -> None: ...

class JointFrictionCore:
    def __init__(self, joints: Sequence[LuGreCore], nv: int, h: float) -> None: ...

    def set_drift(self, drift: FrictionDrift) -> None: ...

    def restart(self) -> None: ...

    def reset(self, z: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> None: ...

    def end_substep(self, tau: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> None: ...

    @property
    def time(self) -> float: ...

    @property
    def drifting(self) -> bool: ...

    @property
    def temperature(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def scales(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def torque(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def models(self) -> list[LuGreCore]: ...

    @property
    def nominal(self) -> list[LuGreCore]: ...

def piecewise_from_lugre(lugre: LuGreCore, vmax_pos: float, vmax_neg: float) -> tuple:
    """(theta_FS, v_sw+, v_sw-) of docs/method.md (8)-(12)"""

def xi_FS(v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], vsw_pos: float, vsw_neg: float) -> Annotated[NDArray[numpy.float64], dict(shape=(None, 8), order='C')]:
    """rows xi_FS(v_k), docs/method.md (12)-(13)"""

class StepStatus(enum.Enum):
    ok = 0

    non_finite_measurement = 1

    non_finite_reference = 2

    input_out_of_range = 3

    non_finite_torque = 4

class Adaptation(enum.Enum):
    paper = 0

    robust = 1

class FrictionVelocity(enum.Enum):
    measured = 0

    desired = 1

class Regressor(enum.Enum):
    measured = 0

    desired = 1

class Leakage(enum.Enum):
    none = 0

    sigma = 1

    e = 2

class Controller:
    @property
    def nv(self) -> int: ...

    def reset(self) -> None: ...

    def step(self, t: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], q_d: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v_d: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], a_d: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> tuple[Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], StepStatus]:
        """(tau, status) for one control step"""

    def observe_applied_torque(self, tau: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> None:
        """the torque the actuators applied for the last step's command"""

    def payload_changed(self) -> None:
        """
        the payload changed now (a grasp or a release the robot program knows of)
        """

    @property
    def S(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def num_estimates(self) -> int: ...

    def estimates_vector(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

class PidGains:
    def __init__(self) -> None: ...

    @property
    def Kp(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Kp.setter
    def Kp(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def Ki(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Ki.setter
    def Ki(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def Kd(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Kd.setter
    def Kd(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def integral_limit(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @integral_limit.setter
    def integral_limit(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

class PidController(Controller):
    def __init__(self, gains: PidGains, dt: float) -> None: ...

    @property
    def integral(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

class SlidingGains:
    def __init__(self) -> None: ...

    @property
    def Lambda(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Lambda.setter
    def Lambda(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def K_S(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @K_S.setter
    def K_S(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

class ModelBasedController(Controller):
    def __init__(self, robot: RobotCore, gains: SlidingGains) -> None: ...

class FrictionFeedforwardController(ModelBasedController):
    """
    tau = Y_R - K_S S + tau_FS(q_d') of a fixed friction model (docs/method.md §7.1)
    """

    def __init__(self, robot: RobotCore, gains: SlidingGains, friction_model: Sequence[LuGreCore]) -> None: ...

    @property
    def friction_model(self) -> list[LuGreCore]:
        """the fixed LuGre model per joint (only its static curve (7) is used)"""

class CompositeStep(enum.Enum):
    explicit = 0

    implicit = 1

class CompositeInput(enum.Enum):
    commanded = 0

    applied = 1

class CompositeHold(enum.Enum):
    zero_order = 0

    first_order = 1

class CompositeFilterOrder(enum.Enum):
    first_order = 0

    second_order = 1

class CompositeRegression(enum.Enum):
    measured = 0

    instrument = 1

    desired = 2

class CompositeGain(enum.Enum):
    gradient = 0

    least_squares = 1

    information = 2

class Bounds:
    """[min, max] of one estimate"""

    @overload
    def __init__(self) -> None: ...

    @overload
    def __init__(self, min: float, max: float) -> None: ...

    @property
    def min(self) -> float: ...

    @min.setter
    def min(self, arg: float, /) -> None: ...

    @property
    def max(self) -> float: ...

    @max.setter
    def max(self, arg: float, /) -> None: ...

class RowBounds:
    """[min, max] of per-joint rows (empty: unbounded)"""

    @overload
    def __init__(self) -> None: ...

    @overload
    def __init__(self, min: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], max: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]) -> None: ...

    @property
    def min(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]: ...

    @min.setter
    def min(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], /) -> None: ...

    @property
    def max(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]: ...

    @max.setter
    def max(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], /) -> None: ...

class DeadZoneOptions:
    def __init__(self) -> None: ...

    @property
    def dead_zone(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @dead_zone.setter
    def dead_zone(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

class BoxOptions:
    def __init__(self) -> None: ...

    @property
    def m_bounds(self) -> Bounds: ...

    @m_bounds.setter
    def m_bounds(self, arg: Bounds, /) -> None: ...

    @property
    def I_bounds(self) -> Bounds: ...

    @I_bounds.setter
    def I_bounds(self, arg: Bounds, /) -> None: ...

    @property
    def theta_FS_bounds(self) -> RowBounds: ...

    @theta_FS_bounds.setter
    def theta_FS_bounds(self, arg: RowBounds, /) -> None: ...

    @property
    def theta_FD_bounds(self) -> RowBounds: ...

    @theta_FD_bounds.setter
    def theta_FD_bounds(self, arg: RowBounds, /) -> None: ...

class LeakageOptions:
    def __init__(self) -> None: ...

    @property
    def leakage(self) -> Leakage: ...

    @leakage.setter
    def leakage(self, arg: Leakage, /) -> None: ...

    @property
    def sigma_m(self) -> float: ...

    @sigma_m.setter
    def sigma_m(self, arg: float, /) -> None: ...

    @property
    def sigma_I(self) -> float: ...

    @sigma_I.setter
    def sigma_I(self, arg: float, /) -> None: ...

    @property
    def sigma_FS(self) -> float: ...

    @sigma_FS.setter
    def sigma_FS(self, arg: float, /) -> None: ...

    @property
    def sigma_FD(self) -> float: ...

    @sigma_FD.setter
    def sigma_FD(self, arg: float, /) -> None: ...

    @property
    def m_nominal(self) -> float: ...

    @m_nominal.setter
    def m_nominal(self, arg: float, /) -> None: ...

    @property
    def I_nominal(self) -> float: ...

    @I_nominal.setter
    def I_nominal(self, arg: float, /) -> None: ...

class CompositeOptions:
    def __init__(self) -> None: ...

    @property
    def composite(self) -> bool: ...

    @composite.setter
    def composite(self, arg: bool, /) -> None: ...

    @property
    def composite_time_constant(self) -> float: ...

    @composite_time_constant.setter
    def composite_time_constant(self, arg: float, /) -> None: ...

    @property
    def composite_weight(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @composite_weight.setter
    def composite_weight(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def composite_step(self) -> CompositeStep: ...

    @composite_step.setter
    def composite_step(self, arg: CompositeStep, /) -> None: ...

    @property
    def composite_friction(self) -> bool: ...

    @composite_friction.setter
    def composite_friction(self, arg: bool, /) -> None: ...

    @property
    def composite_min_speed(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @composite_min_speed.setter
    def composite_min_speed(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def composite_gate_memory(self) -> float: ...

    @composite_gate_memory.setter
    def composite_gate_memory(self, arg: float, /) -> None: ...

    @property
    def composite_input(self) -> CompositeInput: ...

    @composite_input.setter
    def composite_input(self, arg: CompositeInput, /) -> None: ...

    @property
    def composite_signal_hold(self) -> CompositeHold: ...

    @composite_signal_hold.setter
    def composite_signal_hold(self, arg: CompositeHold, /) -> None: ...

    @property
    def composite_filter(self) -> CompositeFilterOrder: ...

    @composite_filter.setter
    def composite_filter(self, arg: CompositeFilterOrder, /) -> None: ...

    @property
    def composite_event_gate(self) -> bool: ...

    @composite_event_gate.setter
    def composite_event_gate(self, arg: bool, /) -> None: ...

    @property
    def composite_regression(self) -> CompositeRegression: ...

    @composite_regression.setter
    def composite_regression(self, arg: CompositeRegression, /) -> None: ...

class GainOptions:
    def __init__(self) -> None: ...

    @property
    def composite_gain(self) -> CompositeGain: ...

    @composite_gain.setter
    def composite_gain(self, arg: CompositeGain, /) -> None: ...

    @property
    def composite_forgetting(self) -> float: ...

    @composite_forgetting.setter
    def composite_forgetting(self, arg: float, /) -> None: ...

    @property
    def composite_forgetting_scaled(self) -> bool: ...

    @composite_forgetting_scaled.setter
    def composite_forgetting_scaled(self, arg: bool, /) -> None: ...

    @property
    def composite_friction_forgetting(self) -> float | None: ...

    @composite_friction_forgetting.setter
    def composite_friction_forgetting(self, arg: float | None, /) -> None: ...

    @property
    def composite_payload_restart(self) -> bool: ...

    @composite_payload_restart.setter
    def composite_payload_restart(self, arg: bool, /) -> None: ...

class AdaptiveGains:
    def __init__(self) -> None: ...

    @property
    def Lambda(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Lambda.setter
    def Lambda(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def K_S(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @K_S.setter
    def K_S(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def Phi(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @Phi.setter
    def Phi(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def D_FM(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @D_FM.setter
    def D_FM(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def gamma_m(self) -> float: ...

    @gamma_m.setter
    def gamma_m(self, arg: float, /) -> None: ...

    @property
    def gamma_I(self) -> float: ...

    @gamma_I.setter
    def gamma_I(self, arg: float, /) -> None: ...

    @property
    def Gamma_FS(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]: ...

    @Gamma_FS.setter
    def Gamma_FS(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], /) -> None: ...

    @property
    def Gamma_FD(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]: ...

    @Gamma_FD.setter
    def Gamma_FD(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], /) -> None: ...

    @property
    def v_sw(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]:
        """nv x 2: (positive, negative) per joint"""

    @v_sw.setter
    def v_sw(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')], /) -> None: ...

    @property
    def adaptation(self) -> Adaptation: ...

    @adaptation.setter
    def adaptation(self, arg: Adaptation, /) -> None: ...

    @property
    def friction_velocity(self) -> FrictionVelocity: ...

    @friction_velocity.setter
    def friction_velocity(self, arg: FrictionVelocity, /) -> None: ...

    @property
    def include_C_I(self) -> bool: ...

    @include_C_I.setter
    def include_C_I(self, arg: bool, /) -> None: ...

    @property
    def regressor(self) -> Regressor: ...

    @regressor.setter
    def regressor(self, arg: Regressor, /) -> None: ...

    @property
    def desired_feedback(self) -> float: ...

    @desired_feedback.setter
    def desired_feedback(self, arg: float, /) -> None: ...

    @property
    def dead_zone(self) -> DeadZoneOptions: ...

    @dead_zone.setter
    def dead_zone(self, arg: DeadZoneOptions, /) -> None: ...

    @property
    def box(self) -> BoxOptions: ...

    @box.setter
    def box(self, arg: BoxOptions, /) -> None: ...

    @property
    def leakage(self) -> LeakageOptions: ...

    @leakage.setter
    def leakage(self, arg: LeakageOptions, /) -> None: ...

    @property
    def composite(self) -> CompositeOptions: ...

    @composite.setter
    def composite(self, arg: CompositeOptions, /) -> None: ...

    @property
    def gain(self) -> GainOptions: ...

    @gain.setter
    def gain(self, arg: GainOptions, /) -> None: ...

class AdaptiveController(Controller):
    def __init__(self, robot: RobotCore, gains: AdaptiveGains, dt: float) -> None: ...

    @property
    def estimates(self) -> tuple:
        """(m^, I^, theta^_FS (nv x 8), theta^_FD (nv x 2))"""

    def parameter_lyapunov(self, m: float, I: float, theta_FS: Annotated[NDArray[numpy.float64], dict(shape=(None, 8), order='C')], theta_FD: Annotated[NDArray[numpy.float64], dict(shape=(None, 2), order='C')]) -> float: ...

    @property
    def composite_regressor(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]:
        """W = (w_m, w_I) of the composite law's last step (nv x 2)"""

    @property
    def prediction_error(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]:
        """eps = W (m^, I^) - y of the composite law's last step"""

class Plant:
    """a simulated arm (cpp/include/apfc/sim/plant.hpp)"""

    def reset(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], z: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')] | None = None) -> None: ...

    def substep(self, tau: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> None: ...

    def set_payload(self, mass: float, inertia: float, offset: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]) -> None: ...

    @property
    def nq(self) -> int: ...

    @property
    def nv(self) -> int: ...

    @property
    def step(self) -> float: ...

    @property
    def joint_names(self) -> list[str]: ...

    @property
    def q(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def v(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def z(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def friction_torque(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    def mass_matrix(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='F')]: ...

    def set_friction_drift(self, drift: FrictionDrift) -> None:
        """the friction's drift (docs/method.md §12); restarts it"""

    @property
    def friction_drifting(self) -> bool: ...

    @property
    def friction_time(self) -> float: ...

    @property
    def temperature(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @property
    def friction_scales(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

def check_friction_drift_run(drift: FrictionDrift, duration: float) -> None: ...

class StepTally:
    """
    what the plant tolerance's splits did since the plant's reset (docs/method.md §2.1)
    """

    @property
    def substeps(self) -> int:
        """substeps advanced with a tolerance"""

    @property
    def steps(self) -> int:
        """Rosenbrock steps they took"""

    @property
    def missed(self) -> int:
        """substeps kept above the tolerance at the finest split (2^6 steps)"""

    @property
    def worst_error(self) -> float:
        """
        the largest scaled error estimate (2.1e) kept; <= 1 meets the tolerance
        """

class PinocchioPlant(Plant):
    def __init__(self, robot: RobotCore, mass: float, inertia: float, friction: Sequence[LuGreCore], step: float, method: str = 'semi_implicit_euler') -> None:
        """
        the arm of `robot` with its true payload appended; `method`: the plant step (semi_implicit_euler or rosenbrock2, docs/method.md §2, §2.1)
        """

    @property
    def method(self) -> str: ...

    @property
    def tolerance(self) -> float:
        """the Rosenbrock step's tolerance (docs/method.md §2.1; 0: off)"""

    @tolerance.setter
    def tolerance(self, arg: float, /) -> None: ...

    @property
    def last_pieces(self) -> int: ...

    @property
    def step_tally(self) -> StepTally: ...

def plant_method_order(method: str) -> int:
    """the order of accuracy of a plant step method (1 or 2)"""

class SimulationDiverged(RuntimeError):
    pass

class VelocityEstimate(enum.Enum):
    exact = 0

    difference = 1

class SensingSettings:
    """cpp/include/apfc/sim/sensing.hpp"""

    def __init__(self) -> None: ...

    @property
    def encoder_resolution(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @encoder_resolution.setter
    def encoder_resolution(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def position_noise(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @position_noise.setter
    def position_noise(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def seed(self) -> int: ...

    @seed.setter
    def seed(self, arg: int, /) -> None: ...

    @property
    def velocity(self) -> VelocityEstimate: ...

    @velocity.setter
    def velocity(self, arg: VelocityEstimate, /) -> None: ...

    @property
    def velocity_filter(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @velocity_filter.setter
    def velocity_filter(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def delay(self) -> int: ...

    @delay.setter
    def delay(self, arg: int, /) -> None: ...

    @property
    def velocity_lag_compensation(self) -> bool: ...

    @velocity_lag_compensation.setter
    def velocity_lag_compensation(self, arg: bool, /) -> None: ...

    @property
    def velocity_lag_order(self) -> int: ...

    @velocity_lag_order.setter
    def velocity_lag_order(self, arg: int, /) -> None: ...

    def check(self, nv: int, control_period: float) -> None: ...

    @property
    def ideal(self) -> bool: ...

class ActuationSettings:
    """cpp/include/apfc/sim/sensing.hpp"""

    def __init__(self) -> None: ...

    @property
    def torque_limit(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @torque_limit.setter
    def torque_limit(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    @property
    def torque_rate_limit(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]: ...

    @torque_rate_limit.setter
    def torque_rate_limit(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')], /) -> None: ...

    def check(self, nv: int) -> None: ...

class PayloadEvent:
    """cpp/include/apfc/sim/simulation.hpp"""

    def __init__(self) -> None: ...

    @property
    def time(self) -> float: ...

    @time.setter
    def time(self, arg: float, /) -> None: ...

    @property
    def mass(self) -> float: ...

    @mass.setter
    def mass(self, arg: float, /) -> None: ...

    @property
    def inertia(self) -> float: ...

    @inertia.setter
    def inertia(self, arg: float, /) -> None: ...

    @property
    def offset(self) -> Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')]: ...

    @offset.setter
    def offset(self, arg: Annotated[NDArray[numpy.float64], dict(shape=(3), order='C')], /) -> None: ...

def check_payload_events(events: Sequence[PayloadEvent], duration: float) -> None: ...

class Sensing:
    def __init__(self, settings: SensingSettings, nv: int, control_period: float) -> None: ...

    def reset(self) -> None: ...

    def measure(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], v: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], a_ref: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')] | None = None) -> tuple:
        """
        (q, v) as the controller sees them; a_ref: the reference's acceleration, for velocity_lag_compensation
        """

    @property
    def lag(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]:
        """per joint, the velocity estimate's DC group delay [s]"""

    @property
    def lag2(self) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]:
        """per joint, the estimate's second-order coefficient c2 dt^2 [s^2]"""

    def filter_coefficients(self, joint: int) -> tuple:
        """(a, b) of y_k = a y_{k-1} + b (x_k + x_{k-1})"""

class Actuation:
    def __init__(self, settings: ActuationSettings, nv: int, delay: int, control_period: float) -> None: ...

    def reset(self) -> None: ...

    def apply(self, tau: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)]) -> Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C')]:
        """the torque the plant gets for the command tau"""

def back_and_forth(start: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], amplitude: Annotated[NDArray[numpy.float64], dict(shape=(None,), writable=False)], duration: float, dt: float, accel_fraction: float = 0.25) -> tuple:
    """
    (q, v, a) of the C++ backAndForth (apfc/trajectory.hpp), for C++ programs
    """

def run_closed_loop(plant: Plant, controller: Controller, q_d: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C')], v_d: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C')], a_d: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C')], control_period: float, substeps: int, runaway_speed: float, truth: tuple[float, float, Annotated[NDArray[numpy.float64], dict(shape=(None, 8), order='C')], Annotated[NDArray[numpy.float64], dict(shape=(None, 2), order='C')]] | None = None, sensing: SensingSettings | None = None, actuation: ActuationSettings | None = None, payload_events: Sequence[PayloadEvent] = [], samples: int = 0, log_every: int = 1, statistics_window: int = 0, progress: Callable | None = None, progress_every: int = 0) -> dict:
    """
    Run the closed loop from the plant's current state; returns the logs as arrays, and
    'statistics' (RunStatistics: per-window sums of |e| and e^2, the applied torque's total
    variation, the largest |estimate|). samples > the reference's rows repeats the
    reference (row k mod (rows - 1)); the log keeps every log_every-th instant (0: none).
    On divergence raises SimulationDiverged with .time, .joint and .log (the logs up to it).
    progress(t): called with the simulated time every progress_every control periods (0:
    about every simulated second) and at the run's end, the GIL held for the call only; an
    exception it raises (KeyboardInterrupt too) stops the run and propagates.
    """

class MujocoPlant(Plant):
    """
    MuJoCo's C API stepping the arm, with the Pinocchio plant's implicit LuGre friction step
    """

    def __init__(self, mjcf: str, joint_names: Sequence[str], friction: Sequence[LuGreCore], step: float, payload_body: str, method: str = 'semi_implicit_euler') -> None:
        """
        the MJCF text of the arm with its payload body (apfc.simulation.mujoco_model.build_mjcf), the robot's joint names in order, one LuGre per joint (or none), the substep, the name of the payload body, and the plant step method (docs/method.md §2, §2.1)
        """

    @property
    def method(self) -> str: ...

    @property
    def tolerance(self) -> float:
        """the Rosenbrock step's tolerance (docs/method.md §2.1; 0: off)"""

    @tolerance.setter
    def tolerance(self, arg: float, /) -> None: ...

    @property
    def last_pieces(self) -> int: ...

    @property
    def step_tally(self) -> StepTally: ...

    @property
    def dofs(self) -> list[int]:
        """MuJoCo's dof index of each robot joint"""
