"""Friction that drifts (docs/method.md §12): the scenario tables [friction_thermal],
[[friction_events]] and [friction_wear], checked and turned into the core's FrictionDrift.

Without any of the three tables a scenario has no drift (Experiment.friction_drift is None)
and its runs are bit for bit those of a constant friction."""
from __future__ import annotations

import math
from typing import Union

import numpy as np
from pydantic import BaseModel, ConfigDict

from apfc import _core
from apfc.controllers import per_joint

PerJoint = Union[float, list[float]]

# §12.2's defaults: a warm rise of 20 K takes Fc and Fs to 0.8 and Fv to 0.5 of their cold
# values (the sizes the literature gives, docs/method.md §12).
DEFAULT_WARM_RISE = 20.0  # K
DEFAULT_BETA = {"Fc": math.log(1 / 0.8) / DEFAULT_WARM_RISE,
                "Fs": math.log(1 / 0.8) / DEFAULT_WARM_RISE,
                "Fv": math.log(2.0) / DEFAULT_WARM_RISE,
                "vs": 0.0}
DEFAULT_TIME_CONSTANT = 1200.0  # s: 95 % of the warm-up within an hour (3 tau_th)
DEFAULT_AMBIENT = 20.0          # °C
IDLE_RESISTANCE = 1.0           # K/W for a joint the reference does not move
MAX_EFFECT_SCALE = 2.0
MAX_LOG_SCALE = math.log(1e6)  # |beta| warm_rise: the core holds every scale in [1e-6, 1e6]
PARAMETERS = ("Fc", "Fs", "Fv", "vs")
# The scales are refreshed once one may have moved by this much of itself since the last
# refresh (docs/method.md §12.4): 2.9e-4 K of the published Fv's beta; far below any
# friction model's accuracy, and most control instants of a warm-up then skip the exp calls.
REFRESH_TOLERANCE = 1e-5


class _Strict(BaseModel):
    # as apfc.scenario's tables: unknown keys and quoted numbers are errors
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class FrictionThermalSpec(_Strict):
    """Each joint's temperature (docs/method.md §12.1) and the parameters' dependence on it
    (§12.2). The table alone, with its defaults, is the published warm-up: a cold start at
    the ambient temperature, R_th calibrated so the reference warms every moving joint by
    warm_rise, Fc and Fs -20 % and Fv -50 % at that rise."""

    time_constant: PerJoint = DEFAULT_TIME_CONSTANT  # s, tau_th = R_th C_th
    resistance: PerJoint | None = None  # K/W; none: warm_rise / the reference's mean friction power
    warm_rise: float = DEFAULT_WARM_RISE  # K, the steady rise the calibrated R_th aims at
    ambient: PerJoint = DEFAULT_AMBIENT   # °C
    initial: PerJoint | None = None       # °C at the start; none: ambient (a cold start)
    reference: PerJoint | None = None     # °C where [[friction]] holds; none: initial
    copper_loss: PerJoint = 0.0           # W/(N m)^2: heat k_cu tau^2 of the applied torque
    effect_scale: float = 1.0             # 0..2: multiplies every beta (0: no temperature effect)
    beta_Fc: PerJoint = DEFAULT_BETA["Fc"]  # 1/K: p(T) = p_ref exp(-beta (T - T_ref))
    beta_Fs: PerJoint = DEFAULT_BETA["Fs"]
    beta_Fv: PerJoint = DEFAULT_BETA["Fv"]
    beta_vs: PerJoint = DEFAULT_BETA["vs"]


class FrictionEventSpec(_Strict):
    """At the first plant substep end at or after t, `joint`'s parameters are multiplied by
    the factors (docs/method.md §12.3); the controllers are not told."""

    t: float
    joint: str
    Fc: float = 1.0
    Fs: float = 1.0
    Fv: float = 1.0
    vs: float = 1.0


class FrictionWearSpec(_Strict):
    """A linear drift per hour of each parameter: p (1 + rate t / 3600 s) (§12.3)."""

    Fc: PerJoint = 0.0
    Fs: PerJoint = 0.0
    Fv: PerJoint = 0.0
    vs: PerJoint = 0.0


def _positive(x: float) -> bool:
    return math.isfinite(x) and x > 0.0


def _require(values: np.ndarray, ok, name: str, rule: str, joint_names) -> None:
    for k, value in enumerate(values):
        if not ok(value):
            raise ValueError(f"{name} of joint {joint_names[k]} must be {rule}, got {value:g}")


