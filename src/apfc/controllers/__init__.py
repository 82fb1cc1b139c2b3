"""The paper's three controllers (docs/method.md §5-§7), built in the C++ core.

Each factory checks its gains, broadcasts a number to every joint, and returns a C++
controller with `step(t, q, v, q_d, v_d, a_d) -> (tau, status)`, `reset()` and `S`.
Gains that are diagonal matrices in the method are given by their diagonals.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from apfc import _core
from apfc.robot import Robot



def label(name: str) -> str:
    """How results name a controller (apfc.controllers.registry holds the labels)."""
    from apfc.controllers.registry import label as registry_label

    return registry_label(name)


def per_joint(value, n: int, name: str) -> np.ndarray:
    """A number (same for every joint) or one value per joint, as a float vector."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of {n} numbers") from None
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(f"{name} must be a number or a list of {n} numbers (one per joint), "
                         f"got shape {array.shape}")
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


def friction_feedforward(robot: Robot, Lambda, K_S, friction) -> _core.FrictionFeedforwardController:
    """tau = Y_R - K_S S + tau_FS(q_d'): the model-based law plus the static friction curve
    (7) of a fixed model, at the reference velocity (docs/method.md §7.1). friction: one
    apfc.friction.LuGre per joint (the model identified once), or none (no feedforward)."""
    from apfc.errors import FrictionError
    from apfc.friction import LuGre

    models = list(friction)
    for index, model in enumerate(models):
        if not isinstance(model, LuGre):
            raise FrictionError(f"friction_feedforward: friction model {index + 1} is a "
                                f"{type(model).__name__}, not an apfc.friction.LuGre")
    gains = _core.SlidingGains()
    gains.Lambda = per_joint(Lambda, robot.nv, "Lambda")
    gains.K_S = per_joint(K_S, robot.nv, "K_S")
    return _core.FrictionFeedforwardController(robot.core, gains, [m.core for m in models])


ADAPTATIONS = {"paper": _core.Adaptation.paper, "robust": _core.Adaptation.robust}


@dataclass(frozen=True)
class Part:
    """Where a field of apfc.scenario.AdaptiveSpec goes in _core.AdaptiveGains, as the
    field's annotation: `part` names the sub-struct of its part of the law (docs/method.md
    §9: "dead_zone", "box", "leakage", "composite", "gain"), or "law" for the paper's own
    fields on AdaptiveGains itself; `kind` says how the value converts (CONVERSIONS) and
    `width` is the row width of "rows" and "row_bounds". The C++ field has the spec
    field's name."""

    part: str
    kind: str = "value"
    width: int = 0


def _bounds(value, n, width, name):
    low, high = _pair(value, name)
    return _core.Bounds(float(low), float(high))


def _row_bounds(value, n, width, name):
    low, high = _pair(value, name)
    return _core.RowBounds(per_joint_rows(low, n, width, f"{name} (min)"),
                           per_joint_rows(high, n, width, f"{name} (max)"))


# How each kind of spec value becomes its C++ field (the numeric rules, such as min <= max
# or sigma >= 0, are the C++ core's).
CONVERSIONS = {
    "value": lambda value, n, width, name: value,  # a float or a bool, as validated
    "joints": lambda value, n, width, name: per_joint(value, n, name),
    "rows": lambda value, n, width, name: per_joint_rows(value, n, width, name),
    "bounds": _bounds,
    "row_bounds": _row_bounds,
}


@functools.cache
def _parts(spec_type) -> tuple[tuple[str, Part], ...]:
    """(field name, Part) of every field of a spec class that carries a Part, in the
    class's field order (read once per class: the fields' metadata do not change)."""
    fields = ((name, next((m for m in field.metadata if isinstance(m, Part)), None))
              for name, field in spec_type.model_fields.items())
    return tuple((name, part) for name, part in fields if part is not None)


def fill_gains(gains, spec, n: int):
    """Every field of `spec` (an apfc.scenario.AdaptiveSpec) that carries a Part onto its
    sub-struct of `gains` (a _core.AdaptiveGains), field by field; a "choice" (a string of
    the spec) becomes the C++ enum value of that name. None leaves the C++ default."""
    for name, part in _parts(type(spec)):
        value = getattr(spec, name)
        if value is None:
            continue
        target = gains if part.part == "law" else getattr(gains, part.part)
        if part.kind == "choice":
            converted = getattr(type(getattr(target, name)), value)
        else:
            converted = CONVERSIONS[part.kind](value, n, part.width, name)
        setattr(target, name, converted)
    return gains


def adaptive(robot: Robot, Lambda, K_S, *, dt: float = 1e-3, adaptation: str = "paper",
             spec=None, **options) -> _core.AdaptiveController:
    """The adaptive payload and friction compensation of docs/method.md §5-§6, with the
    modifications of §9.

    The options are the fields of the scenario's [controllers.adaptive] table
    (apfc.scenario.AdaptiveSpec, which declares and validates each once): give them as
    keywords, or a validated `spec`. adaptation is "paper" (exactly (18)) or "robust"
    (dead zone and projection). Lambda and K_S are the [controllers] table's, shared with
    the model-based controller. ValueError names a bad field."""
    from apfc.scenario import AdaptiveSpec  # the spec imports this module

    if adaptation not in ADAPTATIONS:
        raise ValueError(f"adaptation must be one of {sorted(ADAPTATIONS)}, got {adaptation!r}")
    if spec is None:
        spec = AdaptiveSpec.of(**options)
    elif options:
        raise ValueError(f"controllers.adaptive: give a spec or options, not both "
                         f"({', '.join(options)})")
    n = robot.nv
    gains = _core.AdaptiveGains()
    gains.Lambda = per_joint(Lambda, n, "Lambda")
    gains.K_S = per_joint(K_S, n, "K_S")
    gains.adaptation = ADAPTATIONS[adaptation]
    fill_gains(gains, spec, n)
    try:
        return _core.AdaptiveController(robot.core, gains, float(dt))
    except ValueError as error:  # the core names the field; say where it lives
        raise type(error)(f"controllers.adaptive: {error}") from None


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
