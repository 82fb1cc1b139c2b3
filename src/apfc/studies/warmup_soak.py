"""The warm-up soak (issue 19, docs/drift.md): friction that drifts, the paper's premise.

An hour from a cold start with docs/method.md §12.2's published warm-up ([friction_thermal]
at its defaults: Fc and Fs -20 %, Fv -50 % at the warm state, tau_th = 20 min) on a shipped
arm, under a sensing preset, with the soak's torque limits and payload events
(apfc.studies.soak). Five controllers:
- PID; the model-based controller;
- friction_feedforward with the cold model (the scenario's [[friction]], which is the
  friction at the start of the run);
- the paper's law (variant "paper") and the recommended law (variant "recommended");
--controllers may add any other adaptive variant (recommended_drift, docs/drift.md), and
--sensings takes any preset (good_compensated, coarse_compensated: the velocity's lag
compensated).
Then, for goal 1, each law but the paper's once more on constant friction at the warm state
(the parameters the warm-up ended with), and, for goal 2, each adaptive law's
friction-tracking error (docs/method.md §7.2) per 10-minute window against the true curve
of that moment.

    apfc soak src/apfc/scenario/shipped/paper_scara.toml --warmup --sensing coarse
    python -m apfc.studies.warmup_soak --robots scara,panda --sensings good,coarse \
        --json docs/results/drift/warmup.json
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

from apfc.controllers import variants
from apfc.friction import xi_FS
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.friction_drift import PARAMETERS
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import metrics
from apfc.studies import soak

CONTROLLERS = ("pid", "model_based", "friction_feedforward", "paper", "recommended")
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


def without_payload(scenario: Scenario) -> Scenario:
    """The scenario with no payload (mass and inertia 0)."""
    document = scenario.model_dump(exclude={"source"})
    document["payload"] = {"mass": 0.0, "inertia": 0.0}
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
    constant-friction run of each law but the paper's (goal 1), and the goals' numbers."""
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
        if name in variants.NAMES:
            variant = soak.variant_scenario(scenario, name, sensing)
            row["friction_tracking"] = tracking(result, variant)
        if "temperature" in result.history:
            row["temperature_end"] = result.history["temperature"][-1].tolist()
            row["friction_scales_end"] = result.history["friction_scales"][-1].tolist()
        rows.append(row)
    document = {"robot": robot, "sensing": sensing, "hours": hours,
                "payload_events": payload_events, "tau_max": tau_max.tolist(), "rows": rows}
    for name, result in results.items():  # goal 1 for the recommended law and its variants
        if name in variants.NAMES and name != "paper" and "friction_scales" in result.history:
            set_warm_constant(document, name, warm_reference(
                scenario, result, sensing, hours, tau_max, payload_events, name))
    document["history"] = _history(scenario, sensing, results)
    return document


def warm_reference(scenario: Scenario, warmup: soak.SoakResult, sensing: str, hours: float,
                   tau_max, payload_events: bool, name: str = "recommended") -> dict:
    """The law `name` on constant friction at the warm state: its E_A per window."""
    warm = warm_scenario(scenario, warmup.history["friction_scales"][-1])
    result = soak.soak(warm, name, sensing, hours, tau_max,
                       payload_events=payload_events)
    return {"window_E_A": result.window_E_A, "status": result.status,
            "scales": warmup.history["friction_scales"][-1].tolist()}


HISTORY_EVERY = 5  # logged seconds between the history's samples (the events come every 30 s)


def _history(scenario: Scenario, sensing: str, results: dict) -> dict:
    """A thinned history for the figures, every HISTORY_EVERY s: t, the temperatures and
    scales, and for each adaptive law the static friction its theta^_FS implies at one
    visited speed per joint, with the true one there (implied_and_true)."""
    out = {}
    every = slice(None, None, HISTORY_EVERY)
    for name, result in results.items():
        h = result.history
        if "temperature" in h and "temperature" not in out:
            out["t"] = h["t_log"][every].tolist()
            out["temperature"] = h["temperature"][every].tolist()
            out["friction_scales"] = h["friction_scales"][every].tolist()
        if "estimates" in h and "friction_scales" in h and result.diverged_at is None:
            curves = implied_and_true(scenario, sensing, name, h["t"][every],
                                      h["estimates"][every], h["t_log"], h["friction_scales"])
            out["speed"] = curves["speed"]
            out["true"] = curves["true"].tolist()
            out[f"implied_{name}"] = curves["implied"].tolist()
    return out


def warm_runs(document: dict) -> dict:
    """Every law's warm constant-friction run in a warm-up document, the recommended law's
    first (None when it has none): the first studies kept it under "warm_constant", and
    the other laws' are under "warm_constants"."""
    return {"recommended": document.get("warm_constant"), **document.get("warm_constants", {})}


