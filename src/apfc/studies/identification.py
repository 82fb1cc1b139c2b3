"""The identification round trip of docs/identification.md, on simulated logs with known truth.

    python -m apfc.studies.identification [--robots scara panda ur5] [--sensing coarse good]
        [--out out/identification] [--reuse]
    python -m apfc.studies.identification --table [--out DIR]
    python -m apfc.studies.identification --diagnose DIR/scara_coarse
    python -m apfc.studies.identification --decompose DIR/ur5_good shoulder_lift_joint
    python -m apfc.studies.identification --points DIR/ur5_coarse
    python -m apfc.studies.identification --scaling DIR/panda_coarse panda_joint3

For each robot's shipped scenario and sensing preset it runs the three commands

    apfc excite SCENARIO -o DIR/excite.toml --sensing PRESET
    apfc simulate DIR/excite.toml --controller pid --log DIR/run.mcap --out DIR/sim
    apfc identify DIR/run.mcap --scenario DIR/excite.toml -o DIR/identified.toml \
        --figure DIR/friction.png --json DIR/identified.json
    apfc identify DIR/run.mcap --scenario DIR/excite.toml --fit-offset \
        -o DIR/identified_offset.toml --json DIR/identified_offset.json   (with --fit-offset)

and compares the identified values with the scenario's truth: the relative error of every
friction parameter per joint and direction and of the payload, and how many standard
errors it is. The rows go to DIR/../roundtrip.json (appended per robot and preset).
"""

from __future__ import annotations

import argparse
import glob
import json
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio

from apfc.friction import LuGre, PiecewiseLinearFriction
from apfc.identify import identify, presliding, stribeck
from apfc.identify.fit import conditioned_signals, model_states, run_error, segment_mean
from apfc.identify.prior import SIGMAS
from apfc.logs import read_log
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIOS
from apfc.simulation import simulate

NAMES = ("Fc", "Fs", "vs", "Fv")
GOALS = {"Fc": 0.05, "Fs": 0.10, "vs": 0.25, "Fv": 0.05, "mass": 0.03, "inertia": 0.10}


def apfc(arguments: list[str]) -> None:
    """One `apfc` command in its own process (studies sit below the command line); a
    command that fails stops the study with its command line (its own error is above)."""
    code = subprocess.run([sys.executable, "-m", "apfc.cli", *arguments]).returncode
    if code != 0:
        raise RuntimeError(f"apfc {' '.join(arguments)} exited with {code}")


def excited_log(robot: str, sensing: str, out: Path, reuse: bool,
                excite_options: tuple[str, ...] = ()) -> tuple[Path, Path, Path, dict]:
    """(DIR, DIR/excite.toml, DIR/run.mcap, the two commands' wall times) of the round trip's
    first half, DIR = out/ROBOT_SENSING:

        apfc excite SCENARIO -o DIR/excite.toml --sensing PRESET [excite_options]
        apfc simulate DIR/excite.toml --controller pid --log DIR/run.mcap --out DIR/sim

    `reuse`: an earlier run's files, if both are there, are kept (no times then)."""
    directory = out / f"{robot}_{sensing}"
    directory.mkdir(parents=True, exist_ok=True)
    excite, log = directory / "excite.toml", directory / "run.mcap"
    timing = {}
    if not (reuse and log.exists() and excite.exists()):
        started = time.perf_counter()
        apfc(["excite", str(SCENARIOS[robot]), "-o", str(excite), "--sensing", sensing,
              *excite_options])
        timing["excite_s"] = time.perf_counter() - started
        started = time.perf_counter()
        apfc(["simulate", str(excite), "--controller", "pid", "--log", str(log),
              "--out", str(directory / "sim")])
        timing["simulate_s"] = time.perf_counter() - started
    return directory, excite, log, timing


def round_trip(robot: str, sensing: str, out: Path, reuse: bool = False,
               fit_offset: bool = False) -> dict:
    directory, excite, log, timing = excited_log(robot, sensing, out, reuse)
    started = time.perf_counter()
    apfc(["identify", str(log), "--scenario", str(excite), "-o",
          str(directory / "identified.toml"), "--figure", str(directory / "friction.png"),
          "--json", str(directory / "identified.json")])
    timing["identify_s"] = time.perf_counter() - started
    if fit_offset:
        apfc(["identify", str(log), "--scenario", str(excite), "--fit-offset", "-o",
              str(directory / "identified_offset.toml"), "--json",
              str(directory / "identified_offset.json")])
    identified = json.loads((directory / "identified.json").read_text())
    scenario = Scenario.from_toml(excite)
    summary = compare(scenario, identified, robot, sensing, timing)
    if fit_offset:
        summary["offset_fit"] = compare_offset(
            scenario, json.loads((directory / "identified_offset.json").read_text()))
    summary["tracking"] = tracking_check(robot, identified)
    return summary


