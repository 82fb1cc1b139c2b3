"""Why the recommended law's implied static friction misses the true curve (issue 19, goal 2;
docs/drift.md). Short runs that change one thing at a time.

Each case is the recommended law on the arm without a payload (two cases: with it, constant
or with the soak's events), its friction constant at the warm state of docs/method.md §12.2
(Fc, Fs x 0.8, Fv x 0.5), on the soak's loop (apfc.studies.soak: its sensing presets and
torque limits), for a few simulated minutes; its friction-tracking error (docs/method.md
§7.2) is taken over the run's last two minutes. Besides the cases: the two-line model's own
floor (the tangent lines (8)-(9) at the law's v_sw, and the time-weighted least-squares
lines of the reference's speeds), and the switching term's share of the friction at cruise
from one full-rate minute (docs/method.md §9.3: the robust term -(theta^_FD + D_FM)
sat(S/Phi) with Phi far below the noise on S acts as a relay on that noise).

    python -m apfc.studies.friction_tracking_diagnosis --robot scara \
        --json docs/results/drift/diagnosis-scara.json
    python -m apfc.studies.friction_tracking_diagnosis --robot scara \
        --json docs/results/drift/diagnosis-scara.json --add-warmup --warmup-hours 1
    python -m apfc.studies.friction_tracking_diagnosis --robot scara \
        --json docs/results/drift/diagnosis-scara.json --add-filter-scan

(the second adds the warm-up hour, without a payload and with it, to the first's JSON,
running only the rows it lacks; the third, the coarse velocity filter's cutoffs with the
lag compensated, FILTER_SCAN_HZ).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from apfc import controllers
from apfc.controllers import registry, variants
from apfc.friction import xi_FS
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import build_plant, closed_loop, metrics, simulate
from apfc.studies import soak, warmup_soak

WARM_SCALES = (0.8, 0.8, 0.5, 1.0)  # Fc, Fs, Fv, vs at the published warm state (§12.2)
TAIL = 120.0  # s: the friction-tracking window at the end of each case
NO_LIMITS = 1e3  # the torque limits times this: never reached
SWITCH_OFF = 1e-9  # D_FM, to take the switching term out (theta_FD frozen at 0)
CRUISE_SHARE = 0.9  # a sample is at cruise when v_d >= this share of the joint's top speed
# The composite adaptation with the gradient gain (recommended_gradient's form, docs/method.md
# §9.5) in place of the least-squares one; the scaled forgetting belongs to the latter.
GRADIENT_GAIN = {"composite_gain": "gradient", "composite_forgetting_scaled": False}
# Time-scale separation (docs/method.md (9.5c)): theta_FS's blocks of Omega forgetting 100
# times slower than (m, I)'s, recommended_separated's rate.
SEPARATED = variants.SEPARATION
# The good preset's velocity estimate without its 200 Hz filter, and the exact velocity
# without it: the estimate's lag, not its noise.
NO_FILTER = {"velocity_filter": 0.0}
EXACT_NO_FILTER = {"velocity": "exact", "velocity_filter": 0.0}
# ... and the estimate's lag added back with the reference's acceleration ([sensing]
# velocity_lag_compensation, docs/method.md §9.2)
LAG_COMPENSATED = {"velocity_lag_compensation": True}
# ... and the coarse encoders' filter at 50 Hz: the coarse_compensated preset's sensing
COARSE_COMPENSATED = {**LAG_COMPENSATED, "velocity_filter": 50.0}
# ... and either with the estimate's second-order error taken out too (velocity_lag_order,
# docs/method.md §9.2; stop 37)
SECOND_ORDER_LAG = {"velocity_lag_order": 2}
# The composite filter's signals linear between the samples (docs/method.md (9.3a)): held,
# they bias m^ by order dt, which a vertical joint's friction lines take up.
FIRST_ORDER_HOLD = variants.FIRST_ORDER_HOLD
# ... and every option at once (recommended_drift's until stop 38, before the event gate):
# the separation, the linear signals, and m^, I^ restarting their information at each
# payload event, whose time the program knows ((9.5d))
EVERY_OPTION = variants.PRE_GATE_DRIFT_OPTIONS
# The composite filter 1/(T_f s + 1)^2 ((9.3b)) and the rows held off after each reported
# payload change (docs/method.md §9.5; added 2026-12-18, stop 36)
SECOND_ORDER = {"composite_filter": "second_order"}
EVENT_GATE = variants.EVENT_GATE
# The instrument Z on the desired state in the gain's rows ((9.5e); stop 37): the fixed point
# Z^T R eps = 0 without the velocity's noise that W and y share
INSTRUMENT = {"composite_regression": "instrument"}
DESIRED_REGRESSION = {"composite_regression": "desired"}


@dataclass(frozen=True)
class Case:
    """One run: the sensing preset, what changes against it, in words and as fields."""
    name: str
    sensing: str
    limits: bool = True
    sensing_fields: dict = field(default_factory=dict)  # onto the preset's [sensing]
    adaptive_fields: dict = field(default_factory=dict)  # onto the variant's table
    wide_layer: bool = False  # Phi_i >= the dead-zone rule's 3 std(n_S,i) (§9.3)
    # composite_min_speed_i from a rule: "v_sw", the law's switching velocity guess (the
    # smaller side's); "noise", 3 std of the velocity estimate's noise on joint i, so that a
    # row counts once the joint has moved faster than its sensing can tell from rest for
    # 3 T_f; "": the variant's own
    rows_above: str = ""
    weight_scale: float = 1.0  # the composite weight R times this
    payload: str = "none"  # or "constant" (the scenario's), "events" (the soak's events)


CASES = (
    Case("coarse (the study's loop)", "coarse"),
    Case("coarse, no torque limits", "coarse", limits=False),
    Case("coarse, no limits, switching term off (D_FM -> 0)", "coarse", limits=False,
         adaptive_fields={"D_FM": SWITCH_OFF, "Gamma_FD": 0.0}),
    Case("coarse, no limits, Phi >= 3 std of S's noise", "coarse", limits=False,
         wide_layer=True),
    Case("coarse, no limits, Phi >= 3 std, composite weight R x 10", "coarse", limits=False,
         wide_layer=True, weight_scale=10.0),
    Case("coarse, no limits, Phi >= 3 std, forgetting lambda_0 / 10", "coarse", limits=False,
         wide_layer=True, adaptive_fields={"composite_forgetting": 0.1 * variants.COMPOSITE_FORGETTING}),
    Case("coarse, no limits, tracking term only (composite weight 1e-6)", "coarse",
         limits=False, adaptive_fields={"composite_weight": 1e-6}),
    Case("coarse, no limits, exact velocity (positions still quantized)", "coarse",
         limits=False, sensing_fields={"velocity": "exact"}),
    Case("coarse, Phi >= 3 std of S's noise", "coarse", wide_layer=True),
    Case("coarse, Phi >= 3 std of S's noise, composite on the applied torque", "coarse",
         wide_layer=True, adaptive_fields={"composite_input": "applied"}),
    Case("coarse, Phi >= 3 std, R x 10, composite on the applied torque", "coarse",
         wide_layer=True, weight_scale=10.0, adaptive_fields={"composite_input": "applied"}),
    Case("ideal sensing, the payload and the soak's payload events", "ideal", payload="events"),
    Case("ideal sensing, the payload constant", "ideal", payload="constant"),
    Case("good (the study's loop)", "good"),
    Case("ideal sensing", "ideal"),
    # The payload's events through the gradient gain instead of the least-squares one: how
    # much of the events' cost is the gain's (docs/drift.md; added 2026-12-18)
    Case("payload events, ideal sensing, the gradient gain", "ideal", payload="events",
         adaptive_fields=GRADIENT_GAIN),
    Case("payload events, good sensing, the recommended law", "good", payload="events"),
    Case("payload events, good sensing, the gradient gain", "good", payload="events",
         adaptive_fields=GRADIENT_GAIN),
    # The same events with the friction's information forgetting 100 times slower than the
    # payload's (time-scale separation, recommended_separated; added 2026-12-18, afternoon)
    Case("payload events, ideal sensing, friction forgetting / 100", "ideal", payload="events",
         adaptive_fields=SEPARATED),
    Case("payload events, good sensing, friction forgetting / 100", "good", payload="events",
         adaptive_fields=SEPARATED),
    # What is left under good sensing: the velocity estimate's lag (the difference's half
    # period and the filter's), not its noise
    Case("good, the velocity difference without its filter", "good", sensing_fields=NO_FILTER),
    Case("good, the exact velocity without the filter", "good", sensing_fields=EXACT_NO_FILTER),
    Case("good, the velocity's lag compensated", "good", sensing_fields=LAG_COMPENSATED),
    Case("payload events, good sensing, lag compensated, friction forgetting / 100", "good",
         payload="events", sensing_fields=LAG_COMPENSATED, adaptive_fields=SEPARATED),
    # What is left with the payload constant: m^'s bias from the filter's hold (stop 34)
    Case("ideal sensing, the payload constant, first-order hold", "ideal", payload="constant",
         adaptive_fields=FIRST_ORDER_HOLD),
    Case("good, lag compensated, the payload constant", "good", payload="constant",
         sensing_fields=LAG_COMPENSATED),
    Case("good, lag compensated, the payload constant, first-order hold", "good",
         payload="constant", sensing_fields=LAG_COMPENSATED, adaptive_fields=FIRST_ORDER_HOLD),
    Case("payload events, good sensing, lag compensated, friction forgetting / 100, "
         "first-order hold", "good", payload="events", sensing_fields=LAG_COMPENSATED,
         adaptive_fields={**SEPARATED, **FIRST_ORDER_HOLD}),
    Case("payload events, ideal sensing, the payload restarted at each event", "ideal",
         payload="events", adaptive_fields=variants.PAYLOAD_RESTART),
    Case("payload events, good sensing, lag compensated, every option (separation, "
         "first-order hold, payload restart)", "good", payload="events",
         sensing_fields=LAG_COMPENSATED, adaptive_fields=EVERY_OPTION),
)


def warm_arm(robot: str, payload: bool = False) -> Scenario:
    """The shipped arm, without its payload unless `payload`, its friction constant at the
    warm state."""
    scenario = Scenario.from_toml(SCENARIOS[robot])
    scenario = scenario if payload else warmup_soak.without_payload(scenario)
    n = scenario.build().robot.nv
    return warmup_soak.warm_scenario(scenario, np.tile(WARM_SCALES, n))


def noise_layer(scenario: Scenario, sensing: str, fields: dict | None = None,
                on_S: bool = True) -> np.ndarray:
    """Per joint, 3 std of the noise the sensing preset (with `fields` onto its [sensing]
    table: a case's velocity filter) puts on S, or with on_S false on the velocity estimate
    alone (the dead-zone rule, apfc.controllers.dead_zone_width, at Lambda = 0); 0 for
    ideal sensing."""
    n = scenario.build().robot.nv
    spec = variants.sensing_spec(scenario, sensing)
    if spec is None:
        return np.zeros(n)
    spec = {**spec, **(fields or {})}
    Lambda = (controllers.per_joint(scenario.controllers.Lambda, n, "Lambda") if on_S
              else np.zeros(n))
    return controllers.dead_zone_width(spec["encoder_resolution"], Lambda,
                                       scenario.timing.control_period, spec["velocity_filter"])


def case_scenario(scenario: Scenario, case: Case, minutes: float, tau_max,
                  tables: dict | None = None) -> Scenario:
    """The scenario of one case: the soak's (recommended law; payload events only for
    case.payload "events"), then its changes."""
    limits = np.asarray(tau_max, float) * (1.0 if case.limits else NO_LIMITS)
    base = soak.soak_scenario(scenario, "recommended", case.sensing, minutes / 60.0, limits,
                              tables=tables, payload_events=case.payload == "events")
    document = variants.scenario_document(base)
    n = base.build().robot.nv
    table = document["controllers"]["adaptive"]
    table.update(case.adaptive_fields)  # a number stands for every joint
    if case.wide_layer:
        Phi = controllers.per_joint(base.controllers.adaptive.Phi, n, "Phi")
        table["Phi"] = np.maximum(Phi, noise_layer(scenario, case.sensing,
                                                   case.sensing_fields)).tolist()
    if case.rows_above == "v_sw":
        v_sw = controllers.per_joint_rows(base.controllers.adaptive.v_sw, n, 2, "v_sw")
        table["composite_min_speed"] = v_sw.min(axis=1).tolist()
    elif case.rows_above == "noise":
        table["composite_min_speed"] = noise_layer(scenario, case.sensing, case.sensing_fields,
                                                   on_S=False).tolist()
    elif case.rows_above:
        raise ValueError(f"Case.rows_above must be \"v_sw\", \"noise\" or \"\", got "
                         f"{case.rows_above!r}")
    if case.weight_scale != 1.0:
        weight = controllers.per_joint(base.controllers.adaptive.composite_weight, n, "R")
        table["composite_weight"] = (case.weight_scale * weight).tolist()
    if case.sensing_fields and document.get("sensing"):
        document["sensing"].update(case.sensing_fields)
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def run_case(scenario: Scenario, case: Case, minutes: float, tau_max, tail: float = TAIL,
             tables: dict | None = None) -> dict:
    """One case: E_A over the run, the tracking error over its last `tail` seconds (against
    the true curve of each moment when `tables` make the friction drift), the estimates at
    the end, and each joint's share of saturated samples (the 1-s log's)."""
    experiment = case_scenario(scenario, case, minutes, tau_max, tables).build()
    n, dt = experiment.robot.nv, experiment.timing.control_period
    law = experiment.controller(registry.PAPER)  # the variant's table as written
    plant = build_plant(experiment)  # with the warm-up's drift tables, if any (§12)
    start = time.perf_counter()
    log = closed_loop(experiment, law, plant, log_every=int(round(soak.HISTORY_PERIOD / dt)))
    wall = time.perf_counter() - start
    t, estimates = np.asarray(log["t"]), np.asarray(log["estimates"])
    theta = estimates[:, 2:2 + 8 * n].reshape(-1, n, 8)
    last = t >= t[-1] - tail
    one = getattr(experiment.reference, "cycle", experiment.reference)
    scales = np.asarray(log.get("friction_scales", []))
    curve = (warmup_soak.true_curve(experiment, {"t_log": t, "friction_scales": scales})
             if scales.size else metrics.constant_static_curve(experiment.friction))
    tracking = metrics.friction_tracking(
        t[last], theta[last], np.asarray(experiment.v_sw), curve, tail, one.v, one.t,
        reference_period=float(one.t[-1]))["windows"][-1]
    error = np.abs(np.asarray(log["q"]) - np.asarray(log["q_d"]))
    saturated = np.asarray(log.get("saturated", np.zeros((1, n))), float)
    return {"name": case.name, "sensing": case.sensing, "limits": case.limits,
            "relative": tracking["relative"], "rms": tracking["rms"],
            "E_A_logged": float(error.mean()), "saturated_share": saturated.mean(axis=0).tolist(),
            "theta_FS_end": theta[-1].tolist(), "wall_time": wall,
            # (m^, I^) / (m, I) - 1 at the end; None without a constant payload
            "payload_end": payload_error(experiment, estimates[-1, :2]),
            "box_use": box_use(experiment, theta).tolist()}


def payload_error(experiment, estimate) -> list | None:
    """(m^/m - 1, I^/I - 1) of the estimates against the run's constant payload; None for a
    run without one (the friction alone) or whose payload changes (the events)."""
    scenario = experiment.scenario
    mass, inertia = scenario.payload.mass, scenario.payload.inertia
    if scenario.payload_events or not (mass > 0 and inertia > 0):
        return None
    return [float(estimate[0] / mass - 1.0), float(estimate[1] / inertia - 1.0)]


def box_use(experiment, theta) -> np.ndarray:
    """Per joint, the largest |theta^_FS| of the run over its box's face (1: on the face;
    the recommended box is symmetric, |theta_FS| <= 4 D_FM / v_sw, docs/method.md §9.6)."""
    n = experiment.robot.nv
    upper = experiment.scenario.controllers.adaptive.theta_FS_bounds[1]
    return np.abs(theta).max(axis=(0, 2)) / controllers.per_joint(upper, n, "theta_FS_bounds")


def model_floor(scenario: Scenario) -> dict:
    """The two-line model's own error over the speeds the reference visits (§7.2's metric,
    constant estimates): its tangent lines (8)-(9) evaluated at the law's v_sw guess, and
    the lines that fit the static curve best in least squares over one cycle's samples of
    q_d' (time-weighted, as the data weigh them)."""
    experiment = scenario.build()
    n = experiment.robot.nv
    one = getattr(experiment.reference, "cycle", experiment.reference)
    v_sw = np.asarray(experiment.v_sw)
    curve = metrics.constant_static_curve(experiment.friction)

    period = float(one.t[-1])

    def relative(theta):  # constant estimates over one window of a whole period
        constant = np.repeat(np.asarray(theta)[None], 2, axis=0)
        return metrics.friction_tracking(np.array([0.0, period]), constant, v_sw, curve,
                                         period, one.v, one.t, reference_period=period
                                         )["windows"][0]["relative"]

    fitted = np.zeros((n, 8))
    for j in range(n):
        rows = xi_FS(one.v[:, j], tuple(v_sw[j]))
        used = np.abs(rows).sum(axis=0) > 0
        fitted[j, used] = np.linalg.lstsq(rows[:, used], curve(0.0, j, one.v[:, j]),
                                          rcond=None)[0]
    return {"tangent_lines": relative(experiment.true_theta_FS), "least_squares": relative(fitted),
            "v_sw": v_sw.tolist()}


