"""The named variants of the adaptive law (docs/method.md §9), and the default law.

A variant is a set of [controllers.adaptive] fields (the modifications of §9) derived from
a scenario by a documented rule: the box from physics and the arm's rating
(RATED_LOAD_FACTOR times the scenario's rated payload, PayloadSpec.rated), theta_FD in [0, D_FM] and
|theta_FS| <= 4 D_FM / v_sw; the leakage rates sigma gamma = 0.01 /s toward 0; the dead
zone, and recommended_drift's boundary layer, from the sensing preset
(controllers.dead_zone_width); composite adaptation with
T_f = 0.1 s, R = 10/K_S and the implicit step. The soak study (apfc.studies.soak) runs
them side by side; the registry (apfc.controllers.registry) builds the default law "adaptive" from
the "recommended" variant.

The default law (`default_modifications`): the recommended variant, with the scenario
table's own settings of its tunable fields (the box, the composite filter's T_f and R,
lambda_0, ...) taking precedence; the fields that make it the recommended law (the desired
regressor, composite least squares with theta_FS in the regression, the implicit step)
cannot be set to another value, and the paper-law field include_C_I = false has no
place in it: either is a one-line DefaultLawFieldError naming
the field.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from apfc import controllers
from apfc.errors import GainsError

RATED_LOAD_FACTOR = 2.0  # the box: m^ <= 2 m, I^ <= 2 I (the arm's rated load)
# The recommended variant's upper face of theta_FD, as a share of D_FM. Inside the boundary
# layer the switching term feeds back (D_FM + theta^_FD)/Phi = (1 + c) K_S/2 on S once
# theta^_FD sits on a face c D_FM (Phi = 2 D_FM/K_S), which it does under noise: c = 1 doubles
# the feedback on the noisy S. 0.25 is the largest of {0, 0.25, 0.5, 1} whose 3-minute
# soaks keep the torque's variation within 2x the PID's on the SCARA and the Panda under
# good and coarse sensing (docs/soak.md, "theta_FD's face").
THETA_FD_FACE = 0.25
# lambda_0 of the recommended variant's least-squares gain [1/s]: P relaxes toward P(0) over
# 10 s, a third of the soak's payload-event period; of {0.1, 0.5, 2} /s the one with the
# lowest 3-minute coarse-sensing E_A on the SCARA (0.5 and 2 also miss the UR5's two-cycle I^).
# Chosen with the covariance form; the information form forgets Omega at the same rate.
COMPOSITE_FORGETTING = 0.1
# lambda_F of recommended_separated's friction blocks [1/s] (time-scale separation,
# docs/method.md §9.5): the payload steps and the friction drifts over tens of minutes
# (§12), so theta_FS's information forgets COMPOSITE_FORGETTING / FRICTION_FORGETTING = 100
# times slower than (m, I)'s, and a payload event's prediction error goes into m^ and I^
# more than into the friction lines. Not the default: docs/default-law.md, "Time-scale
# separation".
FRICTION_FORGETTING = 0.001
COMPOSITE_TIME_CONSTANT = 0.1  # s, T_f of the composite filter
# The default law's options for friction that drifts, as [controllers.adaptive] fields: the
# time-scale separation ((9.5c)), the filter's signals linear between samples ((9.3a), no
# bias of order dt in m^), m^, I^ restarting their information at each payload event the
# program reports ((9.5d)), and the prediction rows off while the filter mixes the old
# payload with the new (the event gate, §9.5). recommended_separated has the first;
# recommended_drift all four and, from the sensing, a boundary layer no narrower than S's
# noise (_derive; docs/drift.md, "Sensing whose velocity estimate is compensated"). Until
# 2026-12-18 (stop 38) recommended_drift had the first three only (PRE_GATE_DRIFT_OPTIONS).
SEPARATION = {"composite_friction_forgetting": FRICTION_FORGETTING}
FIRST_ORDER_HOLD = {"composite_signal_hold": "first_order"}
PAYLOAD_RESTART = {"composite_payload_restart": True}
EVENT_GATE = {"composite_event_gate": True}
PRE_GATE_DRIFT_OPTIONS = {**SEPARATION, **FIRST_ORDER_HOLD, **PAYLOAD_RESTART}
DRIFT_OPTIONS = {**PRE_GATE_DRIFT_OPTIONS, **EVENT_GATE}
LEAKAGE_RATE = 0.01  # 1/s, sigma gamma of the leakage variants

# The forms of the recommended law's least-squares gain as [controllers.adaptive] fields
# (docs/method.md §9.5): the covariance form P (recommended_covariance's), the information
# form Omega = P^-1 with the plain forgetting, and with the scaled forgetting (9.5b), which
# is the recommended variant's own.
GAIN_FORMS = {
    "least_squares": {"composite_gain": "least_squares", "composite_forgetting_scaled": False},
    "information": {"composite_gain": "information", "composite_forgetting_scaled": False},
    "information_scaled": {"composite_gain": "information", "composite_forgetting_scaled": True},
}

# Every named variant, in the soak table's order.
NAMES = ("paper", "robust", "projection", "sigma", "e_mod", "desired", "dead_zone",
         "composite", "composite_explicit", "desired_composite", "recommended_gradient",
         "recommended_friction", "recommended", "recommended_separated", "recommended_drift",
         "recommended_covariance", "recommended_dead_zone")
# The variant the default law "adaptive" is built from.
DEFAULT = "recommended"

# The default law's defining fields: set in the table, they must have these values (or one
# of ALSO_DEFINING's: "least_squares" is the covariance form of the same gain, §9.5).
DEFINING = {"regressor": "desired", "composite": True, "composite_friction": True,
            "composite_gain": "information", "composite_step": "implicit"}
ALSO_DEFINING = {"composite_gain": ("least_squares",)}
# Fields of the paper's law with no place in the default one, and the one value the default
# law takes: include_C_I = false is the paper's model (exact only for a SCARA). (With the
# desired regressor every friction regressor sees q_d' whatever friction_velocity says, as
# friction_velocity = "desired" does in the paper's law: either value means the same.)
PAPER_ONLY = {"include_C_I": True}


class LawFieldError(GainsError):
    """A [controllers.adaptive] field for one adaptive law that another cannot take: an
    error when that law runs, not of the scenario (the other law may run it)."""


class DefaultLawFieldError(LawFieldError):
    """A [controllers.adaptive] field that the default law cannot take."""


class PaperLawFieldError(LawFieldError):
    """A field for the default law's gain in a table that the paper's law, which takes the
    table as written, cannot run."""


# The default law's fields that need its gain form: set in a table that keeps the paper's
# gradient gain, they are for the default law.
INFORMATION_FIELDS = ("composite_friction_forgetting", "composite_payload_restart")


# ... and those that need composite adaptation, at a value other than their default
COMPOSITE_FIELDS = {"composite_regression": "measured"}


def check_paper_table(spec) -> None:
    """PaperLawFieldError naming a field of INFORMATION_FIELDS that `spec` (the table as
    written) sets without composite_gain = "information", or of COMPOSITE_FIELDS set
    without composite = true."""
    for name in INFORMATION_FIELDS:
        if getattr(spec, name) not in (None, False) and spec.composite_gain != "information":
            raise PaperLawFieldError(
                f"controllers.adaptive.{name} needs composite_gain = \"information\", which "
                "the table does not set: it is a field for the default law (adaptive); the "
                "paper's law (adaptive_paper) takes the table as written")
    for name, default in COMPOSITE_FIELDS.items():
        if getattr(spec, name) != default and not spec.composite:
            raise PaperLawFieldError(
                f"controllers.adaptive.{name} needs composite = true, which the table does "
                "not set: it is a field for the default law (adaptive); the paper's law "
                "(adaptive_paper) takes the table as written")


def prismatic_joints(scenario) -> list[bool]:
    model = scenario.robot_model().pinocchio_model()
    return ["P" in model.joints[j].shortname() for j in range(1, model.njoints)]


def sensing_spec(scenario, sensing: str) -> dict | None:
    """The [sensing] table of the preset (None for "ideal": the exact state)."""
    from apfc.scenario.shipped import SENSING_PRESETS, sensing_table

    if sensing != "ideal" and sensing not in SENSING_PRESETS:
        raise ValueError(f"unknown sensing {sensing!r}; known: ideal, {', '.join(SENSING_PRESETS)}")
    return None if sensing == "ideal" else sensing_table(sensing, prismatic_joints(scenario))


def modifications(scenario, name: str, sensing: str = "ideal",
                  theta_fd_face: float = THETA_FD_FACE, robot=None) -> dict:
    """The [controllers.adaptive] overrides of the named variant on `scenario` (the module
    docstring gives the rules; the dead zone depends on the sensing preset). robot: the
    scenario's apfc.Robot, for a scenario that is being built."""
    if name not in NAMES:
        raise ValueError(f"unknown adaptive variant {name!r}; known: {', '.join(NAMES)}")
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        derived = _derive(scenario, name, sensing, theta_fd_face, robot)
    for key, value in derived.items():  # a gain so extreme that a derived value overflows
        numbers = np.asarray(value, dtype=object).ravel() if not isinstance(value, str) else []
        if any(isinstance(x, float) and not np.isfinite(x) for x in numbers):
            raise GainsError(f"controllers.adaptive.{key}, derived for the {name} law from "
                             f"{DERIVED_FROM.get(key, 'the scenario')}, is not finite: those "
                             "values are too extreme for it")
    return derived