def set_warm_constant(document: dict, law: str, run: dict) -> None:
    """Store `law`'s warm constant-friction run where warm_runs reads it."""
    if law == "recommended":
        document["warm_constant"] = run
    else:
        document.setdefault("warm_constants", {})[law] = run


def warm_constant(document: dict, law: str = "recommended") -> dict | None:
    """The warm constant-friction run of `law` in a warm-up document, if it has one."""
    return warm_runs(document).get(law)


def goal_lines(document: dict, prefix: str = "") -> list[str]:
    """The printed goals of one arm and sensing: the recommended law's ("goals: {...}"),
    then each other adaptive law's that ran ("goals, LAW: {...}"), after `prefix`."""
    return [f"{prefix}goals{'' if law == 'recommended' else ', ' + law}: "
            + json.dumps(goals(document, law)) for law in warm_runs(document)]


def goals(document: dict, law: str = "recommended") -> dict:
    """The issue's goals on one arm and sensing for `law` (the recommended law unless
    given): its last-window E_A over the warm constant-friction run's, its implied curve's
    relative error per joint in the last window, and the windows after the first where it
    beats the cold feedforward."""
    rows = {r["controller"]: r for r in document["rows"]}
    out = {}
    rec, ff = rows.get(law), rows.get("friction_feedforward")
    warm = warm_constant(document, law)
    if rec and warm:
        out["last_window_over_warm"] = rec["window_E_A"][-1] / warm["window_E_A"][-1]
    if rec and rec.get("friction_tracking"):
        out["tracking_relative_last"] = rec["friction_tracking"]["windows"][-1]["relative"]
    if rec and ff:
        out["beats_feedforward"] = [a < b for a, b in zip(rec["window_E_A"][1:],
                                                          ff["window_E_A"][1:])]
    return out


LABELS = {"pid": "PID", "model_based": "model-based",
          "friction_feedforward": "friction feedforward (cold model)",
          "paper": "paper's law", "recommended": "recommended law",
          "recommended_drift": ("recommended_drift (separation, linear signals, restart, event gate, "
                                "layer over the noise)")}
STYLE = {"recommended": {"color": "tab:red", "lw": 2.6, "zorder": 5},
         "recommended_drift": {"color": "tab:purple", "lw": 2.6, "zorder": 6},
         "paper": {"color": "tab:blue", "lw": 1.2},
         "friction_feedforward": {"color": "tab:green", "lw": 1.6, "ls": "--"},
         "model_based": {"color": "0.45", "lw": 1.0, "ls": ":"},
         "pid": {"color": "0.2", "lw": 1.0, "ls": "-."}}


def implied_and_true(scenario: Scenario, sensing: str, name: str, t, estimates, t_truth,
                     scales) -> dict:
    """Per joint, at a speed the reference visits (the 75th percentile of its positive
    speeds), the static friction that the law's theta^_FS implies ((12), with its v_sw) at
    the instants t, and the true one there ((7), from the logged scales)."""
    experiment = soak.variant_scenario(scenario, name, sensing).build()
    n = experiment.robot.nv
    cycle = getattr(experiment.reference, "cycle", experiment.reference)
    speeds = [float(np.percentile(cycle.v[cycle.v[:, k] > 0, k], 75)) for k in range(n)]
    curve = true_curve(experiment, {"t_log": np.asarray(t_truth),
                                    "friction_scales": np.asarray(scales)})
    theta = np.asarray(estimates)[:, 2:2 + 8 * n].reshape(-1, n, 8)
    v_sw = np.asarray(experiment.v_sw)
    out = {"speed": speeds, "implied": np.zeros((len(t), n)), "true": np.zeros((len(t), n))}
    for k in range(n):
        xi = xi_FS(np.array([speeds[k]]), tuple(v_sw[k]))[0]
        out["implied"][:, k] = theta[:, k] @ xi
        out["true"][:, k] = [float(curve(time, k, np.array([speeds[k]]))[0]) for time in t]
    return out


