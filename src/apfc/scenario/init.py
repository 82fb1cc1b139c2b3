"""`apfc init`: a commented scenario for any URDF arm, that runs as it is.

From the robot's URDF it takes the joint names, limits and effort limits; it writes a
back-and-forth reference inside the limits (with a margin) and away from singular
postures, friction and payload placeholders from class values scaled by the effort
limits, a rotor-inertia placeholder where the URDF has none, and gains from
apfc.gains.suggest. Every choice is explained in the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio

from apfc import gains as gain_rules
from apfc import trajectory
from apfc.errors import RobotError, ScenarioError

DURATION = 2.2  # s: the paper's T
# The plant step of an arm apfc has not measured: rosenbrock2 over the control period, split
# where its error estimate (docs/method.md §2.1, (2.1e)) asks. On the xarm7 and ur10 of
# example-robot-data, e(t) within 0.07 % and tau(t) within 0.03 % of a converged run, at 0.7
# of the old 10 Euler substeps' cost (`apfc convergence ARM.toml --tolerance 1e-3`;
# docs/performance.md).
PLANT_TOLERANCE = 1e-3
LIMIT_MARGIN = 0.1  # of each joint's range, kept free at both ends
MIN_MARGIN = {"revolute": 0.1, "prismatic": 0.005}  # rad / m
MIN_MOTION = {"revolute": 0.05, "prismatic": 0.005}  # the smallest useful amplitude
MAX_AMPLITUDE = {"revolute": 0.8, "prismatic": 0.1}
SPEED_FRACTION = 0.5  # peak reference speed <= this x the joint's velocity limit
UNBOUNDED_RANGE = 4 * math.pi + 0.1  # wider than this: treated as unbounded
CANDIDATES = 400  # postures tried for the reference (seeded: the file is reproducible)
PAYLOAD_SHARE = 0.2  # payload placeholder: 20 % of the links' mass and inertia
COULOMB_SHARE = 0.015  # Fc = 1.5 % of the effort limit (class value)
# Rotor inertia placeholder, kg m^2 per N m of effort limit (kg per N on a prismatic joint):
# reflected inertia J_m N^2 over the effort limit tau_m N is N J_m / tau_m; a rotor of about
# 1e-5 kg m^2 per N m of motor torque behind a gear of about 100:1 gives 1e-3 s^2 (the
# Panda's 87 N m joints: 0.087 kg m^2, near apfc.robot.builtin.ARMATURE's class value 0.1). A model
# without rotor inertia is no physical arm: its wrists are so light that the safe K_S at
# 1 kHz cannot break their static friction (docs/own-robot.md).
ARMATURE_PER_EFFORT = 1e-3


@dataclass
class _Joint:
    name: str
    kind: str  # revolute or prismatic
    lower: float
    upper: float
    effort: float
    velocity: float


def _joints(robot) -> list[_Joint]:
    model = robot.pinocchio_model()
    joints = []
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        kind = "prismatic" if "P" in joint.shortname().replace("JointModel", "") else "revolute"
        i = joint.idx_v
        joints.append(_Joint(model.names[joint_id], kind, float(model.lowerPositionLimit[i]),
                             float(model.upperPositionLimit[i]), float(model.effortLimit[i]),
                             float(model.velocityLimit[i])))
    return joints


def _usable_range(joint: _Joint) -> tuple[float, float, str]:
    lower, upper = joint.lower, joint.upper
    note = ""
    if not (math.isfinite(lower) and math.isfinite(upper)) or upper - lower > UNBOUNDED_RANGE:
        lower, upper = -math.pi, math.pi
        note = " (unbounded: -pi..pi used)"
    margin = max(LIMIT_MARGIN * (upper - lower), MIN_MARGIN[joint.kind])
    lo, hi = lower + margin, upper - margin
    if hi - lo < MIN_MOTION[joint.kind]:
        unit = "m" if joint.kind == "prismatic" else "rad"
        raise RobotError(
            f"joint {joint.name}'s limits [{joint.lower:g}, {joint.upper:g}] {unit} are too "
            f"tight for any motion: after a margin of {margin:.3g} {unit} at each end, less "
            f"than {MIN_MOTION[joint.kind]:g} {unit} is left; lock it (--lock {joint.name})")
    return lo, hi, note


def _smallest_singular_value(model, data, frame_id, path) -> float:
    worst = math.inf
    for q in path:
        J = pinocchio.computeFrameJacobian(model, data, q, frame_id,
                                           pinocchio.LOCAL_WORLD_ALIGNED)
        worst = min(worst, float(np.linalg.svd(J, compute_uv=False)[-1]))
    return worst


def choose_reference(robot, joints, seed: int = 0):
    """(start, amplitude, smallest singular value, notes): every joint moves by
    `amplitude` inside its usable range; the start maximises the smallest singular value
    of the payload frame's Jacobian along the path (15 points)."""
    ranges = [_usable_range(j) for j in joints]
    amplitude = np.array([min(MAX_AMPLITUDE[j.kind], hi - lo)
                          for j, (lo, hi, _) in zip(joints, ranges)])
    # Peak speed of the back-and-forth over DURATION, scaled down to the velocity limits.
    unit = trajectory.back_and_forth(np.zeros(len(joints)), np.ones(len(joints)),
                                     duration=DURATION, dt=1e-3)
    unit_peak = float(trajectory.peak_speed(unit).max())
    for i, j in enumerate(joints):
        if j.velocity > 0 and math.isfinite(j.velocity):
            amplitude[i] = min(amplitude[i], SPEED_FRACTION * j.velocity / unit_peak)
        if amplitude[i] < MIN_MOTION[j.kind]:
            raise RobotError(f"joint {j.name}'s velocity limit {j.velocity:g} is too low for "
                             f"any motion over {DURATION:g} s")
    model = robot.pinocchio_model()
    data = model.createData()
    frame_id = model.getFrameId(robot.payload_frame)
    rng = np.random.default_rng(seed)
    lows = np.array([max(lo, -math.pi) if j.kind == "revolute" else lo
                     for j, (lo, _, _) in zip(joints, ranges)])
    highs = np.array([min(hi, math.pi) if j.kind == "revolute" else hi
                      for j, (_, hi, _) in zip(joints, ranges)]) - amplitude
    highs = np.maximum(highs, lows)
    middle = np.clip(np.array([(lo + hi) / 2 for lo, hi, _ in ranges]) - amplitude / 2, lows, highs)
    candidates = [middle] + [rng.uniform(lows, highs) for _ in range(CANDIDATES)]
    steps = np.linspace(0.0, 1.0, 15)[:, None]
    best, best_sigma = middle, -1.0
    for start in candidates:
        sigma = _smallest_singular_value(model, data, frame_id, start + steps * amplitude)
        if sigma > best_sigma:
            best, best_sigma = start, sigma
    return best, amplitude, best_sigma, [note for _, _, note in ranges]