# What each derived field of a variant is computed from (its error names them).
DERIVED_FROM = {"composite_weight": "controllers.K_S (R = c / K_S)",
                "theta_FS_bounds": "controllers.adaptive.D_FM and v_sw (4 D_FM / v_sw)",
                "theta_FD_bounds": "controllers.adaptive.D_FM",
                "m_bounds": "payload.rated_mass (default payload.mass)",
                "I_bounds": "payload.rated_inertia (default payload.inertia)",
                "dead_zone": "the sensing preset and controllers.Lambda",
                "Phi": "controllers.adaptive.Phi, the sensing preset and controllers.Lambda"}


def _derive(scenario, name: str, sensing: str, theta_fd_face: float, robot) -> dict:
    """The variant's overrides (modifications' body, with numpy's warnings off)."""
    n = (robot or scenario.robot_model()).nv
    a, c = scenario.controllers.adaptive, scenario.controllers
    D_FM = controllers.per_joint(a.D_FM, n, "D_FM")
    v_sw = controllers.per_joint_rows(a.v_sw, n, 2, "v_sw").min(axis=1)
    K_S = controllers.per_joint(c.K_S, n, "K_S")
    Lambda = controllers.per_joint(c.Lambda, n, "Lambda")
    m, inertia = scenario.payload.rated
    box = {"m_bounds": [0.0, RATED_LOAD_FACTOR * m], "I_bounds": [0.0, RATED_LOAD_FACTOR * inertia],
           "theta_FD_bounds": [0.0, D_FM.tolist()],
           "theta_FS_bounds": [(-4 * D_FM / v_sw).tolist(), (4 * D_FM / v_sw).tolist()]}
    sigma = {"sigma_m": LEAKAGE_RATE / max(a.gamma_m, 1e-300),
             "sigma_I": LEAKAGE_RATE / max(a.gamma_I, 1e-300),
             "sigma_FS": LEAKAGE_RATE / max(float(np.max(a.Gamma_FS)), 1e-300),
             "sigma_FD": LEAKAGE_RATE / max(float(np.max(a.Gamma_FD)), 1e-300)}
    # 3 std of the noise the sensing preset puts on S (the dead-zone rule, docs/method.md §9)
    from_sensing = name in ("dead_zone", "recommended_dead_zone", "recommended_drift")
    spec = sensing_spec(scenario, sensing) if from_sensing else None
    zone = (np.zeros(n) if spec is None else controllers.dead_zone_width(
        spec["encoder_resolution"], Lambda, scenario.timing.control_period,
        spec["velocity_filter"]))
    # A boundary layer narrower than that noise lets the switching term relay on it, and
    # the relay's mean takes up friction that theta^_FS then leaves out (docs/drift.md, "Why
    # the implied curve misses"): recommended_drift's Phi is at least the zone.
    layer_over_noise = np.maximum(controllers.per_joint(a.Phi, n, "Phi"), zone)
    faced = {**box, "theta_FD_bounds": [0.0, (theta_fd_face * D_FM).tolist()]}
    composite = {"composite": True, "composite_time_constant": COMPOSITE_TIME_CONSTANT,
                 "composite_weight": (10.0 / K_S).tolist(), "composite_step": "implicit"}
    # The recommended law (docs/method.md §9.5, §9.6): recommended_friction (below) with
    # Slotine & Li's least-squares gain on (m, I, theta_FS) in information form,
    # Omega = P^-1, with the scaled forgetting (9.5b) at COMPOSITE_FORGETTING: the covariance
    # form's forgetting on the most informed coordinate, at 0.3-0.6 of its step's cost
    # (docs/default-law.md), and R = 1/K_S (of {10, 1, 0.1}/K_S: the smallest that meets the
    # two-cycle goal on the SCARA, Panda and UR5; the smaller R, the lower the coarse-sensing
    # E_A; docs/method.md §9.5).
    recommended = {**faced, "regressor": "desired", **composite,
                   "composite_weight": (1.0 / K_S).tolist(), "composite_friction": True,
                   **GAIN_FORMS["information_scaled"],
                   "composite_forgetting": COMPOSITE_FORGETTING}
    variants = {
        "paper": {},
        "robust": {},  # the "robust" law of docs/method.md §6 (the controller adaptive_robust)
        "projection": box,
        "sigma": {**box, "leakage": "sigma", **sigma},
        "e_mod": {**box, "leakage": "e", **sigma},
        "desired": {**box, "regressor": "desired"},
        "dead_zone": {**box, "dead_zone": zone.tolist()},
        "composite": {**box, **composite},
        # The composite term by the explicit Euler step: dt gamma W^T R W passes 2 on the
        # SCARA, and m^, I^ chatter between the faces of the box (docs/method.md §9.3).
        "composite_explicit": {**box, **composite, "composite_step": "explicit"},
        # desired compensation + the box + composite adaptation, theta_FD's box up to D_FM
        "desired_composite": {**box, "regressor": "desired", **composite},
        # desired_composite with theta_FD in [0, THETA_FD_FACE D_FM]: see docs/method.md §9.3
        # (theta^_FD only grows, so under noise it ends on its upper face, and that face
        # sets the switching term's gain on S inside the boundary layer; docs/soak.md).
        # The recommended variant before the least-squares gain.
        "recommended_gradient": {**faced, "regressor": "desired", **composite},
        # ... with theta^_FS in the composite regression, diagonal gains (docs/method.md §9.5)
        "recommended_friction": {**faced, "regressor": "desired", **composite,
                                 "composite_friction": True},
        "recommended": recommended,  # (above)
        # ... with theta_FS's blocks of Omega forgetting at FRICTION_FORGETTING rho instead of
        # lambda_0 rho ((9.5c), docs/default-law.md, "Time-scale separation").
        "recommended_separated": {**recommended, **SEPARATION},
        # ... for friction that drifts under a program that reports its grasps (DRIFT_OPTIONS),
        # its boundary layer over S's noise (above)
        "recommended_drift": {**recommended, **DRIFT_OPTIONS, "Phi": layer_over_noise.tolist()},
        # The recommended law until 2026-12-17: the same gain in covariance form, P(t),
        # forgetting toward P(0) at COMPOSITE_FORGETTING (Slotine & Li's P' = lambda_0
        # (P_0 - P) - P X^T R X P).
        "recommended_covariance": {**recommended, **GAIN_FORMS["least_squares"]},
        # desired_composite + the dead zone of the rule, from the sensing preset.
        "recommended_dead_zone": {**box, "regressor": "desired", **composite,
                                  "dead_zone": zone.tolist()},
    }
    return variants[name]