def plot(documents: list[dict], out: Path, prefix: str = "warmup",
         law: str = "recommended") -> list[Path]:
    """Two figures, PREFIX-ARM.png and PREFIX-windows.png: (1) per arm, the joints'
    temperature, the true Fc and Fv scales, and `law`'s implied static friction against the
    true one over the hour (one sensing: the coarsest one present); (2) E_A per 10-minute
    window per controller, one panel per arm and sensing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from apfc import figures

    written = _plot_arms(documents, out, plt, figures, prefix, law)
    if documents:
        written += _plot_windows(documents, out, plt, figures, prefix)
    return written


def _plot_arms(documents: list[dict], out: Path, plt, figures, prefix: str,
               law: str) -> list[Path]:
    """Per arm: temperatures, true Fc/Fv scales, implied against true static friction."""
    written = []
    by_arm: dict = {}
    for d in documents:
        if d["payload_events"]:
            by_arm.setdefault(d["robot"], {})[d["sensing"]] = d
    for robot, runs in by_arm.items():
        d = next((runs[k] for k in sorted(runs) if k.startswith("coarse")),
                 next(iter(runs.values())))
        if "t" not in d["history"]:
            continue
        t = np.asarray(d["history"]["t"]) / 60.0
        temperature, scales = (np.asarray(d["history"][k]) for k in ("temperature",
                                                                      "friction_scales"))
        n = temperature.shape[1]
        fig, axes = plt.subplots(3, 1, figsize=(8.5, 9), sharex=True)
        for k in range(n):
            axes[0].plot(t, temperature[:, k], lw=1.2, label=f"joint {k + 1}")
            axes[1].plot(t, scales[:, 4 * k], color=f"C{k}", lw=1.2)
            axes[1].plot(t, scales[:, 4 * k + 2], color=f"C{k}", lw=1.2, ls="--")
        axes[0].set_ylabel("joint temperature [°C]")
        axes[0].legend(fontsize=7, ncol=4)
        axes[1].set_ylabel("true parameter / cold value")
        axes[1].text(0.99, 0.95, "solid: Fc   dashed: Fv", transform=axes[1].transAxes,
                     ha="right", va="top", fontsize=8)
        if f"implied_{law}" in d["history"]:
            true, implied = (np.asarray(d["history"][k]) for k in ("true", f"implied_{law}"))
            for k in range(n):
                axes[2].plot(t, true[:, k], color=f"C{k}", lw=1.0, ls="--")
                axes[2].plot(t, implied[:, k], color=f"C{k}", lw=1.6)
            whose = "the recommended law's" if law == "recommended" else f"{law}'s"
            axes[2].text(0.99, 0.95, f"thick: implied by {whose} θ^_FS   "
                         "dashed: true", transform=axes[2].transAxes, ha="right", va="top",
                         fontsize=8)
            axes[2].set_ylabel("static friction at a visited speed\n[N m, N on a prismatic joint]")
        axes[2].set_xlabel("time [min]")
        axes[0].set_title(f"{robot}: the published warm-up from a cold start "
                          f"({d['sensing']} sensing)")
        fig.tight_layout()
        written += figures.save(fig, out / f"{prefix}-{robot}", formats=("png",))
    return written


def _plot_windows(runs: list[dict], out: Path, plt, figures, prefix: str) -> list[Path]:
    """E_A per 10-minute window per controller, one panel per arm and sensing."""
    written = []
    if runs:
        columns = min(3, len(runs))
        lines = -(-len(runs) // columns)
        fig, axes = plt.subplots(lines, columns, figsize=(4.0 * columns, 3.3 * lines + 0.6),
                                 squeeze=False)
        for ax in axes.flat[len(runs):]:
            ax.set_visible(False)
        for ax, d in zip(axes.flat, runs):
            kept = [r for r in d["rows"] if r["status"] == "ok"]
            top = 3.0 * max(max(r["window_E_A"]) for r in kept) if kept else None
            off = []
            for row in d["rows"]:
                windows = np.asarray(row["window_E_A"])
                label = LABELS.get(row["controller"], row["controller"])
                if top is not None and windows.max() > top:
                    off.append(f"{label}: {row['status']}, E_A up to {fmt(windows.max(), 2)}")
                    continue
                ax.semilogy(10 * np.arange(1, windows.size + 1), windows, marker="o", ms=3,
                            label=label, **STYLE.get(row["controller"], {}))
            dashes = itertools.cycle((":", (0, (1, 3)), (0, (3, 3))))
            for (name, warm), ls in zip(warm_runs(d).items(), dashes):
                if warm:
                    warm = np.asarray(warm["window_E_A"])
                    ax.semilogy(10 * np.arange(1, warm.size + 1), warm, color="k", lw=1.0,
                                ls=ls, label=f"{name}, warm friction constant", zorder=7)
            if off:
                ax.text(0.5, 0.5, "off the scale:\n" + "\n".join(off), transform=ax.transAxes,
                        ha="center", va="center", fontsize=7, color="tab:blue")
            events = "" if d["payload_events"] else ", no payload"
            ax.set_title(f"{d['robot']}, {d['sensing']}{events}", fontsize=9)
            ax.set_xlabel("end of the 10-min window [min]")
        for ax in axes[:, 0]:
            ax.set_ylabel("E_A over the window [rad, m]")
        handles = {}
        for ax in axes.flat:
            for h, label in zip(*ax.get_legend_handles_labels()):
                handles.setdefault(label, h)
        fig.legend(handles.values(), handles.keys(), loc="lower center", ncol=3, fontsize=8)
        fig.tight_layout(rect=(0, 0.6 / (3.3 * lines + 0.6) + 0.04, 1, 1))
        written += figures.save(fig, out / f"{prefix}-windows", formats=("png",))
    return written


def _figure_history(history: dict) -> dict:
    """A run's history as docs/results keeps it: only a figure's (the implied curves), every
    10 s, its numbers to 6 digits; {} for a history without implied curves."""
    if not any(k.startswith("implied_") for k in history):
        return {}
    every = 2 if len(history.get("t", [])) > 600 else 1  # 10 s
    return {k: np.round(np.asarray(v, float)[::every], 6 - int(np.log10(max(np.abs(
        np.asarray(v, float)).max(), 1e-300)))).tolist() if k != "speed" else v
        for k, v in history.items() if not k.startswith(("estimates_", "t_"))}


def merge(documents: list[dict]) -> list[dict]:
    """The runs of several warm-up JSON files in one list, compact for docs/results: one
    run per (arm, sensing, payload events); a later run of the same triple replaces the
    rows of the controllers it ran (and the warm reference, the goals) and lends its figure
    history (implied_*: the implied curves) to the first, beside the first's own curves
    when both are on the same instants; the friction tracking keeps its numbers (rms, max,
    relative), not the speed ranges; 30-second estimate histories (an older format) are
    dropped."""
    names = {Scenario.from_toml(path).name: key for key, path in SCENARIOS.items()}
    runs: dict = {}
    for d in documents:
        d["robot"] = names.get(d["robot"], d["robot"])  # a shipped scenario by its key
        d["history"] = _figure_history(d["history"])  # a merged file's is already so
        key = (d["robot"], d["sensing"], d["payload_events"])
        if key not in runs:
            runs[key] = d
            continue
        # a later run of some controllers replaces their rows (and the warm reference)
        first = runs[key]
        later = {r["controller"]: r for r in d["rows"]}
        first["rows"] = [later.pop(r["controller"], r) for r in first["rows"]] + list(later.values())
        for law, warm in warm_runs(d).items():
            if warm:
                set_warm_constant(first, law, warm)
        if d["history"]:
            same_grid = first["history"].get("t") == d["history"].get("t")
            # another law's curves on the same instants join the first's (whose truth,
            # temperatures and scales stay: each run warms by its own friction power);
            # else the later history replaces the first's
            first["history"] = {**first["history"], **{
                k: v for k, v in d["history"].items() if k.startswith("implied_")}} \
                if same_grid else d["history"]
        first["goals"] = goals(first)
    for d in runs.values():
        for row in d["rows"]:
            for window in (row.get("friction_tracking") or {}).get("windows", []):
                window.pop("v_range", None)
    return list(runs.values())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="scara,panda")
    parser.add_argument("--sensings", default="good,coarse")
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    parser.add_argument("--no-payload", action="store_true",
                        help="no payload and no payload events: the friction compensation "
                             "alone (the feedforward baseline has no payload model)")
    parser.add_argument("--json", default="out/warmup.json")
    parser.add_argument("--plot", nargs="+", default=None, metavar="JSON",
                        help="instead, draw the figures of these warm-up JSON files")
    parser.add_argument("--figures", default="docs/img", help="the figures' directory")
    parser.add_argument("--prefix", default="warmup", help="the figures' file names' start")
    parser.add_argument("--law", default="recommended", choices=variants.NAMES,
                        help="the adaptive law whose implied curve the arm figures draw")
    parser.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                        help="instead, merge these warm-up JSON files into --json (merge())")
    args = parser.parse_args(argv)
    if args.merge:
        documents = [run for path in args.merge for run in json.loads(Path(path).read_text())["runs"]]
        Path(args.json).write_text(json.dumps({"runs": merge(documents)}))
        print(f"wrote {args.json}")
        return 0
    if args.plot:
        documents = [run for path in args.plot for run in json.loads(Path(path).read_text())["runs"]]
        for path in plot(documents, Path(args.figures), args.prefix, args.law):
            print(f"wrote {path}")
        return 0
    documents = []
    for robot in args.robots.split(","):
        for sensing in args.sensings.split(","):
            scenario = Scenario.from_toml(SCENARIOS[robot])
            if args.no_payload:
                scenario = without_payload(scenario)
            document = arm(scenario, sensing, args.hours, args.controllers.split(","),
                           not args.no_payload, progress=True)
            document["goals"] = goals(document)
            print("\n".join(goal_lines(document, f"{robot} {sensing} ")), flush=True)
            documents.append(document)
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"runs": documents}, indent=1))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