def _links_mass_inertia(robot) -> tuple[float, float]:
    model = robot.pinocchio_model()
    mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    inertia = sum(np.trace(model.inertias[i].inertia) / 3 for i in range(1, model.njoints))
    return float(mass), float(inertia)


def _fmt(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    value = float(value)
    if value == 0:
        return "0.0"
    text = f"{value:.4g}"
    return text if any(c in text for c in ".en") else text + ".0"


def _round_up(x: float, step: float = 0.1) -> float:
    return math.ceil(x / step - 1e-9) * step


@dataclass(frozen=True)
class FrictionPlaceholder:
    """One joint's PLACEHOLDER LuGre friction (class values scaled by its effort limit)."""

    joint: str
    effort: float       # N m or N: the URDF's effort limit, or its stand-in
    effort_note: str    # where `effort` comes from
    sigma0: float       # max Fs / 2e-4: break-away at 0.2 mrad
    sigma1: float       # 2 sqrt(sigma0 J): critically damped presliding
    Fc: tuple[float, float]  # (+, -): COULOMB_SHARE x effort, the negative side 10 % higher
    Fs: tuple[float, float]  # 1.5 Fc
    vs: tuple[float, float]
    Fv: tuple[float, float]  # 0.2 Fc per unit speed
    v_max: float        # the reference's peak speed, rounded up to 0.1


@dataclass(frozen=True)
class Placeholders:
    """Everything `apfc init` decides for a robot, before any text is written (build()
    renders it): the reference, the payload, the rotor inertia, the friction and the gains."""

    robot: object             # the apfc.Robot, with the armature the scenario gives it
    source: dict              # the [robot] table's keys (armature added when a placeholder)
    control_period: float
    plant_step: float
    joints: list[_Joint]
    start: np.ndarray         # the reference (rad or m per joint)
    amplitude: np.ndarray
    smallest_singular_value: float  # of the payload frame's Jacobian along the path
    range_notes: list[str]
    peak_speed: np.ndarray
    links_mass: float
    links_inertia: float
    mass: float               # PLACEHOLDER payload: PAYLOAD_SHARE x the links', or identified
    inertia: float
    armature_kind: str        # "given", "built-in" or "placeholder"
    friction: tuple[FrictionPlaceholder, ...]
    gains: gain_rules.SuggestedGains
    known: object = None      # apfc.identify.prior's overrides (apfc init --friction), or None
    v_sw: object = 0.05       # the adaptive law's switching velocities: the guess or identified


def placeholders(robot, source: dict, control_period: float = 1e-3,
                 identified: dict | None = None) -> Placeholders:
    """The values of the scenario `apfc init` writes for `robot` (see the module's
    docstring for the rules). source: the [robot] table's keys (name or urdf,
    payload_frame, frame_type, lock[, armature]) that load it again. identified: the tables
    of an `apfc identify` output (apfc.identify.prior), used in place of the placeholders."""
    dt = float(control_period)
    if not (math.isfinite(dt) and dt > 0):
        raise ScenarioError(f"--control-period must be > 0, got {control_period}")
    known = None
    if identified is not None:
        from apfc.identify import prior

        known = prior.overrides(identified, robot.joint_names)
        if known.offset is not None:  # the gains are sized with the payload where it sits
            robot = robot.with_payload_offset(known.offset)
    joints = _joints(robot)
    start, amplitude, sigma, range_notes = choose_reference(robot, joints)
    reference = trajectory.back_and_forth(start, amplitude, duration=DURATION, dt=dt)
    peak = trajectory.peak_speed(reference)
    links_mass, links_inertia = _links_mass_inertia(robot)
    mass, inertia = PAYLOAD_SHARE * links_mass, PAYLOAD_SHARE * links_inertia
    efforts, effort_notes = _efforts(robot, joints, reference)
    # Rotor inertia: given (source's armature, 0 allowed), the built-in robot's, or else
    # the placeholder ARMATURE_PER_EFFORT x effort limit, in the plant and the model alike.
    armature_kind = ("given" if source.get("armature") is not None else
                     "built-in" if any(robot.armature) else "placeholder")
    if armature_kind == "placeholder":
        placeholder = [float(f"{a:.3g}") for a in ARMATURE_PER_EFFORT * efforts]
        robot = robot.with_armature(placeholder)
        source = {**source, "armature": placeholder}
    bounds = gain_rules.inertia_bounds(robot, reference.q[::50], (2 * mass, 2 * inertia))
    Fc_pos = COULOMB_SHARE * efforts
    Fc_neg = 1.1 * Fc_pos
    Fs_pos, Fs_neg = 1.5 * Fc_pos, 1.5 * Fc_neg
    sigma0 = Fs_neg / 2e-4
    sigma1 = 2 * np.sqrt(sigma0 * bounds.h_mean)
    friction = tuple(
        FrictionPlaceholder(j.name, float(efforts[i]), effort_notes[i], float(sigma0[i]),
                            float(sigma1[i]), (Fc_pos[i], Fc_neg[i]), (Fs_pos[i], Fs_neg[i]),
                            (0.05, 0.05), (0.2 * Fc_pos[i], 0.2 * Fc_neg[i]),
                            _round_up(peak[i]))
        for i, j in enumerate(joints))
    D_FM = Fs_neg
    v_sw_guess = 0.05
    if known is not None:
        mass, inertia = known.payload if known.payload else (mass, inertia)
        D_FM, v_sw_guess = known.D_FM, known.v_sw
    suggested = gain_rules.suggest(robot, dt, (2 * mass, 2 * inertia), reference, D_FM,
                                   efforts, duration=DURATION,
                                   v_sw=np.mean(v_sw_guess) if known else 0.05)
    return Placeholders(robot, source, dt, dt, joints, start, amplitude, sigma,
                        range_notes, peak, links_mass, links_inertia, mass, inertia,
                        armature_kind, friction, suggested, known, v_sw_guess)


def _efforts(robot, joints, reference) -> tuple[np.ndarray, list[str]]:
    """Each joint's effort limit and where it comes from: the URDF's, or for a URDF without
    one twice the largest gravity torque along the reference (plus 1)."""
    efforts, notes = [], []
    gravity_peak = np.zeros(robot.nv)
    for q in reference.q[::50]:
        gravity_peak = np.maximum(gravity_peak, np.abs(robot.terms(q, np.zeros(robot.nv)).D_R))
    for i, j in enumerate(joints):
        if j.effort > 0 and math.isfinite(j.effort):
            efforts.append(j.effort)
            notes.append("URDF effort limit")
        else:
            efforts.append(2 * gravity_peak[i] + 1.0)
            notes.append("no effort limit in the URDF: 2 x peak gravity torque + 1")
    return np.array(efforts), notes


def build(robot, source: dict, control_period: float = 1e-3, name: str = "my_robot",
          identified: dict | None = None) -> str:
    """The scenario text for `robot`: placeholders() rendered as commented TOML. source:
    the [robot] table's keys (name or urdf, payload_frame, frame_type, lock) that load it
    again. identified: an `apfc identify` output's tables, used in place of placeholders."""
    return render(placeholders(robot, source, control_period, identified), name)


def render(p: Placeholders, name: str = "my_robot") -> str:
    """The commented TOML of a scenario's placeholder values."""
    return "\n".join([*_render_robot(p, name), *_render_reference(p), *_render_friction(p),
                      *_render_controllers(p)])


def _render_robot(p: Placeholders, name: str) -> list[str]:
    """The header, name, [robot] and its rotor inertia."""
    robot, source, armature_kind = p.robot, p.source, p.armature_kind
    lines = [
        *_wrapped(f"Scenario written by `apfc init` for robot {robot.name!r} ({robot.nv} joints: "
                  f"{', '.join(robot.joint_names)}). It runs as it is: `apfc simulate "
                  "THIS_FILE`, `apfc check-gains THIS_FILE`. PLACEHOLDER marks values that are "
                  "class values, not your robot's: replace them with identified ones. Units: "
                  "SI, rad and N m."),
        "",
        f"name = {_fmt(name)}",
        f'description = "{robot.name}: generated by apfc init; friction and payload are placeholders"',
        "",
        "[robot]",
    ]
    for key, value in source.items():
        if value is None or (key == "lock" and not value) or key in ("armature", "urdf_found"):
            continue
        if key == "urdf" and source.get("urdf_found"):
            lines.append(f"# the URDF: {source['urdf_found']}")
        lines.append(f"{key} = {_fmt(value)}")
    if armature_kind == "placeholder":
        lines += _wrapped(
            "PLACEHOLDER rotor inertia reflected to each joint (kg m^2, kg on a prismatic "
            f"joint): {ARMATURE_PER_EFFORT:g} s^2 x the effort limit (a rotor of about 1e-5 "
            "kg m^2 per N m of motor torque behind a ~100:1 gear), since the URDF has none "
            "and an arm without rotor inertia is not a physical one: its light wrists would "
            "get a K_S too small to break their static friction at this control period. In "
            "the plant and in the controllers' model; the gains were computed with it. "
            "Replace it with your actuators' J_m N^2 (apfc init --armature), or give "
            "--armature 0 for the bare URDF.")
        lines.append(f"armature = {_fmt(source['armature'])}")
    elif armature_kind == "given" and not np.any(source["armature"]):
        lines += _wrapped("No rotor inertia (apfc init --armature 0): light wrists get a "
                          "small K_S, which may not break their static friction.")
        lines.append(f"armature = {_fmt(source['armature'])}")
    elif armature_kind == "given":
        lines += _wrapped("PLACEHOLDER rotor inertia reflected to each joint (kg m^2, kg on a "
                          "prismatic joint), given to apfc init: in the plant and in the "
                          "controllers' model; the gains were computed with it.")
        lines.append(f"armature = {_fmt(source['armature'])}")
    else:
        lines.append(f"# armature: the built-in robot's rotor inertias "
                     f"{_fmt(np.round(robot.armature, 6))} (apfc.robot.builtin.ARMATURE)")
    return lines


def _render_reference(p: Placeholders) -> list[str]:
    """payload_offset, [payload], [timing] and [reference], with why."""
    robot, joints, sigma = p.robot, p.joints, p.smallest_singular_value
    mass, inertia, dt, plant_step = p.mass, p.inertia, p.control_period, p.plant_step
    links_mass, links_inertia = p.links_mass, p.links_inertia
    known = p.known
    lines = [
        *(["payload_offset = [0.0, 0.0, 0.0]  # PLACEHOLDER: the payload's centre of mass in "
           "that frame, m"] if known is None or known.offset is None else _identified_offset(known)),
        "",
        *([f"# PLACEHOLDER payload, unknown to the controllers: {PAYLOAD_SHARE:.0%} of the "
           f"links' mass ({links_mass:.4g} kg)",
           f"# and of their summed mean principal inertia ({links_inertia:.4g} kg m^2). The "
           "gains below are",
           "# safe for a payload anywhere in [0, 2x] these values."]
          if known is None or not known.payload else
          ["# The identified payload (apfc identify, " + known.payload_note + "); the gains "
           "below are", "# safe for a payload anywhere in [0, 2x] these values."]),
        "[payload]",
        f"mass = {_fmt(mass)}",
        f"inertia = {_fmt(inertia)}",
        "",
        "[timing]",
        f"duration = {_fmt(DURATION)}  # the paper's T",
        f"control_period = {_fmt(dt)}  # zero-order hold; the gains are checked at this period",
        f"plant_step = {_fmt(plant_step)}  # one plant step per control period, split by the tolerance",
        'plant_method = "rosenbrock2"  # second order, L-stable (docs/method.md §2.1)',
        f"plant_tolerance = {_fmt(PLANT_TOLERANCE)}  # each step split into 2^k substeps until "
        "its error estimate meets it",
        "# (2.1e); check a run's accuracy with `apfc convergence` (docs/performance.md)",
        "",
        "# Every joint moves out by `amplitude` and back (one cycle over the duration).",
        f"# Inside the joint limits with a margin of max({LIMIT_MARGIN:.0%} of the range, "
        f"{MIN_MARGIN['revolute']} rad / {MIN_MARGIN['prismatic']} m) at each end;",
        f"# amplitude <= {MAX_AMPLITUDE['revolute']} rad / {MAX_AMPLITUDE['prismatic']} m and "
        f"peak speed <= {SPEED_FRACTION:.0%} of the velocity limit.",
        f"# The start is the best of {CANDIDATES + 1} postures (seeded) for the smallest "
        "singular value of the",
        f"# {robot.payload_frame} Jacobian along the path: {sigma:.3g} (0 would be singular). "
        "Self-collision is NOT checked.",
    ]
    for j, s, a, speed, note in zip(joints, p.start, p.amplitude, p.peak_speed, p.range_notes):
        # a velocity limit of 0 (or none) is the URDF's "unspecified": the amplitude alone sets it
        limit = (f"limit {j.velocity:.3g}" if j.velocity > 0 and math.isfinite(j.velocity)
                 else "no velocity limit in the URDF")
        lines.append(f"#   {j.name}: {s:.3f} -> {s + a:.3f} (limits {j.lower:.3g}..{j.upper:.3g}"
                     f"{note}), peak speed {speed:.3g} ({limit})")
    lines += [
        "[reference]",
        'kind = "back_and_forth"',
        f"start = {_fmt(np.round(p.start, 4))}",
        f"amplitude = {_fmt(np.round(p.amplitude, 4))}",
        "accel_fraction = 0.25",
        "",
        *(["# Joints marked IDENTIFIED carry the friction of apfc identify "
            "(sigma0, sigma1 where marked so);", "# the others:"] if known else []),
        "# PLACEHOLDER true LuGre friction (class values, not identified): Coulomb Fc = "
        f"{COULOMB_SHARE:.1%} of the",
        "# joint's effort limit, the negative direction 10 % higher, Fs = 1.5 Fc, vs = 0.05, "
        "Fv = 0.2 Fc per",
        "# unit speed; sigma0 = max Fs / 2e-4 (break-away at 0.2 mrad), sigma1 = 2 sqrt(sigma0 J) "
        "with J the",
        "# joint's mean inertia (critically damped presliding); v_max: the reference's peak",
        "# speed, rounded up.",
    ]
    return lines


def _identified_offset(known) -> list[str]:
    """The payload_offset line of an identified offset (apfc identify --fit-offset), its
    standard errors in the comment above; an axis the motion did not determine (error -1)
    keeps the identifying scenario's value and is marked so."""
    errors = ", ".join(f"+- {e:.2g}" if e >= 0 else "not identified (the identifying "
                       "scenario's value kept)" for e in known.offset_error)
    undetermined = any(e < 0 for e in known.offset_error)
    return [f"# The payload's centre of mass in that frame, m (1 SE per axis: {errors})",
            f"payload_offset = {_fmt(known.offset)}  # IDENTIFIED (apfc identify --fit-offset)"
            + ("; PLACEHOLDER on the axes not identified" if undetermined else "")]


def _render_friction(p: Placeholders) -> list[str]:
    """One [[friction]] table per joint: the identified one, or the placeholder."""
    lines = []
    for f in p.friction:
        if p.known is not None and f.joint in p.known.friction:
            lines += ["", *p.known.friction_lines(f.joint, _fmt)]
            continue
        lines += [
            "",
            "[[friction]]",
            f"joint = {_fmt(f.joint)}  # effort {f.effort:.4g}: {f.effort_note}",
            f"sigma0 = {_fmt(f.sigma0)}",
            f"sigma1 = {_fmt(f.sigma1)}",
            f"Fc = {_fmt(list(f.Fc))}",
            f"Fs = {_fmt(list(f.Fs))}",
            f"vs = {_fmt(list(f.vs))}",
            f"Fv = {_fmt(list(f.Fv))}",
            f"v_max = {_fmt([f.v_max, f.v_max])}",
        ]
    return lines


def _render_controllers(p: Placeholders) -> list[str]:
    """[controllers] and its tables, each gain with its reason."""
    known, v_sw_guess = p.known, p.v_sw
    suggested, mass, inertia = p.gains, p.mass, p.inertia
    g, n, report = suggested.controllers(), suggested.notes, suggested.report
    pid, ad = g["pid"], g["adaptive"]
    return [
        "",
        *_wrapped(
            "Gains from apfc.gains.suggest: the sampled loop at the control period (zero-order "
            f"hold) keeps a gain margin >= {gain_rules.REQUIRED_MARGIN:g} on every joint, for a "
            f"payload in [0, {2 * mass:.4g}] kg x [0, {2 * inertia:.4g}] kg m^2 and the inertias "
            "H_ii along the reference (`apfc check-gains` prints them all). The smallest: "
            + ", ".join(f"{c} {report.worst(c).margin:.3g} ({report.worst(c).joint}, "
                        f"{report.worst(c).gain})"
                        for c in ("pid", "model_based", "adaptive", "adaptive_paper"))
            + "."),
        "[controllers]",
        *_wrapped(f"Lambda: {n['Lambda']}."),
        f"Lambda = {_fmt(g['Lambda'])}",
        *_wrapped(f"K_S: {n['K_S']}."),
        f"K_S = {_fmt(g['K_S'])}",
        "",
        "[controllers.pid]",
        *_wrapped(n["pid"] + "."),
        f"Kp = {_fmt(pid['Kp'])}",
        f"Ki = {_fmt(pid['Ki'])}",
        f"Kd = {_fmt(pid['Kd'])}",
        f"integral_limit = {_fmt(pid['integral_limit'])}",
        "",
        "[controllers.adaptive]",
        *_wrapped("`apfc simulate` runs the default law `adaptive` on these gains: the "
                  "desired regressor, the box m^ in [0, 2 m], I^ in [0, 2 I], composite least "
                  "squares with P(0) = diag(gamma_m, gamma_I, Gamma_FS) (docs/method.md §9.6); "
                  "`--controller adaptive_paper` runs the paper's (17)-(18) with them as "
                  "written."),
        *_wrapped(f"D_FM: {n['D_FM']} (here the placeholder's Fs, negative direction)."),
        *_wrapped(f"Phi: {n['Phi']}."),
        *_wrapped(f"Gamma_FD: {n['Gamma_FD']}."),
        *_wrapped(n["adaptation"] + "."),
        f"D_FM = {_fmt(ad['D_FM'])}",
        f"Phi = {_fmt(ad['Phi'])}",
        f"gamma_m = {_fmt(ad['gamma_m'])}",
        f"gamma_I = {_fmt(ad['gamma_I'])}",
        f"Gamma_FS = {_fmt(ad['Gamma_FS'])}",
        f"Gamma_FD = {_fmt(ad['Gamma_FD'])}",
        *(["v_sw = 0.05  # the guess of the switching velocity (the placeholder's vs)"]
          if known is None else [f"v_sw = {_fmt(v_sw_guess)}  # the identified two-line "
                                 "model's switching velocities (+, -) per joint"]),
        'friction_velocity = "measured"',
        "",
    ]


def _wrapped(text: str, width: int = 92) -> list[str]:
    import textwrap

    return ["# " + line for line in textwrap.wrap(text, width - 2)]


def init(robot_name=None, urdf=None, payload_frame=None, lock=(), control_period=1e-3,
         out="scenario.toml", frame_type=None, armature=None, friction=None) -> Path:
    """Write the scenario for a built-in robot or a URDF file to `out`; returns the path."""
    from apfc.robot import builtin as robots
    from apfc.robot import Robot
    from apfc.scenario import Scenario

    if (robot_name is None) == (urdf is None):
        raise ScenarioError("give exactly one of --robot NAME or --urdf FILE")
    out = Path(out)
    lock = list(lock or [])
    if urdf is not None:
        if payload_frame is None:
            raise ScenarioError("--payload-frame is required with --urdf")
        urdf = Path(urdf).resolve()
        robot = Robot.from_urdf(urdf, payload_frame, frame_type=frame_type, lock=lock)
        # Recorded so that the scenario loads from any folder (apfc.robot.builtin.urdf_locator).
        locator, how = robots.urdf_locator(urdf)
        source = {"urdf": locator, "urdf_found": how,
                  "payload_frame": payload_frame, "frame_type": frame_type, "lock": lock}
    else:
        robot = robots.load(robot_name, payload_frame=payload_frame, frame_type=frame_type,
                            lock=lock)
        built_in = robots.default_armature(robot_name, robot.joint_names)
        if built_in is not None and armature is None:  # the scenario will carry it
            robot = robot.with_armature(built_in)
        source = {"name": robot_name, "payload_frame": payload_frame, "frame_type": frame_type,
                  "lock": lock}
    if armature is not None:
        from apfc.controllers import per_joint

        values = per_joint(armature, robot.nv, "--armature")
        robot = robot.with_armature(values)
        source["armature"] = float(values[0]) if len(set(values)) == 1 else values.tolist()
    identified = None
    if friction is not None:
        from apfc.identify import prior

        identified = prior.read(friction)
    text = build(robot, source, control_period, name=out.stem, identified=identified)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    Scenario.from_toml(out)  # it loads as written
    return out


def configure(parser) -> None:
    from apfc.robot.builtin import NAMES

    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--robot", metavar="ROBOT",
                        help=f"a built-in robot: {', '.join(NAMES)}")
    source.add_argument("--urdf", help="a URDF file")
    parser.add_argument("--payload-frame", default=None,
                        help="the frame that carries the payload (required with --urdf)")
    parser.add_argument("--frame-type", default=None,
                        choices=("body", "joint", "fixed_joint", "op_frame", "sensor"),
                        help="which frame --payload-frame means when several share the name")
    parser.add_argument("--lock", nargs="+", default=[], metavar="JOINT",
                        help="joints to hold at 0 and remove (grippers, fingers)")
    parser.add_argument("--control-period", type=float, default=1e-3,
                        help="the controller's period, s")
    parser.add_argument("--armature", type=float, nargs="+", default=None, metavar="KG_M2",
                        help="rotor inertia reflected to the joints: one value, or one per "
                             "joint; 0 for none (default: the built-in robot's, else the "
                             f"placeholder {ARMATURE_PER_EFFORT:g} s^2 x the effort limit)")
    parser.add_argument("--friction", default=None, metavar="IDENTIFIED.toml",
                        help="the output of apfc identify: its friction and payload replace "
                             "the placeholders, and D_FM is sized from them (docs/"
                             "identification.md)")
    parser.add_argument("-o", "--out", required=True, help="the scenario TOML to write")


def run(args) -> int:
    """Write a commented scenario for a robot that runs as it is."""
    path = init(args.robot, args.urdf, args.payload_frame, args.lock, args.control_period,
                args.out, args.frame_type, friction=args.friction,
                armature=
                None if args.armature is None else
                (args.armature[0] if len(args.armature) == 1 else args.armature))
    print(f"wrote {path}")
    for joint in gripper_like_joints(path):
        print(f"note: joint {joint!r} looks like a gripper's or a finger's; if it is not part "
              f"of the arm, rerun with --lock {joint}")
    return 0


GRIPPER_WORDS = ("gripper", "finger", "jaw", "hand")


def gripper_like_joints(path) -> list[str]:
    """The scenario's joints whose names say they move a gripper (init keeps every joint the
    URDF moves, so a parallel gripper's joint becomes an arm joint unless it is locked)."""
    from apfc.scenario import Scenario

    names = Scenario.from_toml(path).robot_model().joint_names
    return [name for name in names if any(word in name.lower() for word in GRIPPER_WORDS)]