def reference_power(friction, reference, scales=None) -> np.ndarray:
    """P_k of docs/method.md §12.2: the mean over the reference of |tau_FS,k(v_d) v_d|, the
    static curve (7) at the desired velocity, with each joint's parameters times `scales`
    (n x 4: Fc, Fs, Fv, vs; none: the nominal ones)."""
    # one cycle of a repeated reference (the soak's hour is never tiled)
    v = np.asarray(getattr(reference, "cycle", reference).v, dtype=float)
    power = np.zeros(v.shape[1])
    for k, lugre in enumerate(friction):
        s = np.ones(4) if scales is None else np.asarray(scales[k], dtype=float)
        vk = v[:, k]
        torque = np.zeros_like(vk)
        for side, moving in (("positive", vk > 0), ("negative", vk < 0)):
            d = getattr(lugre.core, side)
            Fc, Fs, Fv, vs = d.Fc * s[0], d.Fs * s[1], d.Fv * s[2], d.vs * s[3]
            u = np.abs(vk[moving])
            torque[moving] = (Fc + (Fs - Fc) * np.exp(-u / vs)) + Fv * u  # |tau_FS|
        power[k] = float(np.mean(torque * np.abs(vk)))
    return power


def thermal(spec: FrictionThermalSpec, friction, reference, joint_names) -> list:
    """The core's JointThermal per joint. ValueError naming the field."""
    n = len(joint_names)
    name = "friction_thermal"
    if not friction:
        raise ValueError(f"{name} needs a [[friction]] table for every joint (the plant has none)")
    if not (math.isfinite(spec.effect_scale) and 0.0 <= spec.effect_scale <= MAX_EFFECT_SCALE):
        raise ValueError(f"{name}.effect_scale must be within [0, {MAX_EFFECT_SCALE:g}], "
                         f"got {spec.effect_scale:g}")
    if not (math.isfinite(spec.warm_rise) and spec.warm_rise > 0.0):
        raise ValueError(f"{name}.warm_rise must be finite and > 0 (K), got {spec.warm_rise:g}")
    finite = math.isfinite
    tau = per_joint(spec.time_constant, n, f"{name}.time_constant")
    _require(tau, _positive, f"{name}.time_constant", "finite and > 0 (s)", joint_names)
    ambient = per_joint(spec.ambient, n, f"{name}.ambient")
    _require(ambient, finite, f"{name}.ambient", "finite", joint_names)
    initial = ambient if spec.initial is None else per_joint(spec.initial, n, f"{name}.initial")
    _require(initial, finite, f"{name}.initial", "finite", joint_names)
    t_ref = initial if spec.reference is None else per_joint(spec.reference, n,
                                                              f"{name}.reference")
    _require(t_ref, finite, f"{name}.reference", "finite", joint_names)
    copper = per_joint(spec.copper_loss, n, f"{name}.copper_loss")
    _require(copper, lambda x: math.isfinite(x) and x >= 0.0, f"{name}.copper_loss",
             "finite and >= 0", joint_names)
    betas = {}
    for p in PARAMETERS:
        field = f"{name}.beta_{p}"
        betas[p] = per_joint(getattr(spec, f"beta_{p}"), n, field) * spec.effect_scale
        _require(betas[p], finite, field, "finite", joint_names)
        # exp(-beta warm_rise) within the core's scale range [1e-6, 1e6] (docs/method.md
        # §12.4): beyond it the warm parameter is 0 or overflows
        _require(betas[p], lambda b: abs(b) * spec.warm_rise <= MAX_LOG_SCALE, field,
                 f"at most {MAX_LOG_SCALE / spec.warm_rise:.3g} 1/K in magnitude (x "
                 f"warm_rise = {spec.warm_rise:g} K, within a million-fold change)",
                 joint_names)
    if spec.resistance is None:
        # R_th such that the warm state (parameters at T_ref + warm_rise) dissipates the
        # power that holds it there: the reached rise is warm_rise, whatever effect_scale.
        with np.errstate(over="ignore", invalid="ignore"):
            warm = np.column_stack([np.exp(-betas[p] * (ambient + spec.warm_rise - t_ref))
                                    for p in PARAMETERS])
            power = reference_power(friction, reference, warm)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            resistance = np.where(power > 0.0,
                                  spec.warm_rise / np.where(power > 0.0, power, 1.0),
                                  IDLE_RESISTANCE)
        _require(resistance, _positive, f"{name}.resistance (from warm_rise)",
                 "finite and > 0 (K/W)", joint_names)
    else:
        resistance = per_joint(spec.resistance, n, f"{name}.resistance")
        _require(resistance, _positive, f"{name}.resistance", "finite and > 0 (K/W)", joint_names)
    joints = []
    for k in range(n):
        j = _core.JointThermal()
        j.time_constant, j.resistance = float(tau[k]), float(resistance[k])
        j.ambient, j.initial, j.reference = float(ambient[k]), float(initial[k]), float(t_ref[k])
        j.copper_loss = float(copper[k])
        j.beta = _core.FrictionScales(*(float(betas[p][k]) for p in PARAMETERS))
        joints.append(j)
    return joints