def presliding_round_trip(robot: str, sensing: str, out: Path, reuse: bool = False) -> dict:
    """The pre-sliding segment alone (docs/identification.md, "The pre-sliding segment"):

        apfc excite SCENARIO -o DIR/excite.toml --sensing PRESET --presliding-only
        apfc simulate DIR/excite.toml --controller pid --log DIR/run.mcap --out DIR/sim
        apfc identify DIR/run.mcap --scenario DIR/excite.toml --presliding-only \
            -o DIR/identified.toml --json DIR/identified.json

    with the scenario's (true) static friction and payload, and sigma0, sigma1 per joint
    against the truth."""
    directory, excite, log, timing = excited_log(robot, sensing, out, reuse,
                                                  ("--presliding-only",))
    apfc(["identify", str(log), "--scenario", str(excite), "--presliding-only", "-o",
          str(directory / "identified.toml"), "--json", str(directory / "identified.json")])
    identified = json.loads((directory / "identified.json").read_text())
    scenario = Scenario.from_toml(excite)
    rows = []
    for spec, row in zip(scenario.friction, identified["identification"]["presliding"]):
        entry = {"joint": spec.joint, "motion_counts": row.get("motion_counts"),
                 "breakaway_counts": row["counts"], "why": row["why"]}
        for key in ("sigma0", "sigma1"):
            true = getattr(spec, key)
            value, se = row.get(f"{key}_fitted"), row.get(f"{key}_error")
            entry[key] = {"true": true, "fitted": value, "se": se,
                          "identified": row[f"{key}_identified"],
                          "error": value / true - 1 if value is not None else None,
                          "in_se": abs(value - true) / se if value is not None and se and se > 0
                          else None}
        rows.append(entry)
    return {"robot": robot, "sensing": sensing, "log_duration_s": identified["identification"][
        "log_duration"], "joints": rows, "timing": {**timing, "read_s": identified["read_seconds"],
                                                    "fit_s": identified["fit_seconds"],
                                                    "fit_cpu_s": identified["fit_cpu_seconds"]}}


