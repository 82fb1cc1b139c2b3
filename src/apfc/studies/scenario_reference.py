"""docs/scenario.md, the reference of the scenario file, generated from the pydantic models
of apfc.scenario, so that it cannot drift from what the parser accepts (a test regenerates
it): every table and field with its type, unit, default and meaning.

The type and the default come from the models. The meaning is a field's
`Field(description=...)`, else the line in MEANINGS below (for fields scenario.py leaves
uncommented, or whose comment gives only a unit), else the comment beside or above it in
scenario.py. The unit is UNITS'
entry; a numeric field without one fails tests/test_scenario_doc.py.

    python -m apfc.studies.scenario_reference [--out docs/scenario.md]
"""

from __future__ import annotations

import argparse
import inspect
import io
import textwrap
import tokenize
import types
import typing
from dataclasses import dataclass
from pathlib import Path

import annotated_types
from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from apfc import scenario as schema

COMMAND = "python -m apfc.studies.scenario_reference"
DOC = Path(__file__).resolve().parents[3] / "docs" / "scenario.md"

# The tables in file order: (TOML header, model, what the table is for).
TABLES = [
    ("(top level)", schema.Scenario, "The scenario's name and the plant; the tables below."),
    ("[robot]", schema.RobotSpec, "The arm: a built-in robot or a URDF file, and its payload frame."),
    ("[payload]", schema.PayloadSpec, "The true payload, unknown to the controllers "
                                      "(docs/method.md §1: a point mass with isotropic inertia)."),
    ("[timing]", schema.TimingSpec, "The run's duration, the controllers' period and the plant's step."),
    ('[reference] kind = "back_and_forth"', schema.BackAndForthSpec,
     "The paper's reference: every joint moves out by `amplitude` and back."),
    ('[reference] kind = "csv"', schema.CsvReferenceSpec,
     "A reference read from a CSV file (columns t, then q, v, a per joint)."),
    ('[reference] kind = "log"', schema.LogReferenceSpec,
     "A recorded motion replayed as the reference (a CSV or ROS 2 bag log; docs/identification.md)."),
    ("[[friction]]", schema.FrictionSpec, "The true LuGre friction of one joint (docs/method.md §2); "
                                          "give every joint, or no table for a frictionless plant."),
    ("[controllers]", schema.ControllersSpec, "Gains shared by the model-based and adaptive "
                                              "controllers (docs/method.md §7)."),
    ("[controllers.pid]", schema.PidSpec, "The PID baseline."),
    ("[controllers.friction_feedforward]", schema.FrictionFeedforwardSpec,
     "The fixed friction model of the friction-feedforward baseline (docs/method.md §7.1). "
     "Without the table: the scenario's own friction."),
    ("[controllers.adaptive]", schema.AdaptiveSpec, "The adaptive law (docs/method.md §5-§6) "
                                                    "and its modifications (§9)."),
    ("[sensing]", schema.SensingSpec, "What the controllers see (docs/method.md §9). Without the "
                                      "table: the exact state."),
    ("[actuation]", schema.ActuationSpec, "The drives' limits. Without the table: any torque is applied."),
    ("[[payload_events]]", schema.PayloadEventSpec, "A change of the true payload during the run; "
                                                    "the controllers are not told."),
    ("[friction_thermal]", schema.FrictionThermalSpec,
     "Each joint's temperature and the LuGre parameters' dependence on it (docs/method.md "
     "§12.1-§12.2); per-joint fields take one value or one per joint. The table alone is the "
     "published warm-up. Without it: no thermal model."),
    ("[[friction_events]]", schema.FrictionEventSpec,
     "A step of one joint's true friction parameters by factors (docs/method.md §12.3); the "
     "controllers are not told."),
    ("[friction_wear]", schema.FrictionWearSpec,
     "A linear drift per hour of each joint's true friction parameters (docs/method.md §12.3)."),
]
# Fields a user does not write: set by the reader.
INTERNAL = {("Scenario", "source")}
# Sub-tables of a model, documented as tables of their own.
SUBTABLES = {("Scenario", name) for name in ("robot", "payload", "timing", "reference",
                                             "friction", "controllers", "sensing",
                                             "actuation", "payload_events",
                                             "friction_thermal", "friction_events",
                                             "friction_wear")} | {
    ("ControllersSpec", "pid"), ("ControllersSpec", "adaptive"),
    ("ControllersSpec", "friction_feedforward")}