def relay_share(scenario: Scenario, sensing: str, seconds: float = 60.0,
                wide_layer: bool = False) -> dict:
    """Per joint, at positive cruise (v_d >= CRUISE_SHARE of its top speed) over the last
    half of a full-rate run without torque limits: the share of samples with S > 0, and
    the mean torques of the law's terms there: theta^_FS's line, the switching term
    -(theta^_FD + D_FM) sat(S/Phi) and -K_S S; with the true static friction there. The
    switching term's mean is what the noise's skew makes of the relay (docs/method.md §9.3)."""
    case = Case("relay", sensing, limits=False, wide_layer=wide_layer)
    built = case_scenario(scenario, case, seconds / 60.0, soak.torque_limits(scenario))
    experiment = built.build()
    result = simulate(experiment, registry.PAPER, "pinocchio")
    n = experiment.robot.nv
    a = built.controllers.adaptive
    D_FM = controllers.per_joint(a.D_FM, n, "D_FM")
    Phi = controllers.per_joint(a.Phi, n, "Phi")
    K_S = controllers.per_joint(built.controllers.K_S, n, "K_S")
    v_d = np.asarray(experiment.reference.v)[:len(result.t)]
    history = result.estimate_history()
    curve = metrics.constant_static_curve(experiment.friction)
    out = {k: [] for k in ("S_positive_share", "theta_FS", "switching", "feedback", "true")}
    late = result.t >= result.t[-1] / 2
    for j in range(n):
        cruise = late & (v_d[:, j] >= CRUISE_SHARE * v_d[:, j].max())
        S = result.S[cruise, j]
        line = np.einsum("ij,ij->i", xi_FS(v_d[cruise, j], tuple(result.v_sw[j])),
                         history["theta_FS"][cruise, j])
        fd = history["theta_FD"][cruise, j]
        switching = -(fd[:, 0] + fd[:, 1] * np.abs(v_d[cruise, j]) + D_FM[j]) \
            * np.clip(S / Phi[j], -1.0, 1.0)
        for key, value in (("S_positive_share", (S > 0).mean()), ("theta_FS", line.mean()),
                           ("switching", switching.mean()), ("feedback", (-K_S[j] * S).mean()),
                           ("true", curve(0.0, j, v_d[cruise, j]).mean())):
            out[key].append(float(value))
    spec = variants.sensing_spec(scenario, sensing) or {}
    counts = (np.abs(v_d).max(axis=0) * experiment.timing.control_period
              / np.asarray(spec.get("encoder_resolution", np.inf), float))
    out.update(sensing=sensing, seconds=seconds, wide_layer=wide_layer, Phi=Phi.tolist(),
               noise_layer=noise_layer(scenario, sensing).tolist(),
               counts_per_period=counts.tolist())  # the encoder's counts per period at top speed
    return out


