"""`apfc convergence`: how accurate the plant step is, and what its accuracy costs.

One scenario, one controller, one plant: the closed loop run with each plant step method
(docs/method.md §2, §2.1) at a ladder of substeps, each run against a fine reference (the
second-order step at a hundredth of the control period), and for each run:

- ``E_A_error``: |E_A - E_A,ref| / E_A,ref;
- ``e_error``: max over samples and joints of |e - e_ref|, over max |e_ref| (the tracking
  error's pointwise error, at the control instants);
- ``tau_error``: the same for the commanded torque;
- ``tau_error_same_line``: the same over the samples where each joint's measured velocity
  lies on the same line of the piecewise-linear friction model (12)-(13) as in the
  reference (the four ranges split at -v_sw-, 0 and v_sw+, the controller's guess): the
  regressor xi_FS(v) jumps where v crosses 0 (by a1+ - a1-, about Fs+ + Fs-) and v_sw
  (docs/method.md §3), so a sample on another line than the reference's carries a torque
  difference of that size however small the step (docs/method.md §2.2);
- ``z_error``: per joint max |z - z_ref| over max |z_ref| (the joints' bristle states
  differ by their sigma0), the worst joint;
- ``order``: the observed order of each error between a row and the next finer row of the
  same method, log(err1/err2) / log(h1/h2);
- ``cost_s_per_s``: the wall time of the run (``simulate``, the minimum over repeats)
  per simulated second;
- ``cpu_s_per_s``: the same in the process's CPU time (simulate runs on one thread; the
  minimum over repeats): on a machine shared with other processes it moves much less
  with their load than the wall time, which counts the time the run waits for a core.

The reference's own error is estimated by Richardson: the same metrics of the reference
against the second-order run at twice its step, divided by 2^2 - 1 (``reference``).
Timings compare only within one report (the machine's load drifts).
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from pathlib import Path

import numpy as np

from apfc.scenario import Scenario
from apfc.simulation import PLANT_METHODS, plant_method_order, simulate
from apfc.robot.units import fmt

METHODS = PLANT_METHODS
# Substeps per control period of each method's ladder.
LADDER = {"semi_implicit_euler": (1, 2, 4, 10, 20), "rosenbrock2": (1, 2, 4, 10)}
REFERENCE_SUBSTEPS = 100
REFERENCE_METHOD = "rosenbrock2"
METRICS = ("E_A_error", "e_error", "tau_error", "tau_error_same_line", "z_error")


def scenario_variant(path, method: str, substeps: int, document: dict | None = None,
                     tolerance: float | None = None) -> Scenario:
    """The scenario at `path` with the plant step `method` at control_period / substeps
    (and `tolerance` as timing.plant_tolerance, or none)."""
    path = Path(path)
    document = dict(document if document is not None else tomllib.loads(path.read_text()))
    timing = dict(document.get("timing", {}))
    control_period = timing.get("control_period", 1e-3)
    timing.update(plant_step=control_period / substeps, plant_method=method)
    timing.pop("plant_tolerance", None)
    if tolerance is not None:
        timing["plant_tolerance"] = tolerance
    document["timing"] = timing
    return Scenario.from_dict(document, source=path)


def friction_line(v, v_sw) -> np.ndarray:
    """The line of (12)-(13) each velocity lies on: 0 (v < -v_sw-), 1 (-v_sw- <= v < 0),
    2 (0 <= v <= v_sw+), 3 (v > v_sw+); v (samples, nv), v_sw (nv, 2) as (+, -)."""
    v_sw = np.asarray(v_sw, dtype=float)
    return np.where(v >= 0, np.where(v <= v_sw[:, 0], 2, 3), np.where(v >= -v_sw[:, 1], 1, 0))


def errors(run, reference, v_sw) -> dict:
    """The metrics of `run` against `reference` (module docstring)."""
    de = np.abs(run.e - reference.e)
    dtau = np.abs(run.tau - reference.tau)
    same_line = friction_line(run.v_measured, v_sw) == friction_line(reference.v_measured, v_sw)
    z_scale = np.abs(reference.z).max(axis=0)
    z_scale[z_scale == 0.0] = 1.0  # a frictionless joint: z stays 0 in both
    E_A = reference.metrics["E_A"]
    return {
        "E_A_error": abs(run.metrics["E_A"] - E_A) / E_A,
        "e_error": float(de.max() / np.abs(reference.e).max()),
        "tau_error": float(dtau.max() / np.abs(reference.tau).max()),
        "tau_error_same_line": float(np.where(same_line, dtau, 0.0).max()
                                     / np.abs(reference.tau).max()),
        "z_error": float((np.abs(run.z - reference.z).max(axis=0) / z_scale).max()),
    }


def _timed(scenario, controller, plant, repeats):
    """The run's result, and its wall and CPU seconds (each the minimum over repeats)."""
    best, best_cpu, result = math.inf, math.inf, None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = simulate(scenario, controller, plant)
        best_cpu = min(best_cpu, time.process_time() - start_cpu)  # inside the wall interval
        best = min(best, time.perf_counter() - start)
    return result, (best, best_cpu)