def presliding_markdown(results: list[dict]) -> str:
    """The pre-sliding table of docs/identification.md from presliding.json."""
    lines = ["| robot | sensing | joint | motion, counts | sigma0: error (SE) | SE/value | "
             "sigma1: error (SE) | SE/value | identified |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for x in r["joints"]:
            cells = []
            for key in ("sigma0", "sigma1"):
                e = x[key]
                if e["fitted"] is None:
                    cells += ["not fitted", "-"]
                    continue
                cells += [f"{percent(e['error'], signed=True)} ({fmt(e['in_se'], 2)})",
                          percent(e["se"] / abs(e["fitted"])) if e["se"] and e["se"] > 0 else "-"]
            mark = "/".join(k for k in ("sigma0", "sigma1") if x[k]["identified"]) or "no"
            lines.append(f"| {r['robot']} | {r['sensing']} | {x['joint']} | "
                         f"{fmt(x['motion_counts'], 3) if x['motion_counts'] is not None else '-'} "
                         f"(break-away {fmt(x['breakaway_counts'], 3)}) | " + " | ".join(cells)
                         + f" | {mark} |")
    return "\n".join(lines)


def presliding_decompose(directory: Path, joint: str) -> dict:
    """Where a pre-sliding fit's error comes from, on DIR's log and its simulation (DIR/sim/
    *.npz): sigma0 and sigma1 relative to the truth, fitted (apfc.identify.presliding.fit)
    over the window of DIR/identified.json's segment of `joint` from (a) the log as apfc
    identify processes it, (b) the simulation's true states at the control intervals'
    middles with the raw applied torque (the torque balance without the log's quantization and
    filter), (c) the plant's own q, v and friction torque tau_F at the samples."""
    scenario = Scenario.from_toml(directory / "excite.toml")
    robot = scenario.robot_model()
    j = robot.joint_names.index(joint)
    spec, (m, I) = scenario.friction[j], (scenario.payload.mass, scenario.payload.inertia)
    row = next(r for r in json.loads((directory / "identified.json").read_text())[
        "identification"]["presliding"] if r["joint"] == joint)
    a, b = row["segment"]
    static = [(spec.Fc[d], spec.Fs[d], spec.vs[d], spec.Fv[d]) for d in (0, 1)]
    log = read_log(directory / "run.mcap", robot.joint_names, desired=False)
    sim = np.load(glob.glob(str(directory / "sim" / "*.npz"))[0])

    def model(q, v, acc):
        out = np.empty(len(q))
        for i in range(len(q)):
            Y = robot.regressors(q[i], v[i], v[i], acc[i])
            out[i] = Y.Y_R[j] + m * Y.Y_m[j] + I * Y.Y_I[j]
        return out

    def relative(fit):
        return {"sigma0": fit.sigma0 / spec.sigma0 - 1, "sigma1": fit.sigma1 / spec.sigma1 - 1}

    signals = conditioned_signals(log, presliding.CUTOFF, str(directory))
    states = model_states(signals, True)
    k = np.flatnonzero((signals.t + log.t[0] >= a) & (signals.t + log.t[0] <= b))
    out = {"log": relative(presliding.fit(
        signals.t[k], states[0][k, j], states[1][k, j],
        signals.tau_f[k, j] - model(states[0][k], states[1][k], states[3][k]), static,
        signals.resolution[j]))}
    t = sim["t"]
    dt = float(t[1] - t[0])
    ks = np.flatnonzero((t >= a) & (t <= b) & (np.arange(len(t)) < len(t) - 1))
    q_mid, v_mid = 0.5 * (sim["q"][ks] + sim["q"][ks + 1]), 0.5 * (sim["v"][ks] + sim["v"][ks + 1])
    acc = (sim["v"][ks + 1] - sim["v"][ks]) / dt
    out["true_states_raw_torque"] = relative(presliding.fit(
        t[ks], q_mid[:, j], v_mid[:, j], sim["tau_applied"][ks, j] - model(q_mid, v_mid, acc),
        static, 1e-12))
    out["plant_friction"] = relative(presliding.fit(
        t[ks], sim["q"][ks, j], sim["v"][ks, j], sim["tau_F"][ks, j], static, 1e-12))
    return out


def compare_offset(scenario, identified) -> dict:
    """The payload fitted with its offset (`apfc identify --fit-offset`) against the truth:
    the offset's error per axis (m) and in standard errors (None: not determined by the
    motion), and m, I at the fitted offset."""
    fit = identified["identification"]["payload_offset"]
    true = [float(x) for x in scenario.robot.payload_offset]
    axes = []
    for estimate, se, value in zip(fit["offset"], fit["offset_error"], true):
        axes.append({"true": value, "estimate": estimate, "error": estimate - value,
                     "se": se if se > 0 else None,
                     "in_se": abs(estimate - value) / se if se > 0 else None})
    payload = scenario.payload
    return {"axes": axes, "mass": fit["mass"] / payload.mass - 1,
            "mass_se": abs(fit["mass"] - payload.mass) / fit["mass_error"],
            "inertia": fit["inertia"] / payload.inertia - 1,
            "inertia_se": abs(fit["inertia"] - payload.inertia) / fit["inertia_error"]}


def tracking_check(robot: str, identified: dict) -> dict:
    """Adaptive E_A on the robot's shipped scenario with its friction and payload replaced
    by the identified ones (D_FM by apfc.identify.prior's rule from them, v_sw their
    two-line model's), against the same construction from the true values (standard errors
    0): the scenario built from identification predicts the run within this ratio."""
    path = SCENARIOS[robot]
    base = tomllib.loads(path.read_text())
    errors = {e["joint"]: e for e in identified["identification"]["friction_errors"]}

    def scenario_of(friction_tables, payload, fs_errors):
        document = {**base, "friction": friction_tables, "payload": payload}
        adaptive = dict(base["controllers"]["adaptive"])
        D_FM, v_sw = [], []
        for table in friction_tables:
            se = np.nan_to_num(np.array(fs_errors.get(table["joint"], [0.0, 0.0]), dtype=float),
                               nan=0.0, posinf=0.0)
            D_FM.append(float(np.max(np.array(table["Fs"]) + SIGMAS * se)))
            lugre = LuGre(table["sigma0"], table["sigma1"], tuple(table["Fv"]),
                          tuple(table["Fc"]), tuple(table["Fs"]), tuple(table["vs"]))
            v_sw.append(list(PiecewiseLinearFriction.from_lugre(lugre, table["v_max"]).v_sw))
        K_S = np.broadcast_to(np.array(base["controllers"]["K_S"], dtype=float), (len(D_FM),))
        adaptive.update(D_FM=D_FM, Phi=(2 * np.array(D_FM) / K_S).tolist(), v_sw=v_sw)
        document["controllers"] = {**base["controllers"], "adaptive": adaptive}
        return Scenario.from_dict(document, source=path)

    true_tables = [dict(t) for t in base["friction"]]
    for table in true_tables:
        for key in ("Fc", "Fs", "vs", "Fv", "v_max"):
            table[key] = list(np.broadcast_to(table[key], (2,)).astype(float))
    by_joint = {t["joint"]: t for t in true_tables}
    ident_tables = [{**by_joint[t["joint"]], **{k: t[k] for k in ("Fc", "Fs", "vs", "Fv")}}
                    for t in identified["friction"]]
    fs_errors = {j: e["Fs_error"] for j, e in errors.items()}
    true_run = simulate(scenario_of(true_tables, base["payload"], {}), "adaptive")
    ident_run = simulate(scenario_of(ident_tables, identified["payload"], fs_errors), "adaptive")
    return {"E_A_true": true_run.metrics["E_A"], "E_A_identified": ident_run.metrics["E_A"],
            "ratio": ident_run.metrics["E_A"] / true_run.metrics["E_A"]}


def compare(scenario, identified, robot, sensing, timing) -> dict:
    ident = identified["identification"]
    errors = {e["joint"]: e for e in ident["friction_errors"]}
    rows = []
    for spec, table in zip(scenario.friction, identified["friction"]):
        for d, direction in ((0, "+"), (1, "-")):
            row = {"joint": spec.joint, "direction": direction}
            for name in NAMES:
                true = getattr(spec, name)[d]
                estimate = table[name][d]
                se = errors[spec.joint][f"{name}_error"][d]
                # a value the fit did not identify (no standard error: the prior kept, or
                # on a bound) is no hit, whatever it is
                identified_value = se is not None and np.isfinite(se) and se > 0
                row[name] = estimate / true - 1 if identified_value else float("nan")
                row[f"{name}_se"] = abs(estimate - true) / se if identified_value else None
            rows.append(row)
    payload = identified["payload"]
    summary = {
        "robot": robot, "sensing": sensing, "log_duration_s": ident["log_duration"],
        "mass": payload["mass"] / scenario.payload.mass - 1,
        "mass_se": abs(payload["mass"] - scenario.payload.mass) / ident["mass_error"],
        "inertia": payload["inertia"] / scenario.payload.inertia - 1,
        "inertia_se": abs(payload["inertia"] - scenario.payload.inertia) / ident["inertia_error"],
        "friction": rows, "timing": {**timing, "read_s": identified["read_seconds"],
                                     "fit_s": identified["fit_seconds"]},
        "notes": ident["notes"],
    }
    summary["goals_met"] = {
        name: all(abs(r[name]) <= GOALS[name] for r in rows) for name in NAMES}
    summary["goals_met"]["mass"] = abs(summary["mass"]) <= GOALS["mass"]
    summary["goals_met"]["inertia"] = abs(summary["inertia"]) <= GOALS["inertia"]
    summary["within_3_se"] = all(
        (r[f"{n}_se"] is not None and r[f"{n}_se"] <= 3) for r in rows for n in NAMES) and \
        summary["mass_se"] <= 3 and summary["inertia_se"] <= 3
    return summary


def _median_relative_se(path: Path) -> float:
    document = json.loads(path.read_text())
    ident = document["identification"]
    values = []
    for table, errors in zip(document["friction"], ident["friction_errors"]):
        for name in NAMES:
            for value, se in zip(table[name], errors[f"{name}_error"]):
                values.append(se / abs(value) if np.isfinite(se) and value else np.inf)
    values += [ident["mass_error"] / document["payload"]["mass"],
               ident["inertia_error"] / document["payload"]["inertia"]]
    return float(np.median(values))


def percent(fraction: float, digits: int = 2, signed: bool = False) -> str:
    """A relative error or a share in per cent through fmt: 0.0123 -> "1.2 %"."""
    return fmt(100 * fraction, digits, signed) + " %"


def markdown(results: list[dict], out: Path | None = None) -> str:
    """The tables of docs/identification.md from roundtrip.json."""
    lines = ["| robot | sensing | log s | m | I | max abs error Fc / Fs / vs / Fv | worst "
             "(SE) | within 3 SE | E_A ident./true | read s | fit s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        worst = {n: max(abs(x[n]) if np.isfinite(x[n]) else np.inf for x in r["friction"])
                 for n in NAMES}
        worst_se = max((x[f"{n}_se"] or 0.0) for x in r["friction"] for n in NAMES)
        tracking = r.get("tracking", {}).get("ratio")
        lines.append(
            f"| {r['robot']} | {r['sensing']} | {fmt(r['log_duration_s'])} | "
            f"{percent(r['mass'], signed=True)} ({fmt(r['mass_se'], 2)} SE) | "
            f"{percent(r['inertia'], signed=True)} ({fmt(r['inertia_se'], 2)} SE) | "
            + " / ".join(percent(worst[n]) if np.isfinite(worst[n]) else "n.i." for n in NAMES)
            + f" | {fmt(worst_se, 2)} | {'yes' if r['within_3_se'] else 'no'} | "
            + (fmt(tracking) if tracking else "-")
            + f" | {fmt(r['timing']['read_s'], 2)} | {fmt(r['timing']['fit_s'], 2)} |")
    lines += ["", "How much tighter \"good\" sensing is than \"coarse\": the median over every "
              "estimate of SE / |value|, and the median relative error (coarse over good):", "",
              "| robot | median SE/value coarse | good | ratio | median abs error coarse | good "
              "| ratio |", "|---|---|---|---|---|---|---|"]
    for robot in dict.fromkeys(r["robot"] for r in results):
        pair = {r["sensing"]: r for r in results if r["robot"] == robot}
        if {"coarse", "good"} <= set(pair) and out is not None:
            spread = {k: _median_relative_se(out / f"{robot}_{k}" / "identified.json")
                      for k in ("coarse", "good")}
            error = {k: float(np.nanmedian([abs(x[n]) for x in pair[k]["friction"] for n in NAMES]
                                        + [abs(pair[k]["mass"]), abs(pair[k]["inertia"])]))
                     for k in ("coarse", "good")}
            lines.append(f"| {robot} | {percent(spread['coarse'])} | {percent(spread['good'])} | "
                         f"{fmt(spread['coarse'] / spread['good'], 3)} | "
                         f"{percent(error['coarse'])} | {percent(error['good'])} | "
                         f"{fmt(error['coarse'] / error['good'], 3)} |")
    fitted = [r for r in results if r.get("offset_fit")]
    lines += [] if not fitted else [
              "", "The payload with its offset fitted (`apfc identify --fit-offset`): the "
              "offset's error per axis of the payload frame (in parentheses, in standard errors; n.i.: "
              "the motion does not determine it), and m, I at the fitted offset:", "",
              "| robot | sensing | true offset, m | error x | y | z | m | I |",
              "|---|---|---|---|---|---|---|---|"]
    for r in fitted:
        fit = r["offset_fit"]
        cells = [f"{fmt(a['error'], 2, signed=True)} ({fmt(a['in_se'], 2)})"
                 if a["in_se"] is not None else "n.i." for a in fit["axes"]]
        lines.append(f"| {r['robot']} | {r['sensing']} | {fmt([a['true'] for a in fit['axes']])} | "
                     + " | ".join(cells) + f" | {percent(fit['mass'], signed=True)} "
                     f"({fmt(fit['mass_se'], 2)} SE) | {percent(fit['inertia'], signed=True)} "
                     f"({fmt(fit['inertia_se'], 2)} SE) |")
    lines += ["", "Per joint and direction (relative error; in parentheses, in standard errors):", ""]
    for r in results:
        lines += [f"**{r['robot']}, {r['sensing']}**", "",
                  "| joint | dir | Fc | Fs | vs | Fv |", "|---|---|---|---|---|---|"]
        for x in r["friction"]:
            lines.append(f"| {x['joint']} | {x['direction']} | " + " | ".join(
                f"{percent(x[n], signed=True)} ({fmt(x[n + '_se'], 2)})" if x[n + "_se"] is not None
                else "not identified" for n in NAMES) + " |")
        if r["notes"]:
            lines += ["", "Notes: " + "; ".join(r["notes"]) + "."]
        lines.append("")
    return "\n".join(lines)


def diagnose(directory: Path) -> list[dict]:
    """Per joint of DIR/run.mcap's steady runs (as apfc identify finds them): the median
    standard deviation of the applied torque within a run, and the rms error that a run's
    mean torque would have if it were taken over the regressor's 50 ms samples alone
    instead of every sample (the aliasing that apfc.identify.fit.segment_mean avoids)."""
    scenario = Scenario.from_toml(directory / "excite.toml")
    robot = scenario.robot_model()
    log = read_log(directory / "run.mcap", robot.joint_names, desired=False)
    ident = identify(log, robot, prior=(scenario.payload.mass, scenario.payload.inertia))
    t = log.t - log.t[0]
    dt = float(np.median(np.diff(t)))
    stride = max(1, int(round(0.05 / dt)))
    rows = []
    for j, name in enumerate(ident.joint_names):
        spread, aliasing = [], []
        for p in (p for p in ident.points if p.joint == j):
            tau = log.effort[(log.t >= p.t0) & (log.t < p.t1), j]
            sparse = np.unique(np.linspace(0, len(tau) - 1, max(3, len(tau) // stride)).astype(int))
            spread.append(float(np.std(tau)))
            aliasing.append(float(tau[sparse].mean() - tau.mean()))
        rows.append({"joint": name, "runs": len(spread),
                     "torque_std_within_run": float(np.median(spread)),
                     "sparse_mean_error_rms": float(np.sqrt(np.mean(np.square(aliasing)))),
                     "sparse_mean_error_max": float(np.max(np.abs(aliasing))),
                     "friction_scale": float(np.mean(np.abs([p.torque for p in ident.points
                                                             if p.joint == j])))})
    return rows


@dataclass
class _IdentifiedRun:
    """A round-trip directory's run as the diagnostics read it: the scenario, the robot,
    apfc identify's result at the true payload, and the log's conditioned signals and
    model states (apfc identify's own)."""
    scenario: Scenario
    robot: object
    log: object
    identified: object
    signals: object
    states: tuple

    def samples(self, point) -> tuple[int, int]:
        """The samples [k0, k1) of a steady point's kept part."""
        return tuple(int(round((t - self.log.t[0]) / self.signals.dt))
                     for t in (point.t0, point.t1))


def _identified_run(directory: Path) -> _IdentifiedRun:
    scenario = Scenario.from_toml(directory / "excite.toml")
    robot = scenario.robot_model()
    log = read_log(directory / "run.mcap", robot.joint_names, desired=False)
    identified = identify(log, robot, prior=(scenario.payload.mass, scenario.payload.inertia))
    signals = conditioned_signals(log, 8.0, str(directory))
    return _IdentifiedRun(scenario, robot, log, identified, signals, model_states(signals, True))


def _true_static(scenario: Scenario, point) -> float:
    """The scenario's true static friction curve at a steady point's speed and direction."""
    spec, d = scenario.friction[point.joint], 0 if point.sign > 0 else 1
    return float(stribeck.torque(point.speed, [spec.Fc[d], spec.Fs[d], spec.vs[d], spec.Fv[d]]))


def points(directory: Path) -> list[dict]:
    """Per steady point of DIR/run.mcap (as apfc identify finds them, at the true payload):
    its friction level minus the scenario's true static curve at its speed, in units of its
    standard error as identify computes it (HAC, apfc.identify.fit.run_error) and as the 5
    batch means it replaced gave it; and the spread of the intervals between the encoder's
    count changes over the run (std/mean: a few per cent when the joint slides smoothly,
    tens of per cent when it sticks and slips at the encoder's scale)."""
    run = _identified_run(directory)
    scenario, robot, signals, states = run.scenario, run.robot, run.signals, run.states
    m, I = scenario.payload.mass, scenario.payload.inertia
    stride = max(1, int(round(0.05 / signals.dt)))
    rows = []
    for p in run.identified.points:
        j = p.joint
        k0, k1 = run.samples(p)
        ks = np.unique(np.linspace(k0, k1 - 1, max(4, (k1 - k0) // stride)).astype(int))
        Y = [robot.regressors(*(x[k] for x in states)) for k in ks]
        _, _, series = segment_mean(signals.tau[:, j], ks, np.array([y.Y_R[j] for y in Y]),
                                    k0, k1, np.array([y.Y_m[j] for y in Y]),
                                    np.array([y.Y_I[j] for y in Y]), (m, I))
        residual = series[:, 0] - m * series[:, 1] - I * series[:, 2]
        batches = [b.mean() for b in np.array_split(residual, 5)]
        static = _true_static(scenario, p)
        intervals = np.diff(np.flatnonzero(np.diff(signals.q[k0:k1, j]) != 0))
        rows.append({"joint": robot.joint_names[j], "speed": p.speed,
                     "level_minus_true": float(residual.mean()) - static,
                     "se_hac": run_error(series, m, I),
                     "se_batch_means": float(np.std(batches, ddof=1) / np.sqrt(5)),
                     "count_interval_spread": float(np.std(intervals) / np.mean(intervals))
                     if intervals.size > 3 else float("nan")})
    return rows


def points_table(rows) -> str:
    lines = ["| joint | speed | level - true | SE (HAC) | in SE | SE (5 batch means) | in SE | "
             "count-interval spread |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['joint']} | {fmt(r['speed'], 3, signed=True)} | "
                     f"{fmt(r['level_minus_true'], 2, signed=True)} | {fmt(r['se_hac'], 2)} | "
                     f"{fmt(r['level_minus_true'] / r['se_hac'], 2, signed=True)} | "
                     f"{fmt(r['se_batch_means'], 2)} | "
                     f"{fmt(r['level_minus_true'] / r['se_batch_means'], 2, signed=True)} | "
                     f"{fmt(r['count_interval_spread'], 2)} |")
    z = {key: np.array([r["level_minus_true"] / r[key] for r in rows])
         for key in ("se_hac", "se_batch_means")}
    lines += ["", "| standard error | std of (level - true)/SE | median abs | points beyond 3 | "
              "largest |", "|---|---|---|---|---|"]
    for key, label in (("se_hac", "HAC (Newey-West)"), ("se_batch_means", "5 batch means")):
        lines.append(f"| {label} | {fmt(float(np.std(z[key])), 3)} | "
                     f"{fmt(float(np.median(np.abs(z[key]))), 3)} | "
                     f"{int(np.sum(np.abs(z[key]) > 3))} of {len(rows)} | "
                     f"{fmt(float(np.max(np.abs(z[key]))), 3)} |")
    return "\n".join(lines)


WINDOWS = (0.1, 0.2, 0.4, 0.8, 1.6)  # s: the window lengths of `scaling`


def scaling(directory: Path, joint: str) -> list[dict]:
    """Per steady point of `joint` in DIR/run.mcap (as apfc identify finds them, at the true
    payload): the rms over every position inside the point's kept part of a window mean of
    tau - Y_R - m Y_m - I Y_I minus the true static curve at the point's speed, per window
    length (WINDOWS), and the whole kept part's. White noise falls as 1/sqrt(length), a
    telescoping one (the ends' share of a bounded swing) as 1/length."""
    run = _identified_run(directory)
    robot, signals, states = run.robot, run.signals, run.states
    j = robot.joint_names.index(joint)
    m, I = run.scenario.payload.mass, run.scenario.payload.inertia
    rows = []
    for p in (p for p in run.identified.points if p.joint == j):
        k0, k1 = run.samples(p)
        ks = np.unique(np.append(np.arange(k0, k1, 10), k1 - 1))
        model = [robot.regressors(*(x[k] for x in states)) for k in ks]
        model = np.array([y.Y_R[j] + m * y.Y_m[j] + I * y.Y_I[j] for y in model])
        static = _true_static(run.scenario, p)
        error = signals.tau[k0:k1, j] - np.interp(np.arange(k0, k1), ks, model) - static
        sums = np.concatenate([[0.0], np.cumsum(error)])
        windows = {}
        for length in WINDOWS:
            n = int(round(length / signals.dt))
            if n < k1 - k0:
                windows[length] = float(np.sqrt(np.mean(((sums[n:] - sums[:-n]) / n) ** 2)))
        rows.append({"speed": p.speed, "kept_s": (k1 - k0) * signals.dt, "windows": windows,
                     "whole": float(error.mean())})
    return rows


def decompose(directory: Path, joint: str) -> list[dict]:
    """Per steady run of `joint` in DIR (as apfc identify finds them in DIR/run.mcap), the
    plant's own torque balance from DIR/sim/*.npz (the true state, apfc simulate's logs):
    the applied torque minus the plant's friction torque minus the arm's inverse dynamics
    (pinocchio.rnea of the model with the payload) at the sample states and at the middle of
    each control period (the torque is held over it), the plant's mean friction against the
    static curve at the run's speed, and the friction level that identify measured there."""
    scenario = Scenario.from_toml(directory / "excite.toml")
    robot = scenario.robot_model()
    j = robot.joint_names.index(joint)
    m, I = scenario.payload.mass, scenario.payload.inertia
    logs = np.load(next((directory / "sim").glob("*.npz")))
    t, q, v = logs["t"], logs["q"], logs["v"]
    tau, tau_F = logs["tau_applied"], logs["tau_F"]
    dt = float(t[1] - t[0])
    model = robot.augmented_model(m, I)
    data = model.createData()
    ident = identify(read_log(directory / "run.mcap", robot.joint_names, desired=False), robot,
                     prior=(m, I))
    rows = []
    for p in (p for p in ident.points if p.joint == j):
        ks = np.flatnonzero((t >= p.t0 - 1e-9) & (t < p.t1 - 1e-9))
        a = (v[ks + 1] - v[ks - 1]) / (2 * dt)
        balance = {}
        for name, shift in (("at_samples", 0.0), ("at_interval_middle", 0.5)):
            rnea = [pinocchio.rnea(model, data, q[k] + shift * dt * v[k], v[k], a_k)[j]
                    for k, a_k in zip(ks, a)]
            balance[name] = float(np.mean(tau[ks, j] - tau_F[ks, j] - np.array(rnea)))
        static = _true_static(scenario, p)
        rows.append({"speed": p.speed, "plant_friction": float(np.mean(tau_F[ks, j])),
                     "static_curve": static, **balance,
                     "identified_minus_static": p.torque - m * p.y_m - I * p.y_I - static})
    return rows


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["scara", "panda", "ur5"])
    parser.add_argument("--sensing", nargs="+", default=["coarse", "good"])
    parser.add_argument("--out", default="out/identification")
    parser.add_argument("--reuse", action="store_true",
                        help="keep an existing excite.toml and run.mcap: identify again only")
    parser.add_argument("--table", action="store_true",
                        help="print the markdown tables of OUT/roundtrip.json and stop")
    parser.add_argument("--diagnose", metavar="DIR", default=None,
                        help="print, per joint of DIR/run.mcap's steady runs, the torque's "
                             "spread within a run and the error of a mean over 50 ms samples")
    parser.add_argument("--decompose", nargs=2, metavar=("DIR", "JOINT"), default=None,
                        help="print, per steady run of JOINT in DIR, the plant's torque "
                             "balance from DIR/sim/*.npz and the friction identify measured")
    parser.add_argument("--fit-offset", action="store_true",
                        help="also identify with the payload offset fitted, and compare it")
    parser.add_argument("--presliding", action="store_true",
                        help="the pre-sliding segment alone (excite/identify "
                             "--presliding-only) per robot and preset, into OUT/presliding.json;"
                             " with --table, its table")
    parser.add_argument("--presliding-decompose", nargs=2, metavar=("DIR", "JOINT"),
                        default=None,
                        help="print JOINT's pre-sliding fit in DIR from the log, from the "
                             "simulation's true states with the raw torque, and from the "
                             "plant's own friction torque")
    parser.add_argument("--scaling", nargs=2, metavar=("DIR", "JOINT"), default=None,
                        help="print, per steady point of JOINT in DIR, the rms error of its "
                             "window means against the true curve per window length")
    parser.add_argument("--points", metavar="DIR", default=None,
                        help="print, per steady point of DIR/run.mcap, its level against the "
                             "true curve in standard errors (HAC and 5 batch means) and the "
                             "spread of the encoder's count intervals")
    return parser


def _print_diagnosis(args) -> bool:
    """The diagnostic options (--points, --scaling, --decompose, --diagnose,
    --presliding-decompose): print the one asked for; False when none was."""
    if args.points:
        print(points_table(points(Path(args.points))))
        return True
    if args.scaling:
        print("| speed | kept s | " + " | ".join(f"{fmt(w)} s" for w in WINDOWS)
              + " | whole kept part |\n|---|---|" + "---|" * (len(WINDOWS) + 1))
        for r in scaling(Path(args.scaling[0]), args.scaling[1]):
            print(f"| {fmt(r['speed'], 3, signed=True)} | {fmt(r['kept_s'], 3)} | " + " | ".join(
                fmt(r["windows"][w], 2) if w in r["windows"] else "-" for w in WINDOWS)
                + f" | {fmt(r['whole'], 2, signed=True)} |")
        return True
    if args.decompose:
        print("| speed | plant friction | static curve | tau - tau_F - rnea, at samples | "
              "at interval middle | identified - static |\n|---|---|---|---|---|---|")
        for r in decompose(Path(args.decompose[0]), args.decompose[1]):
            print("| " + " | ".join(fmt(r[key], signed=True) for key in (
                "speed", "plant_friction", "static_curve", "at_samples", "at_interval_middle",
                "identified_minus_static")) + " |")
        return True
    if args.diagnose:
        print("| joint | runs | torque std in a run (median) | 50 ms-sample mean error rms | max |"
              " mean |tau - Y_R| |\n|---|---|---|---|---|---|")
        for r in diagnose(Path(args.diagnose)):
            print(f"| {r['joint']} | {r['runs']} | {fmt(r['torque_std_within_run'], 3)} | "
                  f"{fmt(r['sparse_mean_error_rms'], 3)} | {fmt(r['sparse_mean_error_max'], 3)} | "
                  f"{fmt(r['friction_scale'], 3)} |")
        return True
    if args.presliding_decompose:
        directory, joint = args.presliding_decompose
        print("| fitted from | sigma0 error | sigma1 error |\n|---|---|---|")
        for key, r in presliding_decompose(Path(directory), joint).items():
            print(f"| {key} | {percent(r['sigma0'], 2, True)} | {percent(r['sigma1'], 2, True)} |")
        return True
    return False


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    out = Path(args.out)
    if _print_diagnosis(args):
        return 0
    if args.presliding:
        path = out / "presliding.json"
        if args.table:
            print(presliding_markdown(json.loads(path.read_text())))
            return 0
        results = json.loads(path.read_text()) if path.exists() else []
        for robot in args.robots:
            for sensing in args.sensing:
                summary = presliding_round_trip(robot, sensing, out, args.reuse)
                results = [r for r in results if (r["robot"], r["sensing"]) != (robot, sensing)]
                results.append(summary)
                path.write_text(json.dumps(results, indent=2))
        print(presliding_markdown(results))
        return 0
    if args.table:
        print(markdown(json.loads((out / "roundtrip.json").read_text()), out))
        return 0
    results_path = out / "roundtrip.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else []
    for robot in args.robots:
        for sensing in args.sensing:
            summary = round_trip(robot, sensing, out, args.reuse, args.fit_offset)
            results = [r for r in results if (r["robot"], r["sensing"]) != (robot, sensing)]
            results.append(summary)
            results_path.write_text(json.dumps(results, indent=2))
            print(f"{robot} {sensing}: m {percent(summary['mass'], signed=True)}, "
                  f"I {percent(summary['inertia'], signed=True)}, "
                  f"goals {summary['goals_met']}, within 3 SE {summary['within_3_se']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
