"""The paper's three controllers (docs/method.md §5-§7), built in the C++ core.

Each factory checks its gains, broadcasts a number to every joint, and returns a C++
controller with `step(t, q, v, q_d, v_d, a_d) -> (tau, status)`, `reset()` and `S`.
Gains that are diagonal matrices in the method are given by their diagonals.
"""

from __future__ import annotations

import numpy as np

from apfc import _core
from apfc.robot import Robot

ADAPTATIONS = {"paper": _core.Adaptation.paper, "robust": _core.Adaptation.robust}


def label(name: str) -> str:
    """How results name a controller (apfc.registry holds the labels)."""
    from apfc.registry import label as registry_label

    return registry_label(name)


FRICTION_VELOCITIES = {
    "measured": _core.FrictionVelocity.measured,
    "desired": _core.FrictionVelocity.desired,
}
REGRESSORS = {"measured": _core.Regressor.measured, "desired": _core.Regressor.desired}
LEAKAGES = {"none": _core.Leakage.none, "sigma": _core.Leakage.sigma, "e": _core.Leakage.e}
# the gain of (m, I, theta_FS): the diagonal gains, or Slotine & Li's least-squares P(t)
COMPOSITE_GAINS = ("gradient", "least_squares")
COMPOSITE_STEPS = ("explicit", "implicit")
# the composite target's torque: as commanded, or as applied after the actuators' limits
COMPOSITE_INPUTS = ("commanded", "applied")  # the composite prediction-error term: at x^_k, or at x^_{k+1}


def per_joint(value, n: int, name: str) -> np.ndarray:
    """A number (same for every joint) or one value per joint, as a float vector."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of {n} numbers") from None
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(f"{name} must be a number or a list of {n} numbers, got shape {array.shape}")
    return array.copy()


def per_joint_rows(value, n: int, width: int, name: str) -> np.ndarray:
    """A number, one number per joint, or an (n, width) array."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers") from None
    if array.ndim == 0:
        return np.full((n, width), float(array))
    if array.shape == (n,):
        return np.repeat(array[:, None], width, axis=1)
    if array.shape == (n, width):
        return array.copy()
    raise ValueError(f"{name} must be a number, {n} numbers or an {n}x{width} array, "
                     f"got shape {array.shape}")


def pid(n: int, Kp, Ki, Kd, integral_limit=np.inf, dt: float = 1e-3) -> _core.PidController:
    """Independent-joint PID: tau = -(Kp e + Kd e' + Ki int e), with the integral clamped
    so that |Ki int e| <= integral_limit (anti-windup)."""
    gains = _core.PidGains()
    gains.Kp = per_joint(Kp, n, "Kp")
    gains.Ki = per_joint(Ki, n, "Ki")
    gains.Kd = per_joint(Kd, n, "Kd")
    gains.integral_limit = per_joint(integral_limit, n, "integral_limit")
    return _core.PidController(gains, float(dt))


def model_based(robot: Robot, Lambda, K_S) -> _core.ModelBasedController:
    """tau = Y_R - K_S S: the arm's model, no payload, no friction (docs/method.md §7)."""
    gains = _core.SlidingGains()
    gains.Lambda = per_joint(Lambda, robot.nv, "Lambda")
    gains.K_S = per_joint(K_S, robot.nv, "K_S")
    return _core.ModelBasedController(robot.core, gains)


