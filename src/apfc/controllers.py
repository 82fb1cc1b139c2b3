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
# How results name each controller, in tables and figures alike.
LABELS = {
    "pid": "PID",
    "model_based": "model-based",
    "adaptive": "adaptive (paper)",
    "adaptive_robust": "adaptive (robust)",
}


def label(name: str) -> str:
    return LABELS.get(name, name)


FRICTION_VELOCITIES = {
    "measured": _core.FrictionVelocity.measured,
    "desired": _core.FrictionVelocity.desired,
}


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
    return _core.AdaptiveController(robot.core, gains, float(dt))