# The warm-up hour, without a payload (docs/drift.md's no-payload study) and with it and its
# events (the warm-up study): the recommended law as it is, and with the combined case's
# changes.
CHANGES = {"wide_layer": True, "weight_scale": 10.0,
           "adaptive_fields": {"composite_input": "applied"}}  # the combined case's
WARMUP_CASES = (Case("coarse, the recommended law", "coarse"),
                Case("coarse, Phi >= 3 std, R x 10, composite on the applied torque", "coarse",
                     **CHANGES),
                Case("coarse, the payload and its events, the recommended law", "coarse",
                     payload="events"),
                Case("coarse, the payload and its events, Phi >= 3 std, R x 10, applied torque",
                     "coarse", payload="events", **CHANGES),
                # time-scale separation through the events (added 2026-12-18, afternoon)
                Case("coarse, the payload and its events, friction forgetting / 100", "coarse",
                     payload="events", adaptive_fields=SEPARATED),
                Case("good, the payload and its events, the recommended law", "good",
                     payload="events"),
                Case("good, the payload and its events, friction forgetting / 100", "good",
                     payload="events", adaptive_fields=SEPARATED),
                # ... with the velocity's lag compensated (added 2026-12-18, evening)
                Case("good, the payload and its events, lag compensated, friction forgetting "
                     "/ 100", "good", payload="events", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields=SEPARATED),
                Case("coarse, the payload and its events, lag compensated, friction "
                     "forgetting / 100", "coarse", payload="events",
                     sensing_fields=LAG_COMPENSATED, adaptive_fields=SEPARATED),
                # which of the events and the sensing keeps goal 2 from being met: the
                # friction alone and the payload constant, under good sensing with the lag
                # compensated (added 2026-12-18, stop 34)
                Case("good, the recommended law", "good"),
                Case("good, lag compensated, the recommended law", "good",
                     sensing_fields=LAG_COMPENSATED),
                Case("coarse, lag compensated, friction forgetting / 100", "coarse",
                     sensing_fields=LAG_COMPENSATED, adaptive_fields=SEPARATED),
                Case("good, the payload constant, lag compensated, the recommended law",
                     "good", payload="constant", sensing_fields=LAG_COMPENSATED),
                Case("good, the payload constant, lag compensated, friction forgetting / 100",
                     "good", payload="constant", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields=SEPARATED),
                # ... and the filter's signals linear between the samples
                Case("good, the payload constant, lag compensated, first-order hold", "good",
                     payload="constant", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields=FIRST_ORDER_HOLD),
                Case("good, the payload and its events, lag compensated, friction forgetting "
                     "/ 100, first-order hold", "good", payload="events",
                     sensing_fields=LAG_COMPENSATED,
                     adaptive_fields={**SEPARATED, **FIRST_ORDER_HOLD}),
                Case("coarse, the payload and its events, lag compensated, friction "
                     "forgetting / 100, first-order hold", "coarse", payload="events",
                     sensing_fields=LAG_COMPENSATED,
                     adaptive_fields={**SEPARATED, **FIRST_ORDER_HOLD}),
                # ... and the payload restarted at each event (stop 34)
                Case("good, the payload and its events, lag compensated, every option",
                     "good", payload="events", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields=EVERY_OPTION),
                Case("coarse, the payload and its events, lag compensated, every option",
                     "coarse", payload="events", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields=EVERY_OPTION),
                # the coarse_compensated preset (the filter at 50 Hz) and what is left under
                # it (stop 35)
                Case("coarse at 50 Hz, lag compensated, the recommended law", "coarse",
                     sensing_fields=COARSE_COMPENSATED),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option", "coarse", payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields=EVERY_OPTION),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the payload's forgetting lambda_0 / 3", "coarse",
                     payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, "composite_forgetting":
                                      variants.COMPOSITE_FORGETTING / 3}),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, Phi >= 3 std", "coarse", payload="events",
                     sensing_fields=COARSE_COMPENSATED, adaptive_fields=EVERY_OPTION,
                     wide_layer=True),
                # the rows off for the filter's memory after each event, and the
                # second-order filter against the velocity's noise in W (stop 36)
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the event gate", "coarse", payload="events",
                     sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE}),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the event gate, the second-order filter", "coarse",
                     payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE, **SECOND_ORDER}),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the event gate, the second-order filter at T_f = 0.03 s",
                     "coarse", payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE, **SECOND_ORDER,
                                      "composite_time_constant": 0.03}),
                # ... and the rows off until a joint has held above v_sw for 3 T_f (no
                # reversal, no low-speed counts of the coarse encoder in the regression)
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the event gate, rows above v_sw", "coarse", payload="events",
                     sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE}, rows_above="v_sw"),
                Case("good, the payload and its events, lag compensated, every option, the "
                     "event gate, rows above v_sw", "good", payload="events",
                     sensing_fields=LAG_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE}, rows_above="v_sw"),
                # ... the rows' speed from the sensing instead: 3 std of the velocity
                # estimate's noise (0.064 rad/s and, on the SCARA's prismatic joint, 3.3 mm/s
                # under coarse at 50 Hz; 0.5 mrad/s under good)
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, rows above the velocity's noise", "coarse", payload="events",
                     sensing_fields=COARSE_COMPENSATED, adaptive_fields=EVERY_OPTION,
                     rows_above="noise"),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the event gate, rows above the velocity's noise", "coarse",
                     payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **EVENT_GATE}, rows_above="noise"),
                Case("good, the payload and its events, lag compensated, every option, rows "
                     "above the velocity's noise", "good", payload="events",
                     sensing_fields=LAG_COMPENSATED, adaptive_fields=EVERY_OPTION,
                     rows_above="noise"),
                Case("good, the payload and its events, lag compensated, every option, the "
                     "event gate, rows above the velocity's noise", "good", payload="events",
                     sensing_fields=LAG_COMPENSATED, adaptive_fields={**EVERY_OPTION, **EVENT_GATE},
                     rows_above="noise"),
                Case("coarse at 50 Hz, the payload constant, lag compensated, every option",
                     "coarse", payload="constant", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields=EVERY_OPTION),
                Case("coarse at 50 Hz, the payload constant, lag compensated, every option, "
                     "the second-order filter", "coarse", payload="constant",
                     sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **SECOND_ORDER}),
                # the instrument Z on the desired state, then W and y on it (stop 37), each
                # with the payload constant under coarse, and its events under each preset
                *(Case(f"{start}, lag compensated, every option{suffix}", sensing,
                       payload=payload, sensing_fields=fields,
                       adaptive_fields={**EVERY_OPTION, **extra})
                  for suffix, extra in ((", the instrument", INSTRUMENT),
                                        (", the desired state", DESIRED_REGRESSION))
                  for start, sensing, payload, fields in (
                      ("coarse at 50 Hz, the payload constant", "coarse", "constant",
                       COARSE_COMPENSATED),
                      ("coarse at 50 Hz, the payload and its events", "coarse", "events",
                       COARSE_COMPENSATED),
                      ("good, the payload and its events", "good", "events", LAG_COMPENSATED))),
                Case("coarse at 50 Hz, the payload and its events, lag compensated, every "
                     "option, the instrument, the event gate, rows above the velocity's noise",
                     "coarse", payload="events", sensing_fields=COARSE_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **INSTRUMENT, **EVENT_GATE},
                     rows_above="noise"),
                Case("good, the payload and its events, lag compensated, every option, the "
                     "instrument, the event gate, rows above the velocity's noise", "good",
                     payload="events", sensing_fields=LAG_COMPENSATED,
                     adaptive_fields={**EVERY_OPTION, **INSTRUMENT, **EVENT_GATE},
                     rows_above="noise"),
                # the lag compensated to second order, alone, with the event gate, the
                # instrument and both, under each compensated preset (stop 37)
                *(Case(f"{start}, the payload and its events, lag compensated, every option, "
                       f"the lag compensation of second order{suffix}", sensing,
                       payload="events", sensing_fields={**fields, **SECOND_ORDER_LAG},
                       adaptive_fields={**EVERY_OPTION, **extra})
                  for suffix, extra in (("", {}), (", the event gate", EVENT_GATE),
                                        (", the instrument", INSTRUMENT),
                                        (", the instrument, the event gate",
                                         {**INSTRUMENT, **EVENT_GATE}))
                  for start, sensing, fields in (("coarse at 50 Hz", "coarse", COARSE_COMPENSATED),
                                                 ("good", "good", LAG_COMPENSATED))),
                # ... with the event gate and the boundary layer over S's noise: the
                # stop-38 recommended_drift under the presets that compensate to second order
                *(Case(f"{start}, the payload and its events, lag compensated, every option, "
                       "the lag compensation of second order, the event gate, Phi >= 3 std",
                       sensing, payload="events", sensing_fields={**fields, **SECOND_ORDER_LAG},
                       adaptive_fields={**EVERY_OPTION, **EVENT_GATE}, wide_layer=True)
                  for start, sensing, fields in (("coarse at 50 Hz", "coarse", COARSE_COMPENSATED),
                                                 ("good", "good", LAG_COMPENSATED))),
                # the payload constant under the instrument: the velocity's lag and its
                # noise apart (the coarse encoders' positions in every row)
                Case("coarse at 50 Hz, the payload constant, lag compensated, every option, "
                     "the instrument, the lag compensation of second order", "coarse",
                     payload="constant", sensing_fields={**COARSE_COMPENSATED, **SECOND_ORDER_LAG},
                     adaptive_fields={**EVERY_OPTION, **INSTRUMENT}),
                Case("coarse at 50 Hz, the payload constant, lag compensated, every option, "
                     "the instrument, the exact velocity through the filter", "coarse",
                     payload="constant", sensing_fields={**COARSE_COMPENSATED, "velocity": "exact"},
                     adaptive_fields={**EVERY_OPTION, **INSTRUMENT}),
                Case("coarse at 50 Hz, the payload constant, lag compensated, every option, "
                     "the instrument, the exact velocity", "coarse", payload="constant",
                     sensing_fields={**COARSE_COMPENSATED, "velocity": "exact",
                                     "velocity_filter": 0.0},
                     adaptive_fields={**EVERY_OPTION, **INSTRUMENT}))
