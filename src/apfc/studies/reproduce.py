"""`apfc reproduce`: the paper's experiment (docs/method.md §8), its table and figures.

Runs every registered controller (apfc.controllers.registry: PID, model-based, the friction
feedforward of a fixed model "friction_feedforward", the default law "adaptive", the paper's
law "adaptive_paper" and "adaptive_robust") on a scenario, prints
E_A with the ratios to PID and to the model-based controller (beside the paper's, for the
paper's scenario: the paper's law's row), each finished run's status (apfc.simulation.status),
and the calibration figures (payload / links, friction share of the
effort). A controller whose run diverges does not stop the others: it is marked diverged
in the table, the JSON and the figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from apfc.controllers import registry
from apfc.controllers.registry import label
from apfc.scenario import Scenario
from apfc.simulation import Result, SimulationDiverged, simulate, tolerance_summary
from apfc.robot.units import fmt, joint_units

# Márton & Lantos (2007), section 4 (docs/method.md §8). E_A as printed, labelled "[mm]".
# The paper's adaptive row is its own law: adaptive_paper.
PAPER_E_A = {"pid": 13e-4, "model_based": 9.65e-4, registry.PAPER: 5.34e-4}
# The scenario whose table shows the paper's columns: the paper's own experiment.
PAPER_SCENARIO = "paper_scara"


def calibration(scenario: Scenario, results: dict[str, Result]) -> dict:
    """Payload mass / links' mass, payload inertia / links' inertia, friction share.

    The links' inertia is the sum over moving links of their mean principal moment of
    inertia about their own centre of mass (trace/3), the measure comparable with the
    payload's isotropic I. The friction share is that of the adaptive run (or of the
    first run that finished, if the adaptive one diverged; None if every run did); the
    adaptive run is the paper's law's, whose experiment this is."""
    model = scenario.robot_model().pinocchio_model()
    link_mass = sum(model.inertias[i].mass for i in range(1, model.njoints))
    link_inertia = sum(np.trace(model.inertias[i].inertia) / 3 for i in range(1, model.njoints))
    reference_run = results.get(registry.PAPER) or next(iter(results.values()), None)
    return {
        "payload_mass_ratio": scenario.payload.mass / link_mass,
        "payload_inertia_ratio": scenario.payload.inertia / link_inertia,
        "friction_share": reference_run.metrics["friction_share"] if reference_run else None,
        "friction_share_by_controller": {
            name: result.metrics["friction_share"] for name, result in results.items()},
        "link_mass": link_mass,
        "link_inertia": link_inertia,
    }


def run_all(scenario: Scenario, plant: str | None = None,
            controllers=None) -> tuple[dict[str, Result], dict[str, str]]:
    """Every controller (None: the registry's) on `plant` (None: the scenario's). Returns
    the finished runs and,
    for each controller that diverged, the divergence message (time and joint)."""
    results, diverged = {}, {}
    for name in registry.names() if controllers is None else controllers:
        try:
            results[name] = simulate(scenario, name, plant)
        except SimulationDiverged as error:
            diverged[name] = str(error)
    return results, diverged


def _ratio(value, reference):
    return None if value is None or reference is None else value / reference


def summary(scenario: Scenario, results: dict[str, Result],
            diverged: dict[str, str] | None = None, plant: str | None = None) -> dict:
    """The JSON document: controllers.<name> (E_A, ratios, ...; or diverged and its
    message), calibration, the joints' units, and the paper's numbers."""
    diverged = diverged or {}
    E = {name: result.metrics["E_A"] for name, result in results.items()}
    controllers = {}
    known = registry.names()
    for name in [c for c in known if c in results or c in diverged] + \
            [c for c in results if c not in known]:
        if name in diverged:
            controllers[name] = {"diverged": True, "status": "diverged",
                                 "message": diverged[name], "E_A": None,
                                 "ratio_to_pid": None, "ratio_to_model_based": None}
            continue
        result = results[name]
        controllers[name] = {
            "diverged": False,
            "status": result.metrics.get("status", "ok"),
            "status_reason": result.metrics.get("status_reason", ""),
            "E_A": E[name],
            "ratio_to_pid": _ratio(E[name], E.get("pid")),
            "ratio_to_model_based": _ratio(E[name], E.get("model_based")),
            "rms_error": result.metrics["rms_error"],
            "max_error": result.metrics["max_error"],
            "per_joint_E_A": result.metrics["per_joint"]["E_A"],
            "friction_share": result.metrics["friction_share"],
        }
        if "plant_tolerance" in result.metrics:  # whether the plant met it (method.md §2.1)
            controllers[name]["plant_tolerance"] = result.metrics["plant_tolerance"]
        if "final_estimates" in result.metrics:
            final = result.metrics["final_estimates"]
            controllers[name]["final_estimates"] = {
                key: final[key] for key in ("m", "I", "m_true", "I_true")}
    robot = scenario.robot_model()
    paper = dict(PAPER_E_A)
    return {
        "scenario": scenario.name,
        "plant": plant or scenario.plant,
        "joint_names": list(robot.joint_names),
        "joint_units": [unit.position for unit in joint_units(robot)],
        "is_paper_scenario": scenario.name == PAPER_SCENARIO,
        "controllers": controllers,
        "calibration": calibration(scenario, results),
        "paper": {
            **paper,
            "unit_as_printed": "mm",
            "ratios": {
                "adaptive_to_pid": paper[registry.PAPER] / paper["pid"],
                "adaptive_to_model_based": paper[registry.PAPER] / paper["model_based"],
                "model_based_to_pid": paper["model_based"] / paper["pid"],
            },
        },
    }


def _number(value, width: int) -> str:
    return f"{'-':>{width}}" if value is None else f"{fmt(value, 3):>{width}}"


def unit_sentence(document: dict) -> str:
    """Which joints are in rad and which in m, e.g. "joints 1, 2, 4 in rad, joint 3 in m"."""
    units = document.get("joint_units") or []
    if not units:
        return "the joints' units"
    if len(set(units)) == 1:
        return f"all joints in {units[0]}"
    parts = []
    for unit in ("rad", "m"):
        numbers = [str(i + 1) for i, u in enumerate(units) if u == unit]
        if numbers:
            parts.append(f"joint{'s' if len(numbers) > 1 else ''} {', '.join(numbers)} in {unit}")
    return ", ".join(parts)


def format_table(document: dict) -> str:
    """The table: every number through apfc.robot.units.fmt (E_A to 4 significant digits,
    ratios to 3), the paper's columns only for the paper's scenario, each unit said as it
    is."""
    with_paper = document.get("is_paper_scenario", document["scenario"] == PAPER_SCENARIO)
    rows = [f"Scenario {document['scenario']} on the {document['plant']} plant",
            "E_A = 1/(nT) int sum_i |q_i - q_d,i| dt, summed over joints in their own units "
            f"({unit_sentence(document)})"]
    if with_paper:
        rows.append("The paper labels its E_A \"[mm]\", but its joints 1, 2 and 4 are "
                    "revolute (rad): only the ratios compare.")
    rows.append("")
    width = max([20] + [len(label(name)) + 1 for name in document["controllers"]])
    header = f"{'controller':<{width}}{'E_A':>11}{'/ PID':>8}{'/ model':>9}  {'status':<17}"
    if with_paper:
        header += f"   {'paper E_A':>10}{'/ PID':>7}{'/ model':>9}"
    rows += [header, "-" * len(header)]
    paper = document["paper"]
    notes = []
    for name, entry in document["controllers"].items():
        if entry.get("diverged"):
            line = f"{label(name):<{width}}{'DIVERGED':>11}{'-':>8}{'-':>9}"
            line += f"  {'diverged':<17}"
            notes.append(f"  {label(name)} diverged: {entry['message']}")
        else:
            line = (f"{label(name):<{width}}{fmt(entry['E_A']):>11}"
                    f"{_number(entry['ratio_to_pid'], 8)}"
                    f"{_number(entry['ratio_to_model_based'], 9)}")
        line += f"  {entry.get('status', 'diverged' if entry.get('diverged') else 'ok'):<17}"
        if with_paper and name in PAPER_E_A:
            line += (f"   {fmt(paper[name]):>10}{fmt(paper[name] / paper['pid'], 3):>7}"
                     f"{fmt(paper[name] / paper['model_based'], 3):>9}")
        rows.append(line)
    if notes:
        rows += [""] + notes
    c = document["calibration"]
    shares = ", ".join(f"{label(k)} {fmt(v, 3)}" for k, v in c["friction_share_by_controller"].items())
    share = "-" if c["friction_share"] is None else f"{fmt(c['friction_share'], 3)}"
    rows += ["", "calibration (docs/method.md §8" +
             ("; the paper: about 0.20, 0.20 and 0.10-0.15):" if with_paper else "):"),
             f"  payload mass / links' mass       {fmt(c['payload_mass_ratio'], 3)}",
             f"  payload inertia / links' inertia {fmt(c['payload_inertia_ratio'], 3)}",
             f"  friction share of the effort     {share} (the paper's law's run; {shares})"]
    for name, entry in document["controllers"].items():
        if "final_estimates" in entry:
            f = entry["final_estimates"]
            rows.append(f"  {label(name)}: final m^ = {fmt(f['m'])} kg (true {fmt(f['m_true'])}), "
                        f"I^ = {fmt(f['I'])} kg m^2 (true {fmt(f['I_true'])})")
    tolerances = [(name, e["plant_tolerance"]) for name, e in document["controllers"].items()
                  if e.get("plant_tolerance")]
    if tolerances:
        rows += ["", "the plant's step (docs/method.md §2.1):"]
        rows += [f"  {label(name)}: {tolerance_summary(report)}" for name, report in tolerances]
    return "\n".join(rows)


def reproduce(scenario: Scenario, out: Path, json_path: Path | None = None,
              plant: str | None = None) -> dict:
    """Run, and write the figures and JSON. Returns the JSON document, with the paths
    written under "written". A diverged controller is marked, not fatal."""
    from apfc import figures

    results, diverged = run_all(scenario, plant)
    document = summary(scenario, results, diverged, plant)
    out = Path(out)
    written = []
    units = joint_units(scenario.robot_model())
    if scenario.friction:
        figure, _ = figures.scenario_friction(scenario, scenario.friction[0].joint)
        written += figures.save(figure, out / "fig1_friction")
    if results:
        written += figures.save(figures.tracking_errors(results, units, diverged),
                                out / "fig2_tracking_errors")
    laws = registry.adaptive_names()
    adaptive = {k: v for k, v in results.items() if k in laws}
    adaptive_diverged = {k: v for k, v in diverged.items() if k in laws}
    if adaptive:
        written += figures.save(figures.estimates(adaptive, diverged=adaptive_diverged),
                                out / "fig2_estimates")
        written += figures.save(figures.sliding_variable(adaptive, scenario, units),
                                out / "fig3_sliding_variable")
        written += figures.save(figures.dynamic_friction_estimates(adaptive, units),
                                out / "fig3_theta_FD")
    for result in results.values():
        written += result.save(out / "runs")
    json_path = Path(json_path) if json_path else out / "reproduce.json"
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(document, indent=2))
    document["written"] = [str(p) for p in written + [json_path]]
    return document


__all__ = ["PAPER_E_A", "PAPER_SCENARIO", "calibration", "format_table", "reproduce",
           "run_all", "summary"]