def adaptive(
    robot: Robot,
    Lambda,
    K_S,
    Phi,
    D_FM,
    gamma_m: float,
    gamma_I: float,
    Gamma_FS,
    Gamma_FD,
    v_sw,
    adaptation: str = "paper",
    friction_velocity: str = "measured",
    dt: float = 1e-3,
    include_C_I: bool = True,
    *,
    regressor: str = "measured",
    desired_feedback: float = 0.0,
    dead_zone=None,
    m_bounds=None,
    I_bounds=None,
    theta_FS_bounds=None,
    theta_FD_bounds=None,
    leakage: str = "none",
    sigma_m: float = 0.0,
    sigma_I: float = 0.0,
    sigma_FS: float = 0.0,
    sigma_FD: float = 0.0,
    m_nominal: float = 0.0,
    I_nominal: float = 0.0,
    theta_FS_nominal=None,
    theta_FD_nominal=None,
    composite: bool = False,
    composite_time_constant: float = 0.05,
    composite_weight=None,
    composite_step: str = "explicit",
    composite_friction: bool = False,
    composite_min_speed=None,
    composite_gain: str = "gradient",
    composite_forgetting: float = 0.0,
    composite_input: str = "commanded",
) -> _core.AdaptiveController:
    """The adaptive payload and friction compensation of docs/method.md §5-§6.

    v_sw is the controller's guess of the switching velocities: a number, one per joint,
    or an (nv, 2) array of (positive, negative) magnitudes. adaptation is "paper"
    (exactly (18)) or "robust" (dead zone and projection); friction_velocity is
    "measured" or "desired" (which velocity the friction regressors see). include_C_I=False
    gives the paper's model, which drops the C_I term of Y_I (exact only for a SCARA).
    """
    n = robot.nv
    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation must be one of {sorted(ADAPTATIONS)}, got {adaptation!r}")
    if friction_velocity not in FRICTION_VELOCITIES:
        raise ValueError(f"friction_velocity must be one of {sorted(FRICTION_VELOCITIES)}, "
                         f"got {friction_velocity!r}")
    gains = _core.AdaptiveGains()
    gains.Lambda = per_joint(Lambda, n, "Lambda")
    gains.K_S = per_joint(K_S, n, "K_S")
    gains.Phi = per_joint(Phi, n, "Phi")
    gains.D_FM = per_joint(D_FM, n, "D_FM")
    gains.gamma_m = float(gamma_m)
    gains.gamma_I = float(gamma_I)
    gains.Gamma_FS = per_joint_rows(Gamma_FS, n, 8, "Gamma_FS")
    gains.Gamma_FD = per_joint_rows(Gamma_FD, n, 2, "Gamma_FD")
    v_sw = per_joint_rows(v_sw, n, 2, "v_sw")
    gains.v_sw_positive = v_sw[:, 0].copy()
    gains.v_sw_negative = v_sw[:, 1].copy()
    gains.adaptation = ADAPTATIONS[adaptation]
    gains.friction_velocity = FRICTION_VELOCITIES[friction_velocity]
    gains.include_C_I = bool(include_C_I)
    set_modifications(gains, n, regressor=regressor, desired_feedback=desired_feedback,
                      dead_zone=dead_zone, m_bounds=m_bounds, I_bounds=I_bounds,
                      theta_FS_bounds=theta_FS_bounds, theta_FD_bounds=theta_FD_bounds,
                      leakage=leakage, sigma_m=sigma_m, sigma_I=sigma_I, sigma_FS=sigma_FS,
                      sigma_FD=sigma_FD, m_nominal=m_nominal, I_nominal=I_nominal,
                      theta_FS_nominal=theta_FS_nominal, theta_FD_nominal=theta_FD_nominal,
                      composite=composite, composite_time_constant=composite_time_constant,
                      composite_weight=composite_weight, composite_step=composite_step,
                      composite_friction=composite_friction,
                      composite_min_speed=composite_min_speed,
                      composite_gain=composite_gain, composite_forgetting=composite_forgetting,
                      composite_input=composite_input)
    try:
        return _core.AdaptiveController(robot.core, gains, float(dt))
    except ValueError as error:  # the core names the field; say where it lives
        raise ValueError(f"controllers.adaptive: {error}") from None