def events(specs: list[FrictionEventSpec], joint_names, duration: float) -> list:
    """The core's FrictionEvent list. ValueError naming friction_events[i] and the field."""
    out = []
    for i, spec in enumerate(specs):
        where = f"friction_events[{i}]"
        if spec.joint not in joint_names:
            raise ValueError(f"{where}.joint: unknown joint {spec.joint!r}; the robot's joints: "
                             f"{', '.join(joint_names)}")
        if not (math.isfinite(spec.t) and 0.0 <= spec.t <= duration):
            raise ValueError(f"{where}.t = {spec.t:g} s is outside the run [0, {duration:g}] s")
        if i > 0 and not spec.t >= specs[i - 1].t:
            raise ValueError(f"{where}.t = {spec.t:g} s is before friction_events[{i - 1}].t = "
                             f"{specs[i - 1].t:g} s (events in time order)")
        for p in PARAMETERS:
            factor = getattr(spec, p)
            if not (math.isfinite(factor) and factor > 0.0):
                raise ValueError(f"{where}.{p} = {factor:g}: a factor must be finite and > 0")
        event = _core.FrictionEvent()
        event.time, event.joint = float(spec.t), joint_names.index(spec.joint)
        event.factors = _core.FrictionScales(*(float(getattr(spec, p)) for p in PARAMETERS))
        out.append(event)
    return out


def wear(spec: FrictionWearSpec, joint_names, duration: float) -> list:
    """The core's per-joint wear rates. ValueError naming friction_wear.<p>."""
    n = len(joint_names)
    rates = {}
    for p in PARAMETERS:
        field = f"friction_wear.{p}"
        rates[p] = per_joint(getattr(spec, p), n, field)
        _require(rates[p], math.isfinite, field, "finite (per hour)", joint_names)
        end = 1.0 + rates[p] * duration / 3600.0
        for k in np.flatnonzero(~(end > 0.0)):
            raise ValueError(f"{field} of joint {joint_names[k]} = {rates[p][k]:g} per hour takes "
                             f"the parameter to <= 0 within the run (1 + w t / 3600 s = "
                             f"{end[k]:g} at t = {duration:g} s)")
    return [_core.FrictionScales(*(float(rates[p][k]) for p in PARAMETERS)) for k in range(n)]


def build(thermal_spec, event_specs, wear_spec, friction, reference, joint_names,
          duration: float, substeps: int):
    """The core's FrictionDrift of the three tables, or None without any of them. Its scales
    follow T at the control instants (every `substeps` plant substeps, the loop's per
    period), within REFRESH_TOLERANCE of themselves (docs/method.md §12.4)."""
    if thermal_spec is None and not event_specs and wear_spec is None:
        return None
    if not friction:
        raise ValueError("friction drift ([friction_thermal], [[friction_events]], "
                         "[friction_wear]) needs a [[friction]] table for every joint")
    drift = _core.FrictionDrift()
    if thermal_spec is not None:
        drift.thermal = thermal(thermal_spec, friction, reference, joint_names)
    drift.events = events(event_specs, joint_names, duration)
    if wear_spec is not None:
        drift.wear = wear(wear_spec, joint_names, duration)
    drift.refresh_every = substeps
    drift.refresh_tolerance = REFRESH_TOLERANCE
    _core.check_friction_drift(drift, len(joint_names))
    _core.check_friction_drift_run(drift, duration)
    return drift


def nominal_parameters(friction) -> dict:
    """{"Fc": {"positive": [per joint], "negative": [...]}, ...}: the nominal (reference)
    parameters, JSON-ready (Result.truth["friction"])."""
    return {p: {side: [float(getattr(getattr(lugre.core, side), p)) for lugre in friction]
                for side in ("positive", "negative")} for p in PARAMETERS}


def truth_from_nominal(nominal: dict, scales) -> dict:
    """The true parameters over time from a log's friction_scales (rows x 4 n): each
    parameter, direction and joint, nominal times scale, the one product the core computes
    (docs/method.md §12.4): {"Fc": {"positive": rows x n, "negative": rows x n}, ...}."""
    scales = np.asarray(scales, dtype=float)
    return {p: {side: scales[:, index::4] * np.asarray(nominal[p][side], dtype=float)
                for side in ("positive", "negative")}
            for index, p in enumerate(PARAMETERS)}