# Meanings of the fields scenario.py leaves without a comment (or with a unit alone).
MEANINGS = {
    "FrictionFeedforwardSpec.model": "\"true\" (the scenario's [[friction]] tables) or the path "
                                     "of apfc identify's identified.toml or --json output, "
                                     "relative to the scenario file",
    "RobotSpec.payload_frame": "the frame that carries the payload (default: the built-in "
                               "robot's; required with urdf)",
    "RobotSpec.payload_offset": "the payload's centre of mass in the payload frame",
    "AdaptiveSpec.I_bounds": "projection box [min, max] of I^",
    "AdaptiveSpec.theta_FS_bounds": "projection box [min, max] of theta^_FS; each side one "
                                    "value, one per joint or nv x 8",
    "AdaptiveSpec.theta_FD_bounds": "projection box [min, max] of theta^_FD; each side one "
                                    "value, one per joint or nv x 2",
    "AdaptiveSpec.m_bounds": "projection box [min, max] of m^",
    "AdaptiveSpec.composite_forgetting": "the least-squares gain's forgetting rate "
                                         "(composite_gain = \"least_squares\" or "
                                         "\"information\")",
    "AdaptiveSpec.composite_forgetting_scaled": "composite_gain = \"information\": forget at "
                                                "composite_forgetting times max_j Omega_jj "
                                                "P0_jj, the covariance form's rate on the most "
                                                "informed coordinate",
    "SensingSpec.seed": "seed of the position noise (the same seed, the same noise)",
    "SensingSpec.encoder_resolution": "the encoder's quantum; 0: not quantized",
    "ActuationSpec.torque_limit": "the largest torque each drive applies (clipped beyond)",
    "ActuationSpec.torque_rate_limit": "the largest rate of change of each drive's torque",
    "Scenario.name": "the scenario's name, in outputs and file names",
    "Scenario.description": "one line about the experiment",
    "PayloadSpec.mass": "the payload's mass m",
    "PayloadSpec.inertia": "the payload's isotropic inertia I about its centre of mass",
    "PayloadSpec.rated_mass": "the mass the controllers are designed for (the default law's box "
                              "[0, 2x], the gains check, the status rule); none: `mass`. A sweep "
                              "axis on `payload.mass` keeps the base's",
    "PayloadSpec.rated_inertia": "the inertia the controllers are designed for, as `rated_mass`; "
                                 "none: `inertia`",
    "TimingSpec.duration": "length of the run",
    "TimingSpec.control_period": "the controllers' sampling period (zero-order hold); a whole "
                                 "multiple of plant_step",
    "TimingSpec.plant_step": "the plant's integration step",
    "BackAndForthSpec.kind": "selects this kind of reference",
    "LogReferenceSpec.kind": "selects this kind of reference",
    "BackAndForthSpec.start": "each joint's start position, one per joint",
    "BackAndForthSpec.amplitude": "each joint's excursion from start, one per joint",
    "BackAndForthSpec.accel_fraction": "share of each half cycle spent accelerating (and as "
                                       "much decelerating)",
    "CsvReferenceSpec.kind": "selects this kind of reference",
    "FrictionSpec.joint": "the joint's name in the robot model",
    "FrictionSpec.sigma0": "bristle stiffness sigma_0 (docs/method.md (2))",
    "FrictionSpec.sigma1": "bristle damping sigma_1",
    "FrictionSpec.Fc": "Coulomb level F_C: one value, or [positive, negative] direction",
    "FrictionSpec.Fs": "static (break-away) level F_S: one value or [positive, negative]",
    "FrictionSpec.vs": "Stribeck velocity v_s: one value or [positive, negative]",
    "FrictionSpec.Fv": "viscous coefficient F_V: one value or [positive, negative]",
    "ControllersSpec.Lambda": "Lambda of the sliding variable S = e' + Lambda e, one value or "
                              "one per joint",
    "ControllersSpec.K_S": "feedback gain on S, one value or one per joint",
    "PidSpec.Kp": "proportional gain, one value or one per joint",
    "PidSpec.Ki": "integral gain, one value or one per joint",
    "PidSpec.Kd": "derivative gain, one value or one per joint",
    "PidSpec.integral_limit": "bound on the integral of the error (anti-windup), one value or "
                              "one per joint",
    "AdaptiveSpec.Phi": "the robust term's gain Phi (docs/method.md §6)",
    "AdaptiveSpec.D_FM": "bound on the friction's unmodelled part D_FM",
    "AdaptiveSpec.gamma_m": "adaptation gain of the payload mass m^",
    "AdaptiveSpec.gamma_I": "adaptation gain of the payload inertia I^",
    "AdaptiveSpec.Gamma_FS": "adaptation gain of the static friction parameters theta_FS: one "
                             "value, one per joint or nv x 8",
    "AdaptiveSpec.Gamma_FD": "adaptation gain of the dynamic friction parameters theta_FD: one "
                             "value, one per joint or nv x 2",
    "AdaptiveSpec.v_sw": "the controller's guess of the switching velocity of the two-line "
                         "model: one value, one per joint, or [+, -] rows",
    "AdaptiveSpec.friction_velocity": "the velocity the friction regressor uses: the measured "
                                      "q' or the desired qd'",
    "AdaptiveSpec.sigma_m": "leakage rate of m^",
    "AdaptiveSpec.sigma_I": "leakage rate of I^",
    "AdaptiveSpec.sigma_FS": "leakage rate of theta^_FS",
    "AdaptiveSpec.sigma_FD": "leakage rate of theta^_FD",
    "AdaptiveSpec.I_nominal": "the leakage's target for I^",
    "PayloadEventSpec.t": "when the payload changes",
    "PayloadEventSpec.mass": "the new payload mass",
    "PayloadEventSpec.inertia": "the new payload inertia",
    "FrictionEventSpec.t": "when the parameters step (the first plant substep end at or after t)",
    "FrictionEventSpec.joint": "the joint's name in the robot model",
    "FrictionEventSpec.Fc": "factor on F_C (both directions), > 0",
    "FrictionEventSpec.Fs": "factor on F_S (both directions), > 0",
    "FrictionEventSpec.Fv": "factor on F_V (both directions), > 0",
    "FrictionEventSpec.vs": "factor on v_s (both directions), > 0",
    "FrictionWearSpec.Fc": "relative drift of F_C per hour, one value or one per joint",
    "FrictionWearSpec.Fs": "relative drift of F_S per hour, one value or one per joint",
    "FrictionWearSpec.Fv": "relative drift of F_V per hour, one value or one per joint",
    "FrictionWearSpec.vs": "relative drift of v_s per hour, one value or one per joint",
    "FrictionThermalSpec.time_constant": "the joint's thermal time constant tau_th = R_th C_th",
    "FrictionThermalSpec.resistance": "thermal resistance R_th to ambient; absent: warm_rise "
                                      "over the reference's mean friction power (§12.2)",
    "FrictionThermalSpec.warm_rise": "the steady temperature rise the calibrated R_th aims at",
    "FrictionThermalSpec.ambient": "ambient temperature T_amb",
    "FrictionThermalSpec.initial": "temperature at the start; absent: ambient (a cold start)",
    "FrictionThermalSpec.reference": "temperature T_ref at which [[friction]] holds; absent: "
                                     "initial",
    "FrictionThermalSpec.copper_loss": "k_cu: heat k_cu tau^2 of the applied motor torque",
    "FrictionThermalSpec.effect_scale": "multiplies every beta, 0 to 2 (0: no temperature "
                                        "effect, 1: the published one); a sweep axis",
    "FrictionThermalSpec.beta_Fc": "beta of F_C: p(T) = p_ref exp(-beta (T - T_ref)) "
                                   "(default: -20 % at a 20 K rise)",
    "FrictionThermalSpec.beta_Fs": "beta of F_S (as beta_Fc)",
    "FrictionThermalSpec.beta_Fv": "beta of F_V (default: Fv halves at a 20 K rise)",
    "FrictionThermalSpec.beta_vs": "beta of v_s (default 0: no published number)",
}