def set_modifications(gains, n: int, *, regressor, desired_feedback, dead_zone, m_bounds,
                      I_bounds, theta_FS_bounds, theta_FD_bounds, leakage, sigma_m, sigma_I,
                      sigma_FS, sigma_FD, m_nominal, I_nominal, theta_FS_nominal,
                      theta_FD_nominal, composite, composite_time_constant, composite_weight,
                      composite_step="explicit", composite_friction=False,
                      composite_min_speed=None, composite_gain="gradient",
                      composite_forgetting=0.0, composite_input="commanded"):
    """The adaptation modifications of docs/method.md §9 onto `gains` (converted only; the
    numeric rules, such as min <= max or sigma >= 0, are checked by the C++ core).

    Bounds are [min, max]; for theta_FS and theta_FD each side is a number, one number
    per joint, or an (nv, 8) / (nv, 2) array. None leaves a group unbounded."""
    if regressor not in REGRESSORS:
        raise ValueError(f"regressor must be one of {sorted(REGRESSORS)}, got {regressor!r}")
    if leakage not in LEAKAGES:
        raise ValueError(f"leakage must be one of {sorted(LEAKAGES)}, got {leakage!r}")
    if composite_step not in COMPOSITE_STEPS:
        raise ValueError(f"composite_step must be one of {sorted(COMPOSITE_STEPS)}, "
                         f"got {composite_step!r}")
    gains.regressor = REGRESSORS[regressor]
    gains.composite_implicit = composite_step == "implicit"
    gains.desired_feedback = float(desired_feedback)
    if dead_zone is not None:
        gains.dead_zone = per_joint(dead_zone, n, "dead_zone")
    for name, bounds in (("m", m_bounds), ("I", I_bounds)):
        if bounds is not None:
            low, high = _pair(bounds, f"{name}_bounds")
            setattr(gains, f"{name}_min", float(low))
            setattr(gains, f"{name}_max", float(high))
    for name, bounds, width in (("theta_FS", theta_FS_bounds, 8), ("theta_FD", theta_FD_bounds, 2)):
        if bounds is not None:
            low, high = _pair(bounds, f"{name}_bounds")
            setattr(gains, f"{name}_min", per_joint_rows(low, n, width, f"{name}_bounds (min)"))
            setattr(gains, f"{name}_max", per_joint_rows(high, n, width, f"{name}_bounds (max)"))
    gains.leakage = LEAKAGES[leakage]
    for name, value in (("sigma_m", sigma_m), ("sigma_I", sigma_I), ("sigma_FS", sigma_FS),
                        ("sigma_FD", sigma_FD), ("m_nominal", m_nominal),
                        ("I_nominal", I_nominal),
                        ("composite_time_constant", composite_time_constant)):
        setattr(gains, name, float(value))
    if theta_FS_nominal is not None:
        gains.theta_FS_nominal = per_joint_rows(theta_FS_nominal, n, 8, "theta_FS_nominal")
    if theta_FD_nominal is not None:
        gains.theta_FD_nominal = per_joint_rows(theta_FD_nominal, n, 2, "theta_FD_nominal")
    gains.composite = bool(composite)
    gains.composite_friction = bool(composite_friction)
    if composite_gain not in COMPOSITE_GAINS:
        raise ValueError(f"composite_gain must be one of {sorted(COMPOSITE_GAINS)}, "
                         f"got {composite_gain!r}")
    gains.composite_least_squares = composite_gain == "least_squares"
    if composite_input not in COMPOSITE_INPUTS:
        raise ValueError(f"composite_input must be one of {sorted(COMPOSITE_INPUTS)}, "
                         f"got {composite_input!r}")
    gains.composite_applied_input = composite_input == "applied"
    gains.composite_forgetting = float(composite_forgetting)
    if composite_min_speed is not None:
        gains.composite_min_speed = per_joint(composite_min_speed, n, "composite_min_speed")
    if composite_weight is not None:
        gains.composite_weight = per_joint(composite_weight, n, "composite_weight")


def _pair(bounds, name: str):
    if isinstance(bounds, (str, bytes)) or not hasattr(bounds, "__len__") or len(bounds) != 2:
        raise ValueError(f"{name} must be [min, max]")
    return bounds[0], bounds[1]


def dead_zone_width(resolution, Lambda, dt: float, filter_cutoff: float,
                    noise_std=0.0, k: float = 3.0) -> np.ndarray:
    """The dead-zone rule of docs/method.md §9: delta_i = k std(n_S,i), the standard
    deviation of the noise that the loop's sensing (§9.2) puts on S_i = e_i' + Lambda_i e_i.

    The position noise n_q has variance res^2/12 (uniform quantization) + noise_std^2, white
    at the control rate. The velocity estimate is the backward difference (n_q,k -
    n_q,k-1)/dt through the loop's filter y_k = a y_k-1 + b (x_k + x_k-1), K = tan(pi f_c
    dt), a = (1 - K)/(1 + K), b = K/(1 + K) (none for f_c = 0). So n_S = h * n_q with h the
    impulse response of Lambda + that velocity path; its variance is var(n_q) sum h_j^2,
    summed here until the filter has decayed. k = 3 keeps the noise inside the zone 99.7 %
    of the time for Gaussian noise."""
    resolution, Lambda = np.asarray(resolution, float), np.asarray(Lambda, float)
    variance = resolution ** 2 / 12.0 + np.asarray(noise_std, float) ** 2
    pole = gain = 0.0
    if filter_cutoff > 0:
        K = np.tan(np.pi * filter_cutoff * dt)
        pole, gain = (1.0 - K) / (1.0 + K), K / (1.0 + K)
    difference = np.zeros(int(np.ceil(60.0 / max(1.0 - abs(pole), 1e-6))) + 3)
    difference[0], difference[1] = 1.0 / dt, -1.0 / dt
    if filter_cutoff > 0:
        velocity = np.empty_like(difference)
        previous_in = previous_out = 0.0
        for j, x in enumerate(difference):
            previous_out = pole * previous_out + gain * (x + previous_in)
            previous_in = x
            velocity[j] = previous_out
    else:
        velocity = difference
    gain_sq = np.array([np.sum(np.concatenate([[velocity[0] + lam], velocity[1:]]) ** 2)
                        for lam in np.atleast_1d(Lambda)])
    return k * np.sqrt(variance * gain_sq)