def default_modifications(scenario, robot=None) -> dict:
    """The keyword arguments of controllers.adaptive's modifications for the default law
    on `scenario`: the recommended variant, overridden by the fields the scenario's
    [controllers.adaptive] table sets itself. DefaultLawFieldError names a field set to a
    value the default law cannot take. A table that sets every field is a dump
    (model_dump): only its fields that differ from the schema's defaults count as set."""
    from apfc.scenario import ADAPTIVE_MODIFICATIONS

    table = scenario.controllers.adaptive
    where = "controllers.adaptive"
    given = set(table.model_fields_set)
    fields = type(table).model_fields
    if given >= set(fields):
        # Every field set: a dump (Scenario.model_dump() validated again), not a table a
        # user wrote. Its schema defaults are not choices; the fields that differ are.
        given = {name for name in given if getattr(table, name) != fields[name].default}
    for name, value in DEFINING.items():
        if name in given and getattr(table, name) not in (value, *ALSO_DEFINING.get(name, ())):
            raise DefaultLawFieldError(
                f"{where}.{name} = {json.dumps(getattr(table, name))} is not the default law's "
                f"(it needs {json.dumps(value)}): remove the field, or run the controller "
                "adaptive_paper")
    for name, allowed in PAPER_ONLY.items():
        if name in given and getattr(table, name) != allowed:
            raise DefaultLawFieldError(
                f"{where}.{name} is a field of the paper's law; the default law (desired "
                "regressor) has no use for it: remove the field, or run the controller "
                "adaptive_paper")
    derived = modifications(scenario, DEFAULT, robot=robot)
    if "composite_gain" in given and table.composite_gain == "least_squares":
        # the covariance form of the same gain: its forgetting is already P's (9.5b)
        derived.pop("composite_forgetting_scaled", None)
    own = {name: getattr(table, name) for name in ADAPTIVE_MODIFICATIONS}
    return {name: (own[name] if name in given or name not in derived else derived[name])
            for name in ADAPTIVE_MODIFICATIONS}