# "1": dimensionless. Per-joint quantities in the joint's unit: revolute / prismatic.
UNITS = {
    "RobotSpec.payload_offset": "m",
    "RobotSpec.lock": "rad or m",
    "RobotSpec.armature": "kg m^2 or kg",
    "PayloadSpec.mass": "kg",
    "PayloadSpec.inertia": "kg m^2",
    "PayloadSpec.rated_mass": "kg",
    "PayloadSpec.rated_inertia": "kg m^2",
    "TimingSpec.duration": "s",
    "TimingSpec.control_period": "s",
    "TimingSpec.plant_step": "s",
    "TimingSpec.plant_tolerance": "rad or m (the substep's error estimate on q)",
    "LogReferenceSpec.cutoff": "Hz",
    "AdaptiveSpec.composite_gate_memory": "T_f (the filter's time constants)",
    "BackAndForthSpec.start": "rad or m",
    "BackAndForthSpec.amplitude": "rad or m",
    "BackAndForthSpec.accel_fraction": "1",
    "BackAndForthSpec.period": "s",
    "FrictionSpec.sigma0": "N m/rad or N/m",
    "FrictionSpec.sigma1": "N m s/rad or N s/m",
    "FrictionSpec.Fc": "N m or N",
    "FrictionSpec.Fs": "N m or N",
    "FrictionSpec.vs": "rad/s or m/s",
    "FrictionSpec.Fv": "N m s/rad or N s/m",
    "FrictionSpec.v_max": "rad/s or m/s",
    "ControllersSpec.Lambda": "1/s",
    "ControllersSpec.K_S": "N m s/rad or N s/m",
    "PidSpec.Kp": "N m/rad or N/m",
    "PidSpec.Ki": "N m/(rad s) or N/(m s)",
    "PidSpec.Kd": "N m s/rad or N s/m",
    "PidSpec.integral_limit": "rad s or m s",
    "AdaptiveSpec.Phi": "N m or N",
    "AdaptiveSpec.D_FM": "N m or N",
    "AdaptiveSpec.gamma_m": "per the law (docs/method.md §5)",
    "AdaptiveSpec.gamma_I": "per the law (docs/method.md §5)",
    "AdaptiveSpec.Gamma_FS": "per the law (docs/method.md §5)",
    "AdaptiveSpec.Gamma_FD": "per the law (docs/method.md §5)",
    "AdaptiveSpec.v_sw": "rad/s or m/s",
    "AdaptiveSpec.desired_feedback": "per the law (docs/method.md §9)",
    "AdaptiveSpec.dead_zone": "rad/s or m/s (on S)",
    "AdaptiveSpec.m_bounds": "kg",
    "AdaptiveSpec.I_bounds": "kg m^2",
    "AdaptiveSpec.theta_FS_bounds": "as theta_FS (docs/method.md (9))",
    "AdaptiveSpec.theta_FD_bounds": "as theta_FD (docs/method.md (10))",
    "AdaptiveSpec.sigma_m": "1/s",
    "AdaptiveSpec.sigma_I": "1/s",
    "AdaptiveSpec.sigma_FS": "1/s",
    "AdaptiveSpec.sigma_FD": "1/s",
    "AdaptiveSpec.m_nominal": "kg",
    "AdaptiveSpec.I_nominal": "kg m^2",
    "AdaptiveSpec.composite_time_constant": "s",
    "AdaptiveSpec.composite_weight": "1",
    "AdaptiveSpec.composite_min_speed": "rad/s or m/s",
    "AdaptiveSpec.composite_forgetting": "1/s",
    "AdaptiveSpec.composite_friction_forgetting": "1/s",
    "SensingSpec.encoder_resolution": "rad or m per count",
    "SensingSpec.position_noise": "rad or m",
    "SensingSpec.seed": "1",
    "SensingSpec.velocity_filter": "Hz",
    "SensingSpec.delay": "control periods",
    "ActuationSpec.torque_limit": "N m or N",
    "ActuationSpec.torque_rate_limit": "N m/s or N/s",
    "PayloadEventSpec.t": "s",
    "PayloadEventSpec.mass": "kg",
    "PayloadEventSpec.inertia": "kg m^2",
    "PayloadEventSpec.offset": "m",
    "FrictionThermalSpec.time_constant": "s",
    "FrictionThermalSpec.resistance": "K/W",
    "FrictionThermalSpec.warm_rise": "K",
    "FrictionThermalSpec.ambient": "°C",
    "FrictionThermalSpec.initial": "°C",
    "FrictionThermalSpec.reference": "°C",
    "FrictionThermalSpec.copper_loss": "W/(N m)^2 or W/N^2",
    "FrictionThermalSpec.effect_scale": "1",
    "FrictionThermalSpec.beta_Fc": "1/K",
    "FrictionThermalSpec.beta_Fs": "1/K",
    "FrictionThermalSpec.beta_Fv": "1/K",
    "FrictionThermalSpec.beta_vs": "1/K",
    "FrictionEventSpec.t": "s",
    "FrictionEventSpec.Fc": "1",
    "FrictionEventSpec.Fs": "1",
    "FrictionEventSpec.Fv": "1",
    "FrictionEventSpec.vs": "1",
    "FrictionWearSpec.Fc": "1/h",
    "FrictionWearSpec.Fs": "1/h",
    "FrictionWearSpec.Fv": "1/h",
    "FrictionWearSpec.vs": "1/h",
}