WARMUP_WINDOW = 600.0  # s: the study's last 10-minute window

# The coarse encoders' velocity filter, its lag compensated: the cutoffs the coarse_compensated
# preset's 50 Hz was chosen from (apfc.scenario.shipped; added 2026-12-18, stop 35). Without
# a payload, warm constant friction, 10 minutes per cutoff (the cases' loop).
FILTER_SCAN_HZ = (200.0, 100.0, 50.0, 25.0, 12.0)


def _progress(label: str, row: dict) -> None:
    """One finished case on stdout: its per-joint errors and its wall time."""
    relative = ", ".join("-" if x is None else fmt(x, 3) for x in row["relative"])
    print(f"{label}: relative {relative} ({fmt(row['wall_time'], 2)} s)", flush=True)


def filter_case(cutoff: float) -> Case:
    """The coarse encoders, the velocity's lag compensated, the filter at `cutoff` Hz."""
    return Case(f"coarse, lag compensated, the velocity filter at {fmt(cutoff)} Hz", "coarse",
                sensing_fields={**LAG_COMPENSATED, "velocity_filter": cutoff})


def filter_scan(robot: str, minutes: float, cutoffs=FILTER_SCAN_HZ,
                progress: bool = True) -> list:
    """The recommended law under the coarse encoders with the velocity's lag compensated,
    at each velocity-filter cutoff [Hz]: one case row per cutoff, with its "cutoff"."""
    scenario = warm_arm(robot)
    tau_max = soak.torque_limits(scenario)
    rows = []
    for cutoff in cutoffs:
        case = filter_case(cutoff)
        rows.append({"cutoff": cutoff, **run_case(scenario, case, minutes, tau_max)})
        if progress:
            _progress(f"{robot} {case.name}", rows[-1])
    return rows


