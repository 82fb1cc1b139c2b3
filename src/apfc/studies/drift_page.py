"""docs/drift.md from the JSON the drift studies write (issue 19): the warm-up soak
(apfc.studies.warmup_soak) and the drift map (apfc sweep studies/sweeps/drift_map.toml).

    python -m apfc.studies.drift_page --warmup docs/results/drift/warmup.json \
        --map out/sweep-drift_map --out docs/drift.md
(--diagnosis: the goal-2 diagnosis JSON of apfc.studies.friction_tracking_diagnosis, by
default docs/results/drift/diagnosis-scara.json and -panda.json where they exist.)
(--map: the sweep's results directory; its rows are kept in docs/results/drift/drift_map.json.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


from apfc.robot.units import fmt
from apfc.studies import warmup_soak
from apfc.studies.warmup_soak import LABELS

GOAL_LAST_OVER_WARM = 1.2   # goal 1
GOAL_TRACKING = 0.10        # goal 2: relative error of the implied static curve
COMMAND_WARMUP = ("python -m apfc.studies.warmup_soak --robots scara,panda --sensings "
                  "good,coarse --json out/warmup.json && python -m apfc.studies.warmup_soak "
                  "--merge out/warmup.json --json docs/results/drift/warmup.json")
COMMAND_WARMUP_DRIFT = (
    "python -m apfc.studies.warmup_soak --robots {robot} --sensings good,coarse --controllers "
    "friction_feedforward,recommended_drift --json out/warmup-drift-{robot}.json")
COMMAND_WARMUP_DRIFT_MERGE = (
    "python -m apfc.studies.warmup_soak --merge docs/results/drift/warmup.json "
    "out/warmup-drift-scara.json out/warmup-drift-panda.json --json "
    "docs/results/drift/warmup.json")
COMMAND_NO_PAYLOAD = ("python -m apfc.studies.warmup_soak --robots scara,panda --sensings "
                      "coarse --controllers friction_feedforward,recommended --no-payload "
                      "--json out/warmup-no-payload.json && python -m apfc.studies.warmup_soak "
                      "--merge out/warmup-no-payload.json --json "
                      "docs/results/drift/warmup-no-payload.json")
COMMAND_COMPENSATED = (
    "python -m apfc.studies.warmup_soak --robots {robot} --sensings "
    "good_compensated,coarse_compensated --controllers pid,model_based,friction_feedforward,"
    "paper,recommended,recommended_drift --json out/warmup-compensated-{robot}.json")
COMMAND_COMPENSATED_MERGE = (
    "python -m apfc.studies.warmup_soak --merge out/warmup-compensated-scara.json "
    "out/warmup-compensated-panda.json --json docs/results/drift/warmup-compensated.json")
COMMAND_COMPENSATED_PLOT = (
    "python -m apfc.studies.warmup_soak --plot docs/results/drift/warmup-compensated.json "
    "--figures docs/img --prefix warmup-compensated --law recommended_drift")
COMPARED_LAWS = ("recommended", "recommended_drift")  # the goals tables' laws, when both ran
COMMAND_FILTER_SCAN = ("python -m apfc.studies.friction_tracking_diagnosis --robot {robot} "
                       "--json docs/results/drift/diagnosis-{robot}.json --add-filter-scan")
COMMAND_DIAGNOSIS = ("python -m apfc.studies.friction_tracking_diagnosis --robot {robot} "
                     "--json docs/results/drift/diagnosis-{robot}.json")
DIAGNOSES = ("docs/results/drift/diagnosis-scara.json", "docs/results/drift/diagnosis-panda.json")
COMMAND_MAP = ("apfc sweep src/apfc/studies/sweeps/drift_map.toml --out out/sweep-drift_map && "
               "python -m apfc.studies.drift_page --map out/sweep-drift_map")


def map_rows(directory: Path) -> list[dict]:
    """The drift map's rows (a sweep's Parquet) as plain dicts: the axes, controller,
    status, E_A and friction_tracking."""
    import pandas as pd

    frame = pd.read_parquet(Path(directory) / "results.parquet")
    keep = ["effect_scale", "speed_scale", "controller", "status", "E_A", "friction_tracking"]
    frame = frame[keep].sort_values(["effect_scale", "speed_scale", "controller"])
    return json.loads(frame.to_json(orient="records"))


def _windows_table(document: dict) -> list[str]:
    rows = document["rows"]
    count = max(len(r["window_E_A"]) for r in rows)
    head = "| controller | " + " | ".join(f"{10 * (i + 1)} min" for i in range(count)) + \
        " | status |"
    lines = [head, "|---" * (count + 2) + "|"]
    for r in rows:
        cells = [fmt(x, 3) for x in r["window_E_A"]] + [""] * (count - len(r["window_E_A"]))
        lines.append(f"| {LABELS.get(r['controller'], r['controller'])} | "
                     + " | ".join(cells) + f" | {r['status']} |")
    for law, warm in warmup_soak.warm_runs(document).items():
        if warm:
            lines.append(f"| {LABELS.get(law, law)}, warm friction constant | "
                         + " | ".join(fmt(x, 3) for x in warm["window_E_A"]) + f" | "
                         f"{warm['status']} |")
    return lines


def _goals_lines(documents: list[dict], laws=None) -> list[str]:
    """The goals per arm and sensing: of the recommended law (each document's "goals"), or
    with `laws`, one row per law (warmup_soak.goals of each)."""
    head = "| arm | sensing | " + ("law | " if laws else "")
    lines = [head + "last 10 min / warm constant (goal ≤ 1.2) | implied curve vs "
             "true, relative, per joint (goal ≤ 0.10) | windows after the first won against "
             "the cold feedforward |", "|---" * (6 if laws else 5) + "|"]
    for d in documents:
        for law in laws or (None,):
            g = d["goals"] if law is None else warmup_soak.goals(d, law)
            if not g:
                continue
            ratio = g.get("last_window_over_warm")
            tracking = g.get("tracking_relative_last") or []
            met = [x for x in tracking if x is not None]
            won = g.get("beats_feedforward", [])
            lines.append(f"| {d['robot']} | {d['sensing']} | "
                         + (f"{LABELS.get(law, law)} | " if law else "")
                         + f"{fmt(ratio, 4) if ratio is not None else '-'}"
                         f"{' ✓' if ratio is not None and ratio <= GOAL_LAST_OVER_WARM else ''}"
                         " | " + ", ".join("-" if x is None else fmt(x, 2) for x in tracking)
                         + (" ✓" if met and max(met) <= GOAL_TRACKING else "")
                         + f" | {sum(won)} of {len(won)} |")
    return lines


def _map_lines(rows: list[dict]) -> list[str]:
    speeds = sorted({r["speed_scale"] for r in rows})
    effects = sorted({r["effect_scale"] for r in rows})
    by = {(r["effect_scale"], r["speed_scale"], r["controller"]): r for r in rows}
    lines = ["| effect scale | " + " | ".join(f"speed ×{fmt(s)}" for s in speeds) + " |",
             "|---" * (len(speeds) + 1) + "|"]
    for e in effects:
        cells = []
        for s in speeds:
            a, f = by.get((e, s, "adaptive")), by.get((e, s, "friction_feedforward"))
            if not a or not f or a["E_A"] is None or f["E_A"] is None:
                cells.append("-")
                continue
            track = a.get("friction_tracking")
            cells.append(f"{fmt(a['E_A'] / f['E_A'], 2)} (tracking "
                         f"{'-' if track is None else fmt(track, 2)})")
        lines.append(f"| {fmt(e)} | " + " | ".join(cells) + " |")
    return lines


def _growth(document: dict, controller: str) -> float | None:
    """E_A of the last window over the first, of one controller in one document."""
    row = next((r for r in document["rows"] if r["controller"] == controller), None)
    return row["window_E_A"][-1] / row["window_E_A"][0] if row else None


def _findings(warmup: list[dict], no_payload: list[dict], diagnoses=(),
              compensated=()) -> list[str]:
    """What the tables show, with their numbers."""
    lines = ["What the tables show:", ""]
    ratios = [d["goals"].get("last_window_over_warm") for d in warmup + no_payload]
    ratios = [r for r in ratios if r is not None]
    if ratios:
        lines.append(f"- **The recommended law does not notice the warm-up.** Its last 10 "
                     f"minutes are {fmt(min(ratios), 4)}-{fmt(max(ratios), 4)}x its E_A on "
                     "constant friction at the warm state (goal 1 met on every arm and "
                     "sensing).")
    growth = [(d["robot"], _growth(d, "friction_feedforward")) for d in no_payload]
    if growth and all(g is not None for _, g in growth):
        lines.append("- **The cold feedforward degrades as the joints warm** (no payload, "
                     "friction alone): its E_A grows " + ", ".join(
                         f"{fmt(g, 3)}x on the {robot}" for robot, g in growth)
                     + " from the first window to the last, while the recommended law's "
                     "stays flat: the paper's premise, measured. With the payload the "
                     "feedforward loses to the adaptive law from the first window on, "
                     "because it has no payload model.")
    off = [x for d in warmup for x in (d["goals"].get("tracking_relative_last") or [])
           if x is not None]
    span = f"{fmt(100 * min(off), 2)}-{fmt(100 * max(off), 3)} %" if off else "far"
    lines.append("- **Goal 2 is not met under these presets: θ̂_FS does not converge to the "
                 "true static curve.** "
                 f"The implied curve is {span} off the true one at the end of the hour; the "
                 "two-line model's own floor is 2-4 % on most joints (below: its tangent lines and "
                 "its best lines at the law's v_sw guess). Tracking does not need the "
                 "curve: E_A is the same as on constant warm friction. Why the curve misses "
                 "is measured below (\"Why the implied curve misses\"): the robust term's "
                 "relay on quantized velocity noise and the torque limits' clipping of that "
                 "noise take up a share of the friction that θ̂_FS then leaves out, and on "
                 "the SCARA's vertical joint 3 the payload's weight is collinear with the "
                 "friction lines' common intercept. Below, too: the warm-up hour, without a "
                 "payload and with it, with three of the law's tunable fields changed."
                 + _met_sentence(diagnoses) + _compensated_met_sentence(compensated))
    return lines


def _compensated_met_sentence(compensated) -> str:
    """Where goal 2 is met under the compensated presets: by each compared law that meets it
    on every arm under every one of them."""
    if not compensated:
        return ""
    laws = []
    for law in COMPARED_LAWS:
        worst = [_worst_tracking(d, law) for d in compensated]
        if all(w is not None and w <= GOAL_TRACKING for w in worst):
            laws.append(f"{law} meets it on every arm under both (at most "
                        f"{fmt(100 * max(worst), 3)} %)")
    return (" Under the presets that compensate the velocity's lag, " + "; ".join(laws)
            + ".") if laws else ""


def _worst_tracking(document: dict, law: str) -> float | None:
    """The worst joint's implied-curve error of `law` in the hour's last window (goal 2);
    None where the law did not run or no joint reported one."""
    return max((x for x in warmup_soak.goals(document, law).get("tracking_relative_last") or []
                if x is not None), default=None)


def _met_sentence(diagnoses) -> str:
    """Where goal 2 is met: the warm-up hour with the friction alone, good sensing, the lag
    compensated (each arm's diagnosis's row), if it is met on every arm."""
    rows = [_named(d, FRICTION_ALONE, "warmup") for d in diagnoses]
    if not rows or any(r is None or _within(r) != "within" for r in rows):
        return ""
    arms = " and ".join(f"the {d['robot']}" for d in diagnoses)
    out = (f" It is met, on every joint of {arms} (at most {fmt(100 * _worst(rows), 2)} %), "
           "over the same hour without the payload under good sensing with the velocity's "
           "lag compensated")
    events = [_named(d, EVERY_OPTION_HOUR.format(sensing="good"), "warmup") for d in diagnoses]
    if all(r is not None and _within(r) == "within" for r in events):
        out += (f", and with the payload's events (at most {fmt(100 * _worst(events), 2)} %) "
                "when the law also knows the events' times and takes the filter's signals "
                "linear and the friction's information slower (none of these is the default "
                "yet)")
    return out + (". Under coarse sensing it is not met (the last findings below; for "
                  "presets that compensate the velocity's lag, the next section).")


def _worst(rows) -> float:
    return max(max(x for x in r["relative"] if x is not None) for r in rows)


def _joints(values, digits: int = 2) -> str:
    return ", ".join("-" if x is None else fmt(x, digits) for x in values)


def _payload_cell(row: dict) -> str:
    """m^/m - 1, I^/I - 1 at a case's end; "-" without a constant payload (or an older
    diagnosis, which did not record it)."""
    error = row.get("payload_end")
    return "-" if error is None else _joints(error, 2)


def _named(document: dict, name: str, rows: str = "cases") -> dict | None:
    """The case or warm-up row called exactly `name`, or None (an older diagnosis)."""
    table = document["cases"] if rows == "cases" else document.get("warmup", {}).get("rows", [])
    return next((c for c in table if c["name"] == name), None)


def _case(document: dict, start: str) -> dict:
    """The case named `start`, else the first whose name starts with it."""
    return _named(document, start) or \
        next(c for c in document["cases"] if c["name"].startswith(start))


def _diagnosis_lines(d: dict) -> list[str]:
    """One arm's diagnosis (apfc.studies.friction_tracking_diagnosis): the cases, the
    model's floor, the relay's share at cruise, and what they show."""
    robot, minutes = d["robot"], fmt(d["minutes"])
    lines = [f"### {robot}", "", f"`{COMMAND_DIAGNOSIS.format(robot=robot)}`. The recommended "
             f"law without a payload, its friction constant at the warm state, {minutes} "
             "simulated minutes per case on the soak's loop (its sensing presets and torque "
             "limits, no payload events); the friction-tracking error over the last "
             f"{fmt(d['tail'])} s. Each case changes one thing against the one above it or "
             "against the study's loop:", "",
             "| case | implied curve vs true, relative, per joint | E_A (1-s samples) | "
             "saturated share per joint | m̂, Î vs true at the end, relative |",
             "|---|---|---|---|---|"]
    for c in d["cases"]:
        lines.append(f"| {c['name']} | {_joints(c['relative'])} | {fmt(c['E_A_logged'], 3)} | "
                     f"{_joints(c['saturated_share'])} | {_payload_cell(c)} |")
    floor = d["floor"]
    lines += ["", f"The two-line model's own floor over the same speeds: its tangent lines "
              f"(8)-(9) at the law's v_sw give {_joints(floor['tangent_lines'])}; the lines "
              "that fit the static curve best (least squares over one cycle's q_d') give "
              f"{_joints(floor['least_squares'])}.", "",
              "At positive cruise (q_d' ≥ 90 % of the top speed; one full-rate minute, no "
              "torque limits, its second half), the law's terms' mean torques against the "
              "true static friction there [N m, N on joint 3]:", "",
              "| Φ | joint | share of S > 0 | θ̂_FS's line | switching term | −K_S S | true |",
              "|---|---|---|---|---|---|---|"]
    for relay in d["relay"]:
        label = "≥ 3 std of S's noise" if relay["wide_layer"] else "the scenario's"
        for j in range(len(relay["true"])):
            lines.append(f"| {label} ({fmt(relay['Phi'][j], 2)}) | {j + 1} | "
                         f"{fmt(relay['S_positive_share'][j], 2)} | "
                         f"{fmt(relay['theta_FS'][j], 3)} | {fmt(relay['switching'][j], 3)} | "
                         f"{fmt(relay['feedback'][j], 3)} | {fmt(relay['true'][j], 3)} |")
    if "warmup" in d:
        hours = fmt(d["warmup"]["hours"])
        lines += ["", f"The warm-up itself: {hours} h from a cold start, without a payload "
                  "(the no-payload study's loop) and with it and its events (the warm-up "
                  "study's), the implied curve against the true curve of each moment over the "
                  f"last 10 minutes (`--add-warmup --warmup-hours {hours}` on the command "
                  "above):", "",
                  "| case | implied curve vs true, relative, per joint | E_A (1-s samples) | "
                  "m̂, Î vs true at the end, relative |", "|---|---|---|---|"]
        lines += [f"| {r['name']} | {_joints(r['relative'])} | {fmt(r['E_A_logged'], 3)} | "
                  f"{_payload_cell(r)} |" for r in d["warmup"]["rows"]]
    return lines + [""]


def _diagnosis_findings(diagnoses: list[dict]) -> list[str]:
    """What the diagnosis shows, with its numbers (the first arm's, joint 1 for the relay)."""
    d = diagnoses[0]
    study, free = _case(d, "coarse (the study"), _case(d, "coarse, no torque limits")
    wide = _case(d, "coarse, no limits, Phi >= 3 std of")
    off = _case(d, "coarse, no limits, switch")
    ten = _case(d, "coarse, no limits, Phi >= 3 std, composite")
    only = _case(d, "coarse, no limits, tracking")
    exact, ideal = _case(d, "coarse, no limits, exact"), _case(d, "ideal sensing")
    clipped = _case(d, "coarse, Phi >= 3 std of S's noise,")
    relay, cured = d["relay"]
    j = 0
    unloaded = [c for c in d["cases"] if "payload" not in c["name"]]
    above = [k for k, (phi, noise) in enumerate(zip(relay["Phi"], relay["noise_layer"]))
             if phi > noise]  # the joints whose Phi is above their noise
    return [
        "What the diagnosis shows:", "",
        f"- **The robust term is a relay on skewed noise.** Under coarse sensing 3 std of S's "
        f"noise is {_joints(relay['noise_layer'], 2)} per joint against Φ = "
        f"{_joints(relay['Phi'], 2)}: where it is far above Φ, sat(S/Φ) is sign(S). The "
        "backward-difference velocity of a coarse encoder is skewed at a cruise: at joint "
        f"{j + 1}'s top speed the encoder moves {fmt(relay['counts_per_period'][j], 3)} counts "
        "per control period, so the difference is the whole number below in most periods and "
        "the one above in the rest: its mean is the speed, its median below it. At positive "
        f"cruise S > 0 in only {fmt(relay['S_positive_share'][j], 2)} of the samples, and the "
        f"switching term supplies {fmt(relay['switching'][j], 2)} of the "
        f"{fmt(relay['true'][j], 2)} (N m) of friction there; the adaptation sees the mean of "
        "S, not its sign, so θ̂_FS leaves that share out (its line gives "
        f"{fmt(relay['theta_FS'][j], 2)}). The relay's share depends on the speed (through the "
        "fraction of a count per period), so the lines' slopes come out wrong, not only their "
        f"level. With Φ at 3 std of the noise the switching term's mean is "
        f"{fmt(cured['switching'][j], 2)} and θ̂_FS's line {fmt(cured['theta_FS'][j], 2)}. Over "
        f"{fmt(d['minutes'])} minutes without torque limits joint {j + 1} goes from "
        f"{fmt(free['relative'][j], 2)} to {fmt(wide['relative'][j], 2)} (switching term off: "
        f"{fmt(off['relative'][j], 2)})."
        + "".join(f" Joint {k + 1}, whose Φ is above its noise, is within "
                  f"{fmt(max(c['relative'][k] for c in unloaded), 2)} in every case without "
                  "a payload." for k in above)
        + "".join(f" On the {other['robot']} the switching term's mean at positive cruise is "
                  f"{_joints(other['relay'][0]['switching'])} against a true friction of "
                  f"{_joints(other['relay'][0]['true'])}: its sign follows the skew's, which "
                  "depends on the fraction of a count per period." for other in diagnoses[1:]),
        "- **The torque limits clip the noise.** The soak's limits (1.5 × the model-based "
        "peak of an ideal cycle) bind in "
        f"{_joints(study['saturated_share'], 2)} of the samples under coarse sensing; the "
        "clipped command's mean is not the command's, and θ̂_FS, part of the command, takes "
        f"the difference up. Without the limits the joints go from {_joints(study['relative'])} "
        f"to {_joints(free['relative'])}; with Φ ≥ 3 std and the limits, "
        f"{_joints(clipped['relative'])}.",
        "- **What is left grows with the velocity noise.** With neither (no limits, Φ ≥ 3 std) "
        f"joint {j + 1} is {fmt(wide['relative'][j], 2)} off; with the composite weight R × 10: "
        f"{fmt(ten['relative'][j], 2)}; with the tracking term alone: "
        f"{fmt(only['relative'][j], 2)}; with the exact velocity (positions still quantized): "
        f"{fmt(exact['relative'][j], 2)}; under ideal sensing: {fmt(ideal['relative'][j], 2)}. "
        "The less the tracking term −P ξ_FS S (on the noisy S) weighs against the composite "
        "rows (whose φ = F[ξ_FS(q_d')] is noise-free), the closer the lines; how the noise "
        "on S biases the tracking term's equilibrium is not isolated further here.",
        *_remedy_findings(diagnoses)]


def _gain_finding(diagnoses: list[dict]) -> list[str]:
    """How much of the payload events' cost is the least-squares gain's: the same events
    through the gradient gain (the cases added on 2026-12-18; nothing for a diagnosis
    without them)."""
    have = [d for d in diagnoses
            if any(c["name"] == "payload events, ideal sensing, the gradient gain"
                   for c in d["cases"])]
    if not have:
        return []
    parts = []
    for d in have:
        recommended = _case(d, "ideal sensing, the payload and")["relative"]
        gradient = _case(d, "payload events, ideal sensing, the gradient gain")["relative"]
        good = _case(d, "payload events, good sensing, the recommended law")["relative"]
        good_gradient = _case(d, "payload events, good sensing, the gradient gain")["relative"]
        parts.append(f"on the {d['robot']}, ideal sensing, {_joints(gradient)} against the "
                     f"least-squares gain's {_joints(recommended)}; good sensing, "
                     f"{_joints(good_gradient)} against {_joints(good)}")
    return ["- **The least-squares gain carries the events into θ̂_FS.** The same payload "
            "events through the gradient gain (recommended_gradient's form: `composite_gain = "
            "\"gradient\"`, everything else the recommended law's): " + "; ".join(parts)
            + ". One gain shared by the payload, which changes in a step, and the friction, "
            "which drifts over tens of minutes, spreads each event's transient over both; "
            "in these runs the gradient gain spreads less. Neither meets 10 % on every joint "
            "under good sensing."]


def _separation_finding(diagnoses: list[dict]) -> list[str]:
    """The payload events with theta_FS's information forgetting 100 times slower than the
    payload's (recommended_separated; the cases added on 2026-12-18, afternoon)."""
    parts, hours = [], []
    for d in diagnoses:
        slow = _named(d, "payload events, ideal sensing, friction forgetting / 100")
        if slow is None:
            continue
        shared = _case(d, "ideal sensing, the payload and")
        good = _named(d, "payload events, good sensing, the recommended law")
        good_slow = _named(d, "payload events, good sensing, friction forgetting / 100")
        parts.append(f"on the {d['robot']}, ideal sensing, {_joints(slow['relative'])} against "
                     f"{_joints(shared['relative'])} (E_A {fmt(slow['E_A_logged'], 3)} against "
                     f"{fmt(shared['E_A_logged'], 3)}); good sensing, "
                     f"{_joints(good_slow['relative'])} against {_joints(good['relative'])}")
        for sensing in ("coarse", "good"):
            law = _named(d, f"{sensing}, the payload and its events, the recommended law",
                         "warmup")
            separated = _named(d, f"{sensing}, the payload and its events, friction "
                                  "forgetting / 100", "warmup")
            if law and separated:
                hours.append(f"the {d['robot']} under {sensing} sensing "
                             f"{_joints(separated['relative'])} against "
                             f"{_joints(law['relative'])} ({_within(separated)} 10 % on every "
                             "joint)")
    if not parts:
        return []
    return ["- **Time-scale separation takes most of the events' share out.** The payload "
            "steps and the friction drifts over tens of minutes, so the friction's blocks of "
            "the information can forget slower than the payload's (docs/method.md (9.5c), "
            "`composite_friction_forgetting`; here 100 times slower, recommended_separated's "
            "rate): " + "; ".join(parts) + "."
            + (" Over the warm-up hour with the payload's events (the warm-up table above), "
               + "; ".join(hours) + "." if hours else "")
            + " What is left under good sensing is not the events' (next finding). It is not "
            "the default law: it is slower to identify Î after a cold start (the UR5's "
            "two-cycle Î misses the composite goal of 20 %), and without payload events its "
            "tracking is better on some arms and worse on others ([default-law.md]"
            "(default-law.md), \"Time-scale separation\")."]


def _lag_finding(diagnoses: list[dict]) -> list[str]:
    """Good sensing without a payload: the velocity estimate's filter and difference taken
    out one at a time (the cases added on 2026-12-18, afternoon)."""
    parts = []
    for d in diagnoses:
        difference = _named(d, "good, the velocity difference without its filter")
        exact = _named(d, "good, the exact velocity without the filter")
        if difference is None or exact is None:
            continue
        good, ideal = _case(d, "good (the study"), _named(d, "ideal sensing")
        parts.append(f"on the {d['robot']}, {_joints(good['relative'])} with the preset, "
                     f"{_joints(difference['relative'])} without its 200 Hz filter, "
                     f"{_joints(exact['relative'])} with the exact velocity and no filter "
                     f"(ideal sensing: {_joints(ideal['relative'])})")
    if not parts:
        return []
    return ["- **Under good sensing what is left is the velocity estimate's lag.** The good "
            "preset's encoder quantum is below a microradian, so its noise is small; its "
            "velocity estimate lags by half a control period (the backward difference) plus "
            "the filter's 0.8 ms: " + "; ".join(parts) + ". The lag, not the noise, moves the "
            "lines: the exact velocity with the positions still quantized is ideal sensing's "
            "result." + _compensation_sentence(diagnoses)]


FRICTION_ALONE = "good, lag compensated, the recommended law"  # a warm-up row's name
CONSTANT_HELD = "good, lag compensated, the payload constant"  # ... cases' names
CONSTANT_LINEAR = "good, lag compensated, the payload constant, first-order hold"
EVENTS_LINEAR = ("good, the payload and its events, lag compensated, friction forgetting / 100, "
                 "first-order hold")  # ... and the warm-up rows', per sensing
COARSE_LINEAR = EVENTS_LINEAR.replace("good", "coarse", 1)
HOUR_HELD = "good, the payload constant, lag compensated, the recommended law"  # warm-up rows
HOUR_LINEAR = "good, the payload constant, lag compensated, first-order hold"


def _hold_finding(diagnoses: list[dict]) -> list[str]:
    """Good sensing with the lag compensated: the friction alone, the payload constant with
    the composite filter's signals held and linear between samples (docs/method.md (9.3a)),
    and the payload's events (the cases and warm-up rows added in stop 34)."""
    alone, constant, constant_hours, hours = [], [], [], []
    for d in diagnoses:
        row = _named(d, FRICTION_ALONE, "warmup")
        held, linear = _named(d, CONSTANT_HELD), _named(d, CONSTANT_LINEAR)
        if row is None or held is None or linear is None:
            continue
        alone.append(f"the {d['robot']} {_verdict(row)}")
        constant.append(f"on the {d['robot']}, {_joints(held['relative'])} with the signals "
                        f"held (m̂ {_percent(held)} off), {_joints(linear['relative'])} "
                        f"linear between samples (m̂ {_percent(linear)} off; "
                        f"{_within(linear)} 10 % on every joint)")
        hour_held, hour_linear = _named(d, HOUR_HELD, "warmup"), _named(d, HOUR_LINEAR, "warmup")
        if hour_held and hour_linear:
            constant_hours.append(f"the {d['robot']} {_joints(hour_held['relative'])} held, "
                                  f"{_joints(hour_linear['relative'])} linear "
                                  f"({_within(hour_linear)} 10 % on every joint)")
        for name in (EVENTS_LINEAR, COARSE_LINEAR):
            events = _named(d, name, "warmup")
            if events:
                hours.append(_under(d, events["name"].split(",")[0], events))
    if not alone:
        return []
    return ["- **Without the payload's events, goal 2 is met under good sensing with the lag "
            "compensated.** Over the warm-up hour with the friction alone the default law's "
            "implied curve is within 10 % of the true warm curve: " + "; ".join(alone) + ". "
            "With the payload constant (10 minutes, warm friction), what is left on the "
            "SCARA's vertical joint 3 is m̂'s bias from the composite filter, which takes the "
            "state's signals as held over each period (docs/method.md (9.3a), "
            "`composite_signal_hold`), through the collinearity above: "
            + "; ".join(constant) + "."
            + (" Over the warm-up hour with the payload constant: " + "; ".join(constant_hours)
               + "." if constant_hours else "")
            + " With the events every 30 s (the study's loop) the "
            "payload's transients stay in the lines even with the separation, the "
            "compensation and the linear signals together, over the warm-up hour: " + "; ".join(hours)
            + ". Under coarse sensing the relay and the clipping above remain whatever the "
            "payload does. None of the three options is on in the study's presets or the "
            "default law (each would change every published run of that law)."]


RESTARTED_IDEAL = "payload events, ideal sensing, the payload restarted at each event"
EVERY_OPTION = ("payload events, good sensing, lag compensated, every option (separation, "
                "first-order hold, payload restart)")  # a case's name; the warm-up rows':
EVERY_OPTION_HOUR = "{sensing}, the payload and its events, lag compensated, every option"


def _restart_finding(diagnoses: list[dict]) -> list[str]:
    """The payload's events with their times known to the law (composite_payload_restart,
    docs/method.md (9.5d)): the restart alone under ideal sensing, and every option under
    good and coarse sensing, for 10 minutes and over the warm-up hour (stop 34)."""
    alone, every, hours = [], [], []
    for d in diagnoses:
        restarted, both = _named(d, RESTARTED_IDEAL), _named(d, EVERY_OPTION)
        if restarted is None or both is None:
            continue
        events = _case(d, "ideal sensing, the payload and")
        alone.append(f"on the {d['robot']} {_joints(restarted['relative'])} against "
                     f"{_joints(events['relative'])}")
        every.append(f"the {d['robot']} {_verdict(both)}")
        for sensing in ("good", "coarse"):
            row = _named(d, EVERY_OPTION_HOUR.format(sensing=sensing), "warmup")
            if row:
                hours.append(_under(d, sensing, row))
    if not alone:
        return []
    return ["- **With the events' times known, the events' share goes.** A robot program "
            "commands its grasps and releases, so it knows when the payload changes, though not "
            "to what. With `composite_payload_restart = true` (docs/method.md (9.5d)) m̂ and Î "
            "restart their information at each event and the friction keeps its own. Under "
            "ideal sensing the restart alone gives " + "; ".join(alone) + " (the events "
            "without it). With it, the separation and the linear signals, under good sensing "
            "with the lag compensated, over 10 minutes: " + "; ".join(every) + "."
            + (" Over the warm-up hour with the events: " + "; ".join(hours) + "."
               if hours else "")
            + " The law does not learn the new payload from the restart, only when to "
            "relearn it, and a program that does not report its events gets the default "
            "law's behaviour. It is not in the default law yet ([default-law.md]"
            "(default-law.md), \"The payload restarted at known events\")."]


def _percent(row: dict) -> str:
    return f"{fmt(100 * row['payload_end'][0], 2)} %"


def _good_lag() -> float:
    """δ of the good preset's velocity estimate on the paper's SCARA (1 ms period)."""
    from apfc.scenario.shipped import PAPER_SCARA, with_sensing
    from apfc.simulation import velocity_lag

    return float(velocity_lag(with_sensing(PAPER_SCARA, "good"))[0])


def _compensation_sentence(diagnoses: list[dict]) -> str:
    """The lag added back ([sensing] velocity_lag_compensation; the cases added on
    2026-12-18, evening): without a payload, and with the events and the separation."""
    parts, hours = [], []
    for d in diagnoses:
        compensated = _named(d, "good, the velocity's lag compensated")
        if compensated is None:
            continue
        good, ideal = _case(d, "good (the study"), _named(d, "ideal sensing")
        events = _named(d, "payload events, good sensing, lag compensated, friction "
                           "forgetting / 100")
        parts.append(f"on the {d['robot']} {_joints(compensated['relative'])} at an E_A of "
                     f"{fmt(compensated['E_A_logged'], 3)} (the preset's "
                     f"{fmt(good['E_A_logged'], 3)}, ideal sensing's "
                     f"{fmt(ideal['E_A_logged'], 3)}); with the payload's events and the "
                     f"separation, {_joints(events['relative'])}")
        for sensing in ("good", "coarse"):
            row = _named(d, f"{sensing}, the payload and its events, lag compensated, "
                            "friction forgetting / 100", "warmup")
            if row:
                hours.append(_under(d, sensing, row))
    if not parts:
        return (" A law that compensated its own estimate's lag would be a change to the "
                "loop's model, not to a gain; it is not tried here.")
    return (" The lag acts through the feedback: it enters S as δ q'' and −K_S S as an "
            "inertia error of K_S δ per joint (docs/method.md §9.2). Adding it back with the "
            "reference's acceleration, v^ + δ q_d'' (`[sensing] velocity_lag_compensation = "
            f"true`, δ the estimate's own DC group delay, {fmt(1e3 * _good_lag(), 3)} ms here), "
            "gives ideal "
            "sensing's lines and tracking back: " + "; ".join(parts) + "."
            + (" Over the warm-up hour with the events, the separation and the compensation: "
               + "; ".join(hours) + "." if hours else "")
            + " It is an option of the sensing stage, not on in the study's presets: every "
            "controller sees the compensated velocity.")


def _remedy_findings(diagnoses: list[dict]) -> list[str]:
    """The diagnosis's last findings: what is not the cause, the vertical joint, and what
    would meet the goal (the first arm's numbers, then the others' for the remedy)."""
    d = diagnoses[0]
    study, wide = _case(d, "coarse (the study"), _case(d, "coarse, no limits, Phi >= 3 std of")
    ten = _case(d, "coarse, no limits, Phi >= 3 std, composite")
    slow = _case(d, "coarse, no limits, Phi >= 3 std, forgetting")
    combined = _case(d, "coarse, Phi >= 3 std, R x 10")
    events = _case(d, "ideal sensing, the payload and")
    constant = _case(d, "ideal sensing, the payload constant")
    j = 0
    return [
        "- **Not the cause.** The dead zone: the recommended law has none (only the "
        "dead_zone variants do). The box: the largest |θ̂_FS| of any case is "
        f"{fmt(max(max(c.get('box_use', [0])) for c in d['cases']), 2)} of its face. The "
        f"forgetting: λ_0 / 10 gives joint {j + 1} {fmt(slow['relative'][j], 2)} against "
        f"{fmt(wide['relative'][j], 2)}. The metric's weighting of the speeds: the lines that "
        "fit the static curve with the data's own time weights score "
        f"{_joints(d['floor']['least_squares'])} under it. The composite rows' measured "
        "velocity: the tracking term alone does worse than with the rows.",
        "- **The payload's weight and the friction lines are collinear on a vertical "
        "joint.** On the SCARA's joint 3 the payload's weight is m g0 at every q (w_m's static "
        "part D_m,3 = −9.81 m/s² × m, docs/method.md §9.3), and the four intercepts of ξ_FS "
        "sum to 1 at every speed (exactly one μ is 1, (13)): only the inertial part of the rows "
        "(the ramps) tells m from the lines' common intercept. After each payload event the "
        "least-squares gain spreads the change of weight over m̂ and the intercepts, and the "
        "intercepts give it back as m̂ catches up (the warm-up figure's bottom panel)."
        + (f" Measured, under ideal sensing: with the payload constant joint 3 is "
           f"{fmt(constant['relative'][2], 2)} off, with the soak's payload events "
           f"{fmt(events['relative'][2], 2)}." if d["robot"] == "scara" else "")
        + "".join(f" On the {other['robot']} (revolute joints, whose payload torque varies "
                  "with q, so not exactly collinear) the events also cost: "
                  f"{_joints(_case(other, 'ideal sensing, the payload and')['relative'])} "
                  "against "
                  f"{_joints(_case(other, 'ideal sensing, the payload constant')['relative'])} "
                  "with the payload constant." for other in diagnoses[1:]),
        *_gain_finding(diagnoses),
        *_separation_finding(diagnoses),
        *_lag_finding(diagnoses),
        *_hold_finding(diagnoses),
        *_restart_finding(diagnoses),
        "- **What would meet the goal without a payload, and is not in the default law.** "
        "Three changes, each "
        "measured above: Φ at least 3 std of S's noise (the dead-zone rule's width, "
        "apfc.controllers.dead_zone_width), so that the robust term is no relay; a larger "
        "composite weight (R × 10 = 10/K_S, recommended_gradient's), so that the noisy "
        "tracking term weighs less against the noise-free composite rows; and the composite "
        "on the applied torque, with torque headroom over the noise. Without the limits the "
        f"first two give {_joints(ten['relative'])}; with the soak's limits all three give "
        f"{_joints(combined['relative'])}, at an E_A of {fmt(combined['E_A_logged'], 3)} "
        f"against the study's {fmt(study['E_A_logged'], 3)}: closer, not within 10 % on every "
        "joint, and at a cost in tracking. On a vertical joint the lines need an offset that "
        "they cannot share with the payload (for instance m̂ identified from the inertial rows "
        "alone). None of these is in the default law's rule on this branch: they are cases "
        "of the diagnosis, not a new law. The three are fields of "
        "[controllers.adaptive] that a scenario can set for the default law (Phi, "
        "composite_weight, composite_input = \"applied\"; docs/method.md §9.6)."
        + "".join(f" On the {other['robot']} without limits the first two give "
                  f"{_joints(_case(other, 'coarse, no limits, Phi >= 3 std, composite')['relative'])}"
                  f"; with the limits all three give "
                  f"{_joints(_case(other, 'coarse, Phi >= 3 std, R x 10')['relative'])}"
                  f" ({_within(_case(other, 'coarse, Phi >= 3 std, R x 10'))} 10 % on every "
                  "joint, without a payload), at an E_A of "
                  f"{fmt(_case(other, 'coarse, Phi >= 3 std, R x 10')['E_A_logged'], 3)} against "
                  f"the study's {fmt(_case(other, 'coarse (the study')['E_A_logged'], 3)}."
                  for other in diagnoses[1:])
        + "".join(_warmup_finding(other) for other in diagnoses if "warmup" in other), ""]


def _warmup_finding(d: dict) -> str:
    """The warm-up hour, without a payload and with it: the recommended law against the
    three changes."""
    rows = d["warmup"]["rows"]
    out = ""
    for loaded, (pair, how) in enumerate(zip((rows[0:2], rows[2:4]), (
            "without a payload", "with the payload and its events"))):
        if len(pair) < 2:
            continue
        law, changed = pair
        out += (f" Over the {d['robot']}'s warm-up hour {how} (coarse), the three changes "
                f"give {_verdict(changed)} against the recommended law's "
                f"{_joints(law['relative'])}, at an E_A of {fmt(changed['E_A_logged'], 3)} "
                f"against {fmt(law['E_A_logged'], 3)}.")
        if loaded and _within(changed) == "not within":
            out += (" With the payload the changes do not meet the goal: the composite rows, "
                    "weighed 10 × more, move the lines with every change of the payload (on "
                    "a vertical joint through the collinearity above; what they do on the "
                    "revolute joints is not isolated here).")
    return out


def _verdict(row: dict, digits: int = 2) -> str:
    """A row's per-joint errors and whether they meet goal 2."""
    return f"{_joints(row['relative'], digits)} ({_within(row)} 10 % on every joint)"


def _under(d: dict, sensing: str, row: dict) -> str:
    """One arm's row under one sensing, with its verdict."""
    return f"the {d['robot']} under {sensing} sensing {_verdict(row)}"


def _within(case: dict) -> str:
    worst = max(x for x in case["relative"] if x is not None)
    return "within" if worst <= GOAL_TRACKING else "not within"


def _filter_scan_lines(diagnoses: list[dict]) -> list[str]:
    """The coarse velocity filter's scan: per cutoff and arm, the worst joint's implied-curve
    error, E_A and the largest share of clipped samples."""
    scans = [(d["robot"], {r["cutoff"]: r for r in d["filter_scan"]}) for d in diagnoses
             if d.get("filter_scan")]
    if not scans:
        return []
    cutoffs = sorted({c for _, rows in scans for c in rows}, reverse=True)
    lines = ["| velocity filter | " + " | ".join(
        f"{robot}: worst joint, E_A, clipped" for robot, _ in scans) + " |",
        "|---" * (len(scans) + 1) + "|"]
    for cutoff in cutoffs:
        cells = []
        for _, rows in scans:
            r = rows.get(cutoff)
            cells.append("-" if r is None else
                         f"{fmt(_worst([r]), 2)}, {fmt(r['E_A_logged'], 3)}, "
                         f"{fmt(100 * max(r['saturated_share']), 2)} %")
        lines.append(f"| {fmt(cutoff)} Hz | " + " | ".join(cells) + " |")
    return lines


def _laws(documents: list[dict]):
    """COMPARED_LAWS when some document ran a law beside the recommended one, else None
    (the goals table of the recommended law alone)."""
    ran = {r["controller"] for d in documents for r in d["rows"]}
    return COMPARED_LAWS if set(COMPARED_LAWS[1:]) & ran else None


def _drift_rows_sentence(warmup: list[dict]) -> str:
    """How recommended_drift's rows came into the warm-up study's JSON, if they did."""
    if not _laws(warmup):
        return ""
    return (" The rows of recommended_drift (the section \"Sensing whose velocity estimate is "
            "compensated\") were added with `" + "` and `".join(
                COMMAND_WARMUP_DRIFT.format(robot=r) for r in ("scara", "panda"))
            + f"`, then `{COMMAND_WARMUP_DRIFT_MERGE}`; the feedforward's rows, run again for "
            "the goals, came out the same.")


def _plain_sensing(sensing: str) -> str:
    return sensing.removesuffix("_compensated")


def _compensation_findings(compensated: list[dict], warmup: list[dict]) -> list[str]:
    """Each controller's hour under the compensated preset against the plain preset (the
    warm-up table above, the same loop), and the goals of each law."""
    plain = {(d["robot"], d["sensing"]): d for d in warmup}
    lines = ["What these runs show:", ""]
    for d in compensated:
        base = plain.get((d["robot"], _plain_sensing(d["sensing"])))
        if base is None:
            continue
        before = {r["controller"]: r for r in base["rows"] if r["status"] == "ok"}
        ratios = [f"{LABELS.get(r['controller'], r['controller'])} "
                  f"{fmt(r['E_A_mean'] / before[r['controller']]['E_A_mean'], 3)}"
                  for r in d["rows"] if r["controller"] in before and r["status"] == "ok"]
        if ratios:
            lines.append(f"- **{d['robot']}, {d['sensing']} against {base['sensing']}:** "
                         "the hour's mean E_A, compensated over plain (runs that end ok in "
                         "both): " + ", ".join(ratios) + ".")
    for law in COMPARED_LAWS:
        verdicts = [(d, w) for d in compensated if (w := _worst_tracking(d, law)) is not None]
        if verdicts:
            met = [f"the {d['robot']} under {d['sensing']} ({fmt(100 * w, 3)} %)"
                   for d, w in verdicts if w <= GOAL_TRACKING]
            missed = [f"the {d['robot']} under {d['sensing']} ({fmt(100 * w, 3)} %)"
                      for d, w in verdicts if w > GOAL_TRACKING]
            lines.append(f"- **Goal 2, {LABELS.get(law, law)}:** the worst joint's implied "
                         "curve in the last 10 minutes is within 10 % on "
                         + (", ".join(met) if met else "no arm")
                         + ("; not within on " + ", ".join(missed) if missed else "") + ".")
    return lines + ["- **The presets are not neutral.** The baselines' errors are their lag "
                    "and model error, tens of times the adaptive law's, and the velocity's "
                    "noise is a small part of them; the adaptive law's error is small enough "
                    "for that noise to be most of it. The compensation and the slower filter "
                    "are what a user with these encoders would build into any controller; "
                    "the adaptive law is the one that can use them.", ""]


COARSE_50 = "coarse at 50 Hz, lag compensated, the recommended law"  # diagnosis warm-up rows
COARSE_50_EVERY = "coarse at 50 Hz, the payload and its events, lag compensated, every option"
# The changes tried on top of every option (recommended_drift's fields until stop 38, before
# the event gate: friction_tracking_diagnosis.EVERY_OPTION), as the rows' suffix
# in the diagnosis, each under both compensated presets where it ran
COARSE_50_TRIES = (("the payload's information forgetting λ_0/3",
                    ", the payload's forgetting lambda_0 / 3"),
                   ("Φ ≥ 3 std of S's noise", ", Phi >= 3 std"),
                   # stop 36: docs/method.md §9.5, (9.3b)
                   ("the event gate (`composite_event_gate`)", ", the event gate"),
                   ("the event gate, the second-order filter ((9.3b), `composite_filter`)",
                    ", the event gate, the second-order filter"),
                   ("the event gate, the second-order filter at T_f = 0.03 s",
                    ", the event gate, the second-order filter at T_f = 0.03 s"),
                   ("the event gate, rows above v_sw", ", the event gate, rows above v_sw"),
                   ("rows above the velocity's noise", ", rows above the velocity's noise"),
                   ("the event gate, rows above the velocity's noise",
                    ", the event gate, rows above the velocity's noise"),
                   # stop 37: docs/method.md (9.5e)
                   ("the instrument (`composite_regression = \"instrument\"`)", ", the instrument"),
                   ("W and y on the reference (`composite_regression = \"desired\"`)",
                    ", the desired state"),
                   ("the instrument, the event gate, rows above the velocity's noise",
                    ", the instrument, the event gate, rows above the velocity's noise"),
                   # ... and the sensing's lag compensated to second order (§9.2)
                   ("the lag compensation of second order (`velocity_lag_order = 2`)",
                    ", the lag compensation of second order"),
                   ("the lag compensation of second order, the event gate",
                    ", the lag compensation of second order, the event gate"),
                   ("the lag compensation of second order, the instrument",
                    ", the lag compensation of second order, the instrument"),
                   ("the lag compensation of second order, the instrument, the event gate",
                    ", the lag compensation of second order, the instrument, the event gate"),
                   # stop 38: recommended_drift's fields now, under the presets now
                   ("the lag compensation of second order, the event gate, Φ ≥ 3 std of S's "
                    "noise (recommended_drift)", ", the lag compensation of second order, the "
                    "event gate, Phi >= 3 std"))
GOOD_EVERY = "good, the payload and its events, lag compensated, every option"
# The diagnosis's warm-up rows with the payload constant, under each composite filter
COARSE_50_CONSTANT = "coarse at 50 Hz, the payload constant, lag compensated, every option"
SECOND_ORDER_SUFFIX = ", the second-order filter"
GOOD_CONSTANT_HOLD = "good, the payload constant, lag compensated, first-order hold"
# ... and under each state the regression reads ((9.5e); stop 37)
REGRESSION_SUFFIXES = ((", the instrument", "with the instrument"),
                       (", the desired state", "with W and y on the reference"))


def _worst_cell(row: dict | None) -> str:
    """The worst joint's error and its number, in bold where goal 2 is met; "" without it."""
    if row is None:
        return ""
    values = [x if x is not None else -1.0 for x in row["relative"]]
    joint = values.index(max(values))
    # a fourth digit where three would print the goal itself (0.1004 is not within 10 %)
    digits = 4 if fmt(values[joint], 3) == fmt(GOAL_TRACKING, 3) else 3
    cell = f"{fmt(values[joint], digits)} (joint {joint + 1})"
    return f"**{cell}**" if _within(row) == "within" else cell


def _rule_speeds() -> tuple[str, str, str, str]:
    """The speeds of the diagnosis's two row rules on the SCARA, from its scenario: the law's
    v_sw, and 3 std of the velocity estimate's noise under each compensated preset's sensing
    fields (on a revolute and on the prismatic joint under coarse, a revolute under good)."""
    from apfc import controllers
    from apfc.controllers.variants import prismatic_joints
    from apfc.studies import friction_tracking_diagnosis as diagnosis

    scara = diagnosis.warm_arm("scara", payload=True)
    slide = prismatic_joints(scara).index(True)
    n = len(prismatic_joints(scara))
    v_sw = controllers.per_joint_rows(scara.controllers.adaptive.v_sw, n, 2, "v_sw").min()
    coarse = diagnosis.noise_layer(scara, "coarse", diagnosis.COARSE_COMPENSATED, on_S=False)
    good = diagnosis.noise_layer(scara, "good", diagnosis.LAG_COMPENSATED, on_S=False)
    turn = 0 if slide != 0 else 1
    return (fmt(v_sw, 2), f"{fmt(coarse[turn], 2)} rad/s", f"{fmt(1e3 * coarse[slide], 2)} mm/s",
            f"{fmt(1e3 * good[turn], 2)} mrad/s")


def _layer_widening(robots=("scara", "panda")) -> str:
    """recommended_drift's layer rule "Φ ≥ 3 std of S's noise" on each arm's scenario: under
    each compensated preset, the joints whose Φ the variant widens, from what to what."""
    from apfc import controllers
    from apfc.studies import friction_tracking_diagnosis as diagnosis
    from apfc.studies import soak

    parts = []
    for robot in robots:
        arm = diagnosis.warm_arm(robot, payload=True)
        n = arm.build().robot.nv
        Phi = controllers.per_joint(arm.controllers.adaptive.Phi, n, "Phi")
        for preset in ("coarse_compensated", "good_compensated"):
            layer = soak.variant_modifications(arm, "recommended_drift", preset)["Phi"]
            wider = [j for j in range(n) if layer[j] > Phi[j]]
            parts.append(f"the {robot}'s under {preset}: " + (", ".join(
                f"joint {j + 1} from {fmt(Phi[j], 2)} to {fmt(layer[j], 2)}" for j in wider)
                or "none"))
    return "; ".join(parts)


def _coarse_left_finding(diagnoses: list[dict]) -> list[str]:
    """What is left through the payload's events: the diagnosis's warm-up rows of the
    recommended law without a payload, and a table of every option (recommended_drift's
    fields until stop 38) with each change of COARSE_50_TRIES on top, per arm under both
    compensated presets; which changes meet goal 2 on every arm, the good preset's span, and
    the findings on the payload's regressors."""
    arms = [d for d in diagnoses if _named(d, COARSE_50, "warmup")
            and _named(d, COARSE_50_EVERY, "warmup")]
    if not arms:
        return []
    alone = "; ".join(
        f"the {d['robot']}'s worst joint {fmt(_worst([_named(d, COARSE_50, 'warmup')]), 3)}"
        for d in arms)
    tries = (("nothing", ""), *COARSE_50_TRIES)
    header = "| added to every option | " + " | ".join(
        f"{d['robot']}, {preset}" for d in arms for preset in ("good_compensated",
                                                              "coarse_compensated")) + " |"
    table = [header, "|---|" + "---|" * (2 * len(arms))]
    met_coarse, met_both = [], []
    for words, suffix in tries:
        cells, coarse_ok, both_ok = [], True, True
        for d in arms:
            good = _named(d, GOOD_EVERY + suffix, "warmup")
            coarse = _named(d, COARSE_50_EVERY + suffix, "warmup")
            cells += [_worst_cell(good), _worst_cell(coarse)]
            coarse_ok &= coarse is not None and _within(coarse) == "within"
            both_ok &= coarse_ok and good is not None and _within(good) == "within"
        if any(cells):
            table.append(f"| {words} | " + " | ".join(cells) + " |")
            if coarse_ok:
                met_coarse.append(words)
            if both_ok:
                met_both.append(words)
    spans = []
    for d in arms:
        worst = [_worst([row]) for _, suffix in tries
                 if (row := _named(d, GOOD_EVERY + suffix, "warmup"))]
        if len(worst) > 1:
            spans.append(f"the {d['robot']}'s {fmt(min(worst), 3)}–{fmt(max(worst), 3)}")
    lead = ("- **What is left through the payload's events** (the diagnosis's warm-up hours "
            "below, `--add-warmup`). Without a payload, the recommended law under "
            f"coarse_compensated meets goal 2: {alone}. With the soak's payload events, each "
            "row below adds its changes to every option (the separation, the linear "
            "signals and the restart: recommended_drift's fields until 2026-12-18; the last "
            "row is recommended_drift's now, under the presets as they are now). A cell "
            "is the worst joint's implied-curve error over the last 10 minutes, in bold where "
            "every joint is within 10 %; empty where the row was not run:")
    close = ("Under coarse_compensated, " + (
        "no change meets the goal on every arm" if not met_coarse else
        "the goal is met on every arm with " + "; with ".join(met_coarse)) + ". Under both "
        "presets on every arm, " + ("no row meets it" if not met_both else
                                    "it is met with " + "; with ".join(met_both)) + ".")
    if spans:
        close += (" Under good_compensated the worst joint spans " + " and ".join(spans)
                  + " over the rows: small changes of the law move the SCARA's vertical joint "
                  "across the goal's 10 %, because its lines follow m̂ (below).")
    v_sw, coarse, prismatic, good = _rule_speeds()
    close += (" The rows' rules: \"rows above v_sw\", each joint's prediction rows off until "
              f"it has held above the law's v_sw ({v_sw}) for 3 T_f (`composite_min_speed`); "
              "\"rows above the velocity's noise\", the same above 3 std of the velocity "
              f"estimate's noise ({coarse}, and {prismatic} on the SCARA's prismatic joint, "
              f"under coarse_compensated; {good} under good_compensated). The joints whose "
              f"Φ the rule \"Φ ≥ 3 std of S's noise\" widens: {_layer_widening()}.")
    return [lead, "", *table, "", close, "", *_filter_order_finding(diagnoses),
            *_regression_finding(diagnoses), *_lag_and_noise_finding(diagnoses)]


def _filter_order_finding(diagnoses: list[dict]) -> list[str]:
    """The composite filter's order under coarse_compensated, from the diagnosis's warm-up
    rows with the payload constant: m^, I^ at the end, and the SCARA's vertical joint."""
    parts, vertical = [], []
    for d in diagnoses:
        first = _named(d, COARSE_50_CONSTANT, "warmup")
        second = _named(d, COARSE_50_CONSTANT + SECOND_ORDER_SUFFIX, "warmup")
        if not (first and second and first.get("payload_end") and second.get("payload_end")):
            continue
        parts.append(f"on the {d['robot']}, m̂ and Î end {_signed_percents(first)} off with "
                     f"the first-order filter and {_signed_percents(second)} with the "
                     "second-order one, E_A "
                     f"{fmt(second['E_A_logged'] / first['E_A_logged'], 2)}× the first's")
        if d["robot"] == "scara":
            vertical.append((first["relative"][2], second["relative"][2]))
    if not parts:
        return []
    text = ("- **The velocity's noise in the payload's regressors** (the diagnosis's "
            "warm-up hours with the payload constant, under coarse_compensated). The "
            "first-order filter's F[ṗ] = (p − F[p])/T_f passes the measured velocity's noise "
            "into W and y at 1/T_f, and least squares on noisy regressors comes out biased; "
            "the second-order filter (docs/method.md (9.3b)) rolls the noise off: "
            + "; ".join(parts) + ".")
    if vertical:
        first, second = vertical[0]
        text += (" The SCARA's vertical joint 3, whose lines' common intercept is collinear "
                 f"with the payload's weight, follows m̂: {fmt(first, 2)} against "
                 f"{fmt(second, 2)}. It is that sensitive because 1 % of the 2.34 kg payload "
                 "weighs 0.23 N there, about 7 % of the joint's warm static friction (about "
                 "3 N): the joint's lines are within 10 % only while m̂'s bias from the other "
                 "joints' inertial rows stays near 1 %. Through the events, the second-order "
                 "filter leaves that joint's lines further off (the rows above), so it is not "
                 "in recommended_drift.")
    return [text, ""]


def _regression_finding(diagnoses: list[dict]) -> list[str]:
    """The regression on the reference under coarse_compensated ((9.5e)): the payload
    constant rows' m^, I^ and the SCARA's joint 3, under each of REGRESSION_SUFFIXES."""
    parts, vertical = [], []
    for d in diagnoses:
        rows = _constant_rows(d, REGRESSION_SUFFIXES)
        if not rows:
            continue
        parts.append(_payload_part(d, rows))
        if d["robot"] == "scara":
            vertical += [f"{fmt(row['relative'][2], 2)} {words}" for words, row in rows]
    if not parts:
        return []
    text = ("- **The regression on the reference** (docs/method.md (9.5e); the same hours "
            "with the payload constant). The reference is an instrument free of the measured "
            "velocity's noise, and with W and y on it no sensed velocity reaches the "
            "regression at all: " + "; ".join(parts) + ".")
    scara = next((d for d in diagnoses if d["robot"] == "scara"), None)
    good = scara and _named(scara, GOOD_CONSTANT_HOLD, "warmup")
    if vertical and good and good.get("payload_end"):
        text += (" Either removes most of the first-order filter's bias, and the SCARA's "
                 "joint 3 is then " + " and ".join(vertical) + ", against "
                 f"{fmt(good['relative'][2], 2)} under good_compensated (m̂ "
                 f"{fmt(100 * good['payload_end'][0], 2, signed=True)} %, the linear signals "
                 "alone): its lines follow an m̂ that, with no sensed velocity in the "
                 "regression, still ends further above the payload than under good sensing. "
                 "So what moves that joint under coarse sensing is not the noise in W and y "
                 "but the velocity the feedback sees (the next finding).")
    return [text, ""]


# The instrument's payload-constant rows on the velocity as sensed in four ways (stop 37)
LAG_AND_NOISE = ((", the instrument, the exact velocity", "on the exact velocity"),
                 (", the instrument, the exact velocity through the filter",
                  "on the exact velocity through the 50 Hz filter, its lag compensated"),
                 (", the instrument", "on the coarse estimate"),
                 (", the instrument, the lag compensation of second order",
                  "on the coarse estimate, its lag compensated to second order"))


def _lag_and_noise_finding(diagnoses: list[dict]) -> list[str]:
    """The instrument with the payload constant under LAG_AND_NOISE's four velocities: how
    much of the payload's bias the estimate's lag and its noise each leave."""
    parts = []
    for d in diagnoses:
        rows = _constant_rows(d, LAG_AND_NOISE)
        if len(rows) < 2:
            continue
        parts.append(_payload_part(d, rows, joint_3=d["robot"] == "scara"))
    if not parts:
        return []
    return ["- **The estimate's lag and its noise** (the same hours, the instrument, the "
            "coarse encoders' positions in every row). With the instrument, the sensed "
            "velocity's noise no longer biases the regression itself; what is left moves with "
            "the velocity the feedback sees: " + "; ".join(parts) + ". Each step away from "
            "the exact velocity adds to m̂'s bias, which the SCARA's joint 3 follows, and the "
            "compensation of second order takes part of it back: the first-order one leaves "
            "the estimate's term δ₂ q⁽³⁾ in the feedback (docs/method.md §9.2, 4c), which "
            "drives the arm along the reference's jerk.", ""]


def _constant_rows(d: dict, suffixes) -> list[tuple[str, dict]]:
    """(words, row) of the payload-constant warm-up rows under coarse at 50 Hz that
    `suffixes` ((suffix, words) pairs) name, where the row recorded m^, I^ at its end."""
    return [(words, row) for suffix, words in suffixes
            if (row := _named(d, COARSE_50_CONSTANT + suffix, "warmup")) and row.get("payload_end")]


def _payload_part(d: dict, rows, joint_3: bool = False) -> str:
    """One arm's m^, I^ at the end of each of `rows` (and the SCARA's joint 3 with
    `joint_3`), as a clause of a finding."""
    return f"on the {d['robot']}, m̂ and Î end " + "; ".join(
        f"{_signed_percents(row)} {words}"
        + (f" (joint 3 {fmt(row['relative'][2], 2)})" if joint_3 else "") for words, row in rows)


def _signed_percents(row: dict) -> str:
    return " and ".join(f"{fmt(100 * x, 2, signed=True)} %" for x in row["payload_end"])


def _compensated_section(compensated: list[dict], warmup: list[dict],
                         diagnoses: list[dict]) -> list[str]:
    out = ["## Sensing whose velocity estimate is compensated", "",
           "The two presets above estimate the velocity by a backward difference through a "
           "200 Hz low-pass, and the controllers see that estimate as it is. Two presets of "
           "apfc.scenario.shipped keep the same encoders and compensate the estimate's lag "
           "with the reference's acceleration and its jerk (`velocity_lag_compensation`, "
           "`velocity_lag_order = 2`, docs/method.md §9.2, step 4c; the first order alone "
           "until 2026-12-18): `good_compensated`, and `coarse_compensated`, whose low-pass "
           "is at 50 Hz. "
           "At 200 Hz a 14-bit link encoder's count per period (0.38 rad/s at 1 kHz) reaches "
           "the torque as noise; with the lag compensated, the 50 Hz filter tracks better "
           "than the 200 Hz one (the scan at the end of this section). "
           "Every controller sees the same estimate. `recommended_drift` is the recommended "
           "law with the options that the diagnosis below found for the payload's events: "
           "the friction's information forgetting 100 times slower (docs/method.md (9.5c)), "
           "the filter's signals linear between samples ((9.3a)), m̂, Î restarting their "
           "information at each payload event ((9.5d)), whose time a robot program knows "
           "because it commands the grasp, the prediction rows off while the filter mixes "
           "the old payload with the new (the event gate, §9.5), and a boundary layer Φ no "
           "narrower than 3 std of the noise the sensing puts on S (the dead-zone rule of "
           "§9). The last two came in on 2026-12-18 (the table below, its last row). None "
           "of these is a default. Every "
           "controller's run of the paper's experiment under both presets is in "
           "[results.md](results.md), \"Real sensing, delay and payload events\".", "",
           "`" + "` and `".join(COMMAND_COMPENSATED.format(robot=r) for r in ("scara", "panda"))
           + f"`, then `{COMMAND_COMPENSATED_MERGE}` and `{COMMAND_COMPENSATED_PLOT}`. The "
           "warm-up hour's loop, as above, under the two presets:", "",
           *_goals_lines(compensated, COMPARED_LAWS), "",
           *_compensation_findings(compensated, warmup)[:-1],
           *_coarse_left_finding(diagnoses)[:-1], ""]
    for d in compensated:
        out += [f"### {d['robot']}, {d['sensing']} sensing", "", *_windows_table(d), ""]
    out += ["![warm-up of the SCARA, compensated](img/warmup-compensated-scara.png)", "",
            "![warm-up of the Panda, compensated](img/warmup-compensated-panda.png)", "",
            "![E_A per window, compensated](img/warmup-compensated-windows.png)", ""]
    scan = _filter_scan_lines(diagnoses)
    if scan:
        out += ["### Where the 50 Hz came from", "",
                "`" + "` and `".join(COMMAND_FILTER_SCAN.format(robot=d["robot"])
                                     for d in diagnoses if d.get("filter_scan"))
                + "`. The recommended law on the coarse encoders with the lag compensated "
                "to first order (the preset's compensation when the cutoff was chosen; the "
                "second order came later), "
                "without a payload, its friction constant at the warm state, 10 minutes per "
                "cutoff (the diagnosis's loop below): the worst joint's implied-curve error "
                "over the last 120 s, E_A, and the largest share of samples the torque "
                "limits clipped:", "", *scan, "",
                "50 Hz is the best of the five on both arms, for the recommended law; the "
                "baselines were not asked. Above it the encoder's counts reach the torque, "
                "and the torque limits clip them (the last column). Below it the filter's "
                "delay grows (6.4 ms at 25 Hz, 13 ms at 12 Hz), and the compensation adds it "
                "back only as far as the arm follows the reference's acceleration; that "
                "reading was not isolated.", ""]
    return out


def page(warmup: list[dict], no_events: list[dict], drift_map: list[dict],
         diagnoses: list[dict] = (), compensated: list[dict] = ()) -> str:
    """The page's markdown."""
    out = ["# Friction that drifts: the warm-up soak and the drift map", "",
           "Generated by `python -m apfc.studies.drift_page` from `docs/results/drift/warmup.json`, "
           "`docs/results/drift/warmup-no-payload.json`, `docs/results/drift/drift_map.json` "
           "and `docs/results/drift/diagnosis-*.json`; do not edit by hand.", "",
           "The paper adapts friction because it drifts with temperature, lubricant and wear. "
           "Here the plant's friction warms up as a real joint does (docs/method.md §12: a "
           "first-order joint temperature driven by the friction power; Fc and Fs −20 %, Fv "
           "−50 % at the warm state, τ_th = 20 min), and the adaptive laws are compared with "
           "what a user without adaptation runs: the model-based controller plus feedforward "
           "of the friction identified once, cold (`friction_feedforward`, docs/method.md "
           "§7.1). The friction-tracking error (docs/method.md §7.2) compares the static curve "
           "that the law's θ̂_FS implies with the true curve of the moment, over the speeds "
           "the reference visits.", "",
           "## The warm-up hour", "",
           f"`{COMMAND_WARMUP}`, then `python -m apfc.studies.warmup_soak --plot "
           "docs/results/drift/warmup.json docs/results/drift/warmup-no-payload.json --figures "
           "docs/img`. One simulated hour from a cold start "
           "(20 °C) with the soak's torque limits and payload events (every 30 s the true "
           "payload goes to 0.5×, 1.5×, 0 and back: apfc.studies.soak), per arm and sensing "
           f"preset.{_drift_rows_sentence(warmup)} E_A per 10-minute window [rad, m]:", ""]
    for d in warmup:
        out += [f"### {d['robot']}, {d['sensing']} sensing", "", *_windows_table(d), ""]
    out += ["![warm-up of the SCARA](img/warmup-scara.png)", "",
            "![warm-up of the Panda](img/warmup-panda.png)", "",
            "![E_A per window](img/warmup-windows.png)", "",
            "## The issue's goals, as measured", "", *_goals_lines(warmup, _laws(warmup)), "",
            *_findings(warmup, no_events, diagnoses, compensated), ""]
    if compensated:
        out += _compensated_section(compensated, warmup, list(diagnoses))
    if no_events:
        out += ["## Friction alone: no payload", "",
                f"`{COMMAND_NO_PAYLOAD}`. The feedforward baseline has no payload model (nor "
                "has the model-based controller), so with the payload and its events the "
                "adaptive law's lead over it is mostly the payload's. Without a payload the "
                "comparison is the friction compensation alone:", "", *_goals_lines(no_events),
                ""]
        for d in no_events:
            out += [f"### {d['robot']}, {d['sensing']} sensing, no payload", "",
                    *_windows_table(d), ""]
    if diagnoses:
        out += ["## Why the implied curve misses (goal 2)", ""]
        for d in diagnoses:
            out += _diagnosis_lines(d)
        out += _diagnosis_findings(diagnoses)
    if drift_map:
        out += ["## The drift map", "", f"`{COMMAND_MAP}` (10-minute runs on the SCARA, good "
                "sensing, no payload, τ_th = 2.5 min so that each run warms up; "
                "effect_scale multiplies every temperature coefficient). Each cell: E_A of the "
                "recommended law over E_A of the cold feedforward (below 1: the adaptive law "
                "tracks better), and in brackets the recommended law's friction-tracking "
                "error in the run's last minute (the largest joint's, relative):", "",
                *_map_lines(drift_map), ""]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--warmup", default="docs/results/drift/warmup.json")
    parser.add_argument("--no-payload", default="docs/results/drift/warmup-no-payload.json")
    parser.add_argument("--compensated", default="docs/results/drift/warmup-compensated.json",
                        help="the warm-up under the compensated sensing presets")
    parser.add_argument("--map", default=None, help="the drift map's sweep directory")
    parser.add_argument("--map-json", default="docs/results/drift/drift_map.json")
    parser.add_argument("--diagnosis", nargs="*", default=list(DIAGNOSES),
                        help="the goal-2 diagnosis JSON files (friction_tracking_diagnosis)")
    parser.add_argument("--out", default="docs/drift.md")
    args = parser.parse_args(argv)
    if args.map:
        Path(args.map_json).write_text(json.dumps(map_rows(Path(args.map)), indent=1))
    def load(path):
        return json.loads(Path(path).read_text())["runs"] if Path(path).is_file() else []

    drift_map = json.loads(Path(args.map_json).read_text()) if Path(args.map_json).is_file() \
        else []
    diagnoses = [json.loads(Path(path).read_text()) for path in args.diagnosis
                 if Path(path).is_file()]
    Path(args.out).write_text(page(load(args.warmup), load(args.no_payload), drift_map,
                                   diagnoses, load(args.compensated)))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
