"""The warm-up soak (issue 19, docs/drift.md): friction that drifts, the paper's premise.

An hour from a cold start with docs/method.md §12.2's published warm-up ([friction_thermal]
at its defaults: Fc and Fs -20 %, Fv -50 % at the warm state, tau_th = 20 min) on a shipped
arm, under a sensing preset, with the soak's torque limits and payload events
(apfc.studies.soak). Five controllers:
- PID; the model-based controller;
- friction_feedforward with the cold model (the scenario's [[friction]], which is the
  friction at the start of the run);
- the paper's law (variant "paper") and the recommended law (variant "recommended").
Then, for goal 1, the recommended law once more on constant friction at the warm state (the
parameters the warm-up ended with), and, for goal 2, each adaptive law's friction-tracking
error (docs/method.md §7.2) per 10-minute window against the true curve of that moment.

    apfc soak src/apfc/scenario/shipped/paper_scara.toml --warmup --sensing coarse
    python -m apfc.studies.warmup_soak --robots scara,panda --sensings good,coarse \
        --json docs/results/warmup.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from apfc.scenario import Scenario
from apfc.scenario.friction_drift import PARAMETERS
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import metrics
from apfc.studies import soak

CONTROLLERS = ("pid", "model_based", "friction_feedforward", "paper", "recommended")
ADAPTIVE = ("paper", "recommended")
WARMUP = {"friction_thermal": {}}  # the published warm-up (docs/method.md §12.2)
WINDOW = soak.WINDOW


def warm_scenario(scenario: Scenario, scales: np.ndarray) -> Scenario:
    """The scenario with constant friction at `scales` (4 nv: joint k's Fc, Fs, Fv, vs at
    4k ... 4k+3, both directions), the parameters a warm-up ended with."""
    document = scenario.model_dump(exclude={"source"})
    names = list(scenario.build().robot.joint_names)
    for table in document["friction"]:
        k = names.index(table["joint"])
        for index, parameter in enumerate(PARAMETERS):
            table[parameter] = (np.asarray(table[parameter], float)
                                * scales[4 * k + index]).tolist()
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def true_curve(experiment, history: dict):
    """The true static curve (7) over the run, from the logged scales (docs/method.md §12.4)."""
    scales = history["friction_scales"]
    nominal = {p: np.stack([[getattr(getattr(f.core, side), p) for side in ("positive",
                                                                              "negative")]
                            for f in experiment.friction]) for p in PARAMETERS}  # (nv, 2)
    table = {p: scales[:, index::4][:, :, None] * nominal[p][None]
             for index, p in enumerate(PARAMETERS)}
    return metrics.static_curve_from_parameters(history["t_log"], table["Fc"], table["Fs"],
                                                table["vs"], table["Fv"])


def tracking(result: soak.SoakResult, scenario: Scenario) -> dict | None:
    """The friction-tracking error of an adaptive soak per WINDOW (docs/method.md §7.2),
    against the true curve of each moment; None for a baseline or a diverged run."""
    history = result.history
    if "estimates" not in history or result.diverged_at is not None:
        return None
    experiment = scenario.build()
    n = experiment.robot.nv
    theta = history["estimates"][:, 2:2 + 8 * n].reshape(-1, n, 8)
    cycle = experiment.reference
    cycle = getattr(cycle, "cycle", cycle)
    out = metrics.friction_tracking(history["t"], theta, np.asarray(experiment.v_sw),
                                    true_curve(experiment, history), WINDOW, cycle.v,
                                    cycle.t, reference_period=float(cycle.t[-1]))
    return out


def arm(scenario: Scenario, sensing: str, hours: float, controllers=CONTROLLERS,
        payload_events: bool = True, progress: bool = False) -> dict:
    """The warm-up soak of one arm under one sensing: every controller's row, the warm
    constant-friction run of the recommended law, and the goals' numbers."""
    robot = scenario.name
    tau_max = soak.torque_limits(scenario)
    rows, results = [], {}
    for name in controllers:
        if progress:
            print(f"  {robot} {sensing}: {name}", file=sys.stderr, flush=True)
        result = soak.soak(scenario, name, sensing, hours, tau_max, tables=WARMUP,
                           payload_events=payload_events)
        results[name] = result
        row = result.summary()
        if name in ADAPTIVE:
            variant = soak.variant_scenario(scenario, name, sensing)
            row["friction_tracking"] = tracking(result, variant)
        if "temperature" in result.history:
            row["temperature_end"] = result.history["temperature"][-1].tolist()
            row["friction_scales_end"] = result.history["friction_scales"][-1].tolist()
        rows.append(row)
    document = {"robot": robot, "sensing": sensing, "hours": hours,
                "payload_events": payload_events, "tau_max": tau_max.tolist(), "rows": rows}
    if "recommended" in results and "friction_scales" in results["recommended"].history:
        document["warm_constant"] = warm_reference(scenario, results["recommended"], sensing,
                                                   hours, tau_max, payload_events)
    document["history"] = _history(results)
    return document