def convergence(path, controller: str = "adaptive", plant: str | None = None,
                methods=METHODS, repeats: int = 3, progress=None, tolerances=()) -> dict:
    """The convergence report (module docstring) of the scenario file at `path`; each of
    `tolerances` adds a row of rosenbrock2 at one substep with that plant_tolerance."""
    path = Path(path)
    document = tomllib.loads(path.read_text())
    base = Scenario.from_dict(document, source=path)
    timing = base.timing
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"unknown plant method {unknown[0]!r}; known: {', '.join(METHODS)}")

    def run(method, substeps, times=1, tolerance=None):
        scenario = scenario_variant(path, method, substeps, document, tolerance)
        return _timed(scenario, controller, plant, times)

    reference, _ = run(REFERENCE_METHOD, REFERENCE_SUBSTEPS)
    half, _ = run(REFERENCE_METHOD, REFERENCE_SUBSTEPS // 2)
    richardson = 2 ** plant_method_order(REFERENCE_METHOD) - 1
    v_sw = base.build().v_sw
    reference_error = {k: v / richardson for k, v in errors(half, reference, v_sw).items()}

    rows = []
    for method in methods:
        for substeps in LADDER[method]:
            result, (seconds, cpu) = run(method, substeps, repeats)
            rows.append({"method": method, "substeps": substeps,
                         "plant_step": timing.control_period / substeps,
                         **errors(result, reference, v_sw),
                         "cost_s_per_s": seconds / timing.duration,
                         "cpu_s_per_s": cpu / timing.duration})
            if progress:
                progress(rows[-1])
    for tolerance in tolerances:
        result, (seconds, cpu) = run("rosenbrock2", 1, repeats, tolerance)
        rows.append({"method": "rosenbrock2", "substeps": 1,
                     "plant_step": timing.control_period, "plant_tolerance": tolerance,
                     **errors(result, reference, v_sw),
                     "cost_s_per_s": seconds / timing.duration,
                     "cpu_s_per_s": cpu / timing.duration})
        if progress:
            progress(rows[-1])
    for row, finer in zip(rows, rows[1:]):
        if finer["method"] != row["method"] or "plant_tolerance" in finer:
            continue
        ratio = math.log(row["plant_step"] / finer["plant_step"])
        finer["order"] = {k: (math.log(row[k] / finer[k]) / ratio
                              if row[k] > 0 and finer[k] > 0 else None) for k in METRICS}
    return {"scenario": base.name, "source": str(path), "controller": controller,
            "plant": plant or base.plant, "duration": timing.duration,
            "control_period": timing.control_period,
            "reference": {"method": REFERENCE_METHOD, "substeps": REFERENCE_SUBSTEPS,
                          "plant_step": timing.control_period / REFERENCE_SUBSTEPS,
                          "error_estimate": reference_error},
            "rows": rows}


def _percent(x):
    return "-" if x is None else f"{fmt(100 * x, 3)} %"


def _order(row, key):
    value = row.get("order", {}).get(key)
    return "" if value is None else f" ({fmt(value, 3)})"


def markdown_table(report: dict) -> str:
    """The report as a Markdown table (docs/performance.md): each error with its observed
    order in parentheses, and the cost relative to the semi-implicit Euler row at the
    shipped 10 substeps when the report has it."""
    baseline_row = next((r for r in report["rows"]
                         if r["method"] == "semi_implicit_euler" and r["substeps"] == 10), None)
    baseline = None if baseline_row is None else baseline_row["cost_s_per_s"]
    # CPU columns for the reports that have them (older JSON has the wall time only)
    cpu = all("cpu_s_per_s" in r for r in report["rows"])
    cpu_baseline = baseline_row["cpu_s_per_s"] if cpu and baseline_row is not None else None
    lines = [f"**{report['scenario']}**, {report['controller']} on the {report['plant']} "
             f"plant, {fmt(report['duration'])} s; reference: {report['reference']['method']} "
             f"at {fmt(report['reference']['plant_step'])} s (its error, by Richardson: e "
             f"{_percent(report['reference']['error_estimate']['e_error'])}, tau "
             f"{_percent(report['reference']['error_estimate']['tau_error'])})",
             "",
             "| method | plant_step (s) | E_A error | max abs de / max abs e "
             "| max abs dtau / max abs tau | same friction line | max abs dz / max abs z "
             "| cost (s per s) | cost / today's |" + (" CPU (s per s) | CPU / today's |"
                                                     if cpu else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|---|" if cpu else "")]
    for r in report["rows"]:
        relative = "" if baseline is None else f"{fmt(r['cost_s_per_s'] / baseline, 3)}"
        method = r["method"] + (f", tolerance {fmt(r['plant_tolerance'])}"
                                if "plant_tolerance" in r else "")
        lines.append(
            f"| {method} | {fmt(r['plant_step'])} | {_percent(r['E_A_error'])}"
            f"{_order(r, 'E_A_error')} | {_percent(r['e_error'])}{_order(r, 'e_error')} | "
            f"{_percent(r['tau_error'])}{_order(r, 'tau_error')} | "
            f"{_percent(r['tau_error_same_line'])}{_order(r, 'tau_error_same_line')} | "
            f"{_percent(r['z_error'])}{_order(r, 'z_error')} | {fmt(r['cost_s_per_s'])} | "
            f"{relative} |" + (f" {fmt(r['cpu_s_per_s'])} | "
                               f"{'' if cpu_baseline is None else fmt(r['cpu_s_per_s'] / cpu_baseline, 3)} |"
                               if cpu else ""))
    return "\n".join(lines)


def write_json(report: dict, path) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":  # python -m apfc.studies.convergence REPORT.json ...: the tables
    import sys

    for name in sys.argv[1:]:
        print(markdown_table(json.loads(Path(name).read_text())))
        print()