@dataclass(frozen=True)
class FieldRow:
    name: str
    type: str
    unit: str
    default: str
    meaning: str
    key: str  # "Model.field"


# -- types ------------------------------------------------------------------------------
_BOUNDS = ((annotated_types.Gt, "> {}"), (annotated_types.Ge, ">= {}"),
           (annotated_types.Lt, "< {}"), (annotated_types.Le, "<= {}"))


def type_text(annotation) -> str:
    """A short reading of a field's annotation: 'float > 0 or list of float > 0'."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        base, *metadata = typing.get_args(annotation)
        return _constrained(type_text(base), metadata)
    if origin in (typing.Union, types.UnionType):
        parts = [type_text(a) for a in typing.get_args(annotation) if a is not type(None)]
        return " or ".join(dict.fromkeys(parts))
    if origin is typing.Literal:
        return " \\| ".join(f'"{v}"' if isinstance(v, str) else str(v)
                            for v in typing.get_args(annotation))
    if origin is list:
        (item,) = typing.get_args(annotation)
        inner = type_text(item)
        return f"list of ({inner})" if " or " in inner else f"list of {inner}"
    if origin is dict:
        key, value = typing.get_args(annotation)
        return f"table {{{type_text(key)} = {type_text(value)}}}"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return "table"
    return getattr(annotation, "__name__", str(annotation))


def _constrained(base: str, metadata) -> str:
    notes, length = [], [None, None]
    constraints = []
    for item in metadata:
        constraints += item.metadata if isinstance(item, FieldInfo) else [item]
    for item in constraints:
        for kind, form in _BOUNDS:
            if isinstance(item, kind):
                notes.append(form.format(getattr(item, kind.__name__.lower())))
        if isinstance(item, annotated_types.MinLen):
            length[0] = item.min_length
        if isinstance(item, annotated_types.MaxLen):
            length[1] = item.max_length
    if length[0] is not None and length[0] == length[1] and base.startswith("list of "):
        base = f"list of {length[0]} " + base.removeprefix("list of ")
    finite = any(getattr(item, "allow_inf_nan", None) is False for item in constraints)
    text = " ".join([base, ", ".join(notes)]) if notes else base
    return f"finite {text}" if finite and base == "float" else text


# -- meanings ---------------------------------------------------------------------------
def source_comments(model: type[BaseModel]) -> dict[str, str]:
    """Each field's comment in the class body: the one on its line, else the comment
    lines right above it (joined)."""
    source = textwrap.dedent(inspect.getsource(model))
    lines = source.splitlines()
    inline = {}  # line number -> the comment after code on that line
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type == tokenize.COMMENT and not lines[token.start[0] - 1].lstrip().startswith("#"):
            inline[token.start[0]] = token.string.lstrip("#").strip()
    comments: dict[str, str] = {}
    above: list[str] = []
    for number, line in enumerate(lines, start=1):
        body = line[4:] if line.startswith("    ") and not line.startswith("     ") else None
        if body is not None and body.startswith("#"):
            above.append(body.lstrip("#").strip())
            continue
        field = body.split(":", 1)[0] if body and ":" in body else None
        if field in model.model_fields:
            text = inline.get(number) or " ".join(above)
            if text:
                comments[field] = text
        above = []
    return comments


def _default_text(info: FieldInfo) -> str:
    if info.default is PydanticUndefined and info.default_factory is None:
        return "required"
    value = info.default if info.default_factory is None else info.default_factory()
    if value is None:
        return "absent"
    if isinstance(value, BaseModel):
        return "the table's defaults"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"' if value else '""'
    if isinstance(value, float) and value == float("inf"):
        return "inf (none)"
    if value == [] or value == {}:
        return "[] (none)"
    return f"{value}"


def rows(model: type[BaseModel]) -> list[FieldRow]:
    comments = source_comments(model)
    out = []
    for name, info in model.model_fields.items():
        if (model.__name__, name) in INTERNAL or (model.__name__, name) in SUBTABLES:
            continue
        key = f"{model.__name__}.{name}"
        meaning = info.description or MEANINGS.get(key) or comments.get(name, "")
        out.append(FieldRow(name, type_text(info.annotation if not info.metadata else
                                            typing.Annotated[(info.annotation, *info.metadata)]),
                            UNITS.get(key, ""), _default_text(info), meaning, key))
    return out


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\\\\|", "\\|")


def render() -> str:
    parts = ["# The scenario file", "",
             f"Generated by `{COMMAND}` from the pydantic models of `src/apfc/scenario/__init__.py`; "
             "edit the models (or the generator, `src/apfc/studies/scenario_reference.py`), "
             "not this page. `tests/test_scenario_doc.py` regenerates it.", "",
             "A scenario is a TOML file (`src/apfc/scenario/shipped/paper_scara.toml` is a commented "
             "example; `apfc init` writes one for any arm). Units are SI; a joint quantity is "
             "in rad (N m) on a revolute joint and in m (N) on a prismatic one. A per-joint "
             "field takes one value for every joint or a list with one per joint. `required` "
             "fields have no default; `absent` means the feature is off.", ""]
    for header, model, purpose in TABLES:
        parts += [f"## `{header}`", "", purpose, "",
                  "| field | type | unit | default | meaning |",
                  "|---|---|---|---|---|"]
        for row in rows(model):
            parts.append(f"| `{row.name}` | {_cell(row.type)} | {row.unit} | "
                         f"{_cell(row.default)} | {_cell(row.meaning)} |")
        parts.append("")
    return "\n".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DOC)
    args = parser.parse_args(argv)
    args.out.write_text(render())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