def scenario_document(scenario) -> dict:
    """The scenario's tables as a dict to change and validate again (Scenario.from_dict),
    with [controllers.adaptive] holding only the fields the table set: a plain
    model_dump writes every field, and the default law would read the paper's values of
    its defining fields as set (DefaultLawFieldError)."""
    document = scenario.model_dump(exclude={"source"})
    document["controllers"]["adaptive"] = scenario.controllers.adaptive.model_dump(
        exclude_unset=True)
    return document


def scenario_with(scenario, name: str, sensing: str = "ideal",
                  theta_fd_face: float = THETA_FD_FACE):
    """The scenario with [controllers.adaptive] set to the variant (validated again)."""
    from apfc.scenario import Scenario

    document = scenario_document(scenario)
    overrides = modifications(scenario, name, sensing, theta_fd_face)
    document["controllers"]["adaptive"] = {
        key: value for key, value in {**document["controllers"]["adaptive"], **overrides}.items()
        if value is not None}
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def table(scenario, name: str, sensing: str = "ideal") -> str:
    """The TOML of the scenario's [controllers.adaptive] with the variant's overrides (its
    box and dead zone depend on the scenario's payload, friction bounds and sensing)."""
    spec = scenario_with(scenario, name, sensing).controllers.adaptive.model_dump()
    lines = [f"# apfc soak --show-variant {name} --sensing {sensing}: docs/method.md §9",
             "[controllers.adaptive]"]
    # JSON's numbers, booleans, strings and nested lists are TOML values as well.
    lines += [f"{key} = {json.dumps(value)}" for key, value in spec.items() if value is not None]
    return "\n".join(lines)