def warm_reference(scenario: Scenario, warmup: soak.SoakResult, sensing: str, hours: float,
                   tau_max, payload_events: bool) -> dict:
    """The recommended law on constant friction at the warm state: its E_A per window."""
    warm = warm_scenario(scenario, warmup.history["friction_scales"][-1])
    result = soak.soak(warm, "recommended", sensing, hours, tau_max,
                       payload_events=payload_events)
    return {"window_E_A": result.window_E_A, "status": result.status,
            "scales": warmup.history["friction_scales"][-1].tolist()}


def _history(results: dict) -> dict:
    """A thinned history for the figures: every 30 s, t, the temperatures and scales, and
    each adaptive law's theta^_FS."""
    out = {}
    for name, result in results.items():
        h = result.history
        if "temperature" in h and "temperature" not in out:
            every = slice(None, None, 30)
            out["t"] = h["t_log"][every].tolist()
            out["temperature"] = h["temperature"][every].tolist()
            out["friction_scales"] = h["friction_scales"][every].tolist()
        if "estimates" in h:
            out[f"estimates_{name}"] = h["estimates"][::30].tolist()
            out[f"t_{name}"] = h["t"][::30].tolist()
    return out


def goals(document: dict) -> dict:
    """The issue's goals on one arm and sensing: the recommended law's last-window E_A over
    the warm constant-friction run's, its implied curve's relative error per joint in the
    last window, and the windows after the first where it beats the cold feedforward."""
    rows = {r["controller"]: r for r in document["rows"]}
    out = {}
    rec, ff = rows.get("recommended"), rows.get("friction_feedforward")
    if rec and "warm_constant" in document:
        out["last_window_over_warm"] = (rec["window_E_A"][-1]
                                        / document["warm_constant"]["window_E_A"][-1])
    if rec and rec.get("friction_tracking"):
        out["tracking_relative_last"] = rec["friction_tracking"]["windows"][-1]["relative"]
    if rec and ff:
        out["beats_feedforward"] = [a < b for a, b in zip(rec["window_E_A"][1:],
                                                          ff["window_E_A"][1:])]
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="scara,panda")
    parser.add_argument("--sensings", default="good,coarse")
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--no-payload-events", action="store_true")
    parser.add_argument("--json", default="out/warmup.json")
    args = parser.parse_args(argv)
    documents = []
    for robot in args.robots.split(","):
        for sensing in args.sensings.split(","):
            document = arm(Scenario.from_toml(SCENARIOS[robot]), sensing, args.hours,
                           args.controllers.split(","), not args.no_payload_events,
                           progress=True)
            document["goals"] = goals(document)
            print(robot, sensing, json.dumps(document["goals"]), flush=True)
            documents.append(document)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"runs": documents}, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