def warmup(robot: str, hours: float = 1.0, cases=WARMUP_CASES, progress: bool = True,
           done: dict | None = None) -> list:
    """The published warm-up (docs/method.md §12.2) from a cold start, without a payload or
    with it and the soak's payload events (the warm-up study's loop): each case's
    friction-tracking error over the last WARMUP_WINDOW against the true curve. `done`:
    rows by case name already run over the same hours, kept instead of run again."""
    loaded = Scenario.from_toml(SCENARIOS[robot])
    arms = {}
    rows = []
    for case in cases:
        if done and case.name in done:
            rows.append(done[case.name])
            continue
        if case.payload not in arms:  # the study's torque limits: of the arm as it runs
            arm = loaded if case.payload != "none" else warmup_soak.without_payload(loaded)
            arms[case.payload] = (arm, soak.torque_limits(arm))
        arm, tau_max = arms[case.payload]
        rows.append(run_case(arm, case, 60.0 * hours, tau_max, tail=WARMUP_WINDOW,
                             tables=warmup_soak.WARMUP))
        if progress:
            _progress(f"{robot} warm-up, {case.name}", rows[-1])
    return rows


def diagnose(robot: str, minutes: float, cases=CASES, progress: bool = True) -> dict:
    """Every case, the model's floor and the relay's share, as one JSON document."""
    scenario = warm_arm(robot)
    arms = {False: (scenario, soak.torque_limits(scenario))}
    rows = []
    for case in cases:
        loaded = case.payload != "none"
        if loaded not in arms:
            arm = warm_arm(robot, payload=True)
            arms[loaded] = (arm, soak.torque_limits(arm))
        arm, tau_max = arms[loaded]
        rows.append(run_case(arm, case, minutes, tau_max))
        if progress:
            _progress(f"{robot} {case.name}", rows[-1])
    return {"robot": robot, "minutes": minutes, "tail": TAIL, "warm_scales": WARM_SCALES,
            "cases": rows, "floor": model_floor(scenario),
            "relay": [relay_share(scenario, "coarse"),
                      relay_share(scenario, "coarse", wide_layer=True)]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="scara", choices=sorted(SCENARIOS))
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--json", default="out/diagnosis.json")
    parser.add_argument("--warmup-hours", type=float, default=0.0,
                        help="also the warm-up, without a payload and with it, over this "
                             "many hours (WARMUP_CASES); 0: not run")
    parser.add_argument("--add-warmup", action="store_true",
                        help="keep the cases of the existing --json and add only the warm-up "
                             "(its rows over the same hours are kept, and only the missing "
                             "ones run)")
    parser.add_argument("--add-filter-scan", action="store_true",
                        help="keep the existing --json and add (or redo) only the coarse "
                             "velocity filter's scan (FILTER_SCAN_HZ)")
    args = parser.parse_args(argv)
    if not (np.isfinite(args.minutes) and args.minutes > 0):
        parser.error(f"--minutes must be > 0, got {args.minutes}")
    if not (np.isfinite(args.warmup_hours) and args.warmup_hours >= 0):
        parser.error(f"--warmup-hours must be >= 0, got {args.warmup_hours}")
    adding = args.add_warmup or args.add_filter_scan
    if adding and not Path(args.json).is_file():
        flag = "--add-warmup" if args.add_warmup else "--add-filter-scan"
        parser.error(f"{flag} needs an existing --json, {args.json} is not a file")
    document = (json.loads(Path(args.json).read_text()) if adding
                else diagnose(args.robot, args.minutes))
    if args.add_filter_scan or not adding:
        document["filter_scan"] = filter_scan(args.robot, args.minutes)
    if args.warmup_hours > 0:
        earlier = document.get("warmup", {}) if args.add_warmup else {}
        done = ({row["name"]: row for row in earlier.get("rows", [])}
                if earlier.get("hours") == args.warmup_hours else {})
        document["warmup"] = {"hours": args.warmup_hours,
                              "rows": warmup(args.robot, args.warmup_hours, done=done)}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(document, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
