"""Measure `apfc init` on example-robot-data arms, and write the table of docs/own-robot.md.

For each arm: `apfc init` (in Python), then `apfc simulate` with every controller at the
placeholder payload, at twice and at half of it. Writes the scenarios to out/own-robot/,
the measurements to docs/results/own-robot/own_robot{,_no_armature,_armature}.json (apfc
init's rotor-inertia placeholder, --armature 0, any other --armature), and replaces the
table between the markers in docs/own-robot.md (--from-json: only the table, from the
committed JSON).

    python -m apfc.studies.own_robot_table [--arms xarm7 ur3 ...] [--armature 0 | 0.05] [--docs PATH]
    python -m apfc.studies.own_robot_table --control-period 2e-3 --print   # other periods: print only
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

from apfc.controllers import registry
from apfc.controllers.variants import scenario_document
from apfc.gains import check_scenario
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.init import init
from apfc.simulation import SimulationDiverged, simulate
from apfc.studies.doc_tables import replace_between

ARMS = ("xarm7", "ur3", "ur10", "z1", "so101", "kinova")
SCALES = (1.0, 2.0, 0.5)
LONG_CYCLES = 20  # the second look at m^, I^: ten times the goal's two cycles
MARKERS = "<!-- own-robot table{}: begin -->", "<!-- own-robot table{}: end -->"


def measure(arm: str, out: Path, armature=None, control_period=1e-3) -> dict:
    stem = arm + _suffix(armature) + ("" if control_period == 1e-3 else f"_dt{control_period:g}")
    path = init(robot_name=arm, out=out / f"{stem}.toml", armature=armature,
                control_period=control_period)
    scenario = Scenario.from_toml(path)
    document = scenario_document(scenario)
    rows = []
    for scale in SCALES:
        changed = copy.deepcopy(document)
        changed["payload"]["mass"] *= scale
        changed["payload"]["inertia"] *= scale
        run = Scenario.from_dict(changed, source=path)
        row = {"payload_scale": scale, "E_A": {}, "per_joint_E_A": {}}
        for controller in registry.names():  # at call time: a registered law counts
            try:
                metrics = simulate(run, controller).metrics
                row["E_A"][controller] = metrics["E_A"]
                row["per_joint_E_A"][controller] = metrics["per_joint"]["E_A"]
            except SimulationDiverged as error:
                row["E_A"][controller] = f"diverged: {error}"
        rows.append(row)
    report = check_scenario(scenario, 2.0)
    # the default law's m^, I^ after two cycles of the reference (ideal sensing)
    from apfc.studies.default_law import repeated

    twice = simulate(Scenario.from_dict(repeated(document, 2), source=path)).metrics
    final = twice["final_estimates"]
    # ... and after LONG_CYCLES (how far a slow estimate gets), and how well the reference
    # excites m and I against the friction model's own error (studies.payload_excitation)
    from apfc.studies.payload_excitation import excitation

    longer = simulate(Scenario.from_dict(repeated(document, LONG_CYCLES), source=path)).metrics
    late = longer["final_estimates"]
    return {"arm": arm, "nv": scenario.robot_model().nv, "scenario": str(path),
            "joints": scenario.robot_model().joint_names,
            "payload": [scenario.payload.mass, scenario.payload.inertia],
            "smallest_margin": {c: report.worst(c).margin
                                for c in ("pid", "model_based", "adaptive", "adaptive_paper")},
            "two_cycles": {"m_error": final["m"] / scenario.payload.mass - 1,
                           "I_error": final["I"] / scenario.payload.inertia - 1,
                           "status": twice["status"]},
            "long_cycles": {"cycles": LONG_CYCLES, "m_error": late["m"] / scenario.payload.mass - 1,
                            "I_error": late["I"] / scenario.payload.inertia - 1,
                            "status": longer["status"]},
            "excitation": excitation(scenario),
            "runs": rows}


def _suffix(armature) -> str:
    """apfc init's placeholder (None), none (0), or a given value."""
    return "" if armature is None else "_no_armature" if armature == 0 else "_armature"


def _cell(value) -> str:
    if value == "-":
        return "-"
    return "**diverged**" if isinstance(value, str) else f"{fmt(value * 1e3, 3)}"


def _shared_cells(result: dict, row: dict) -> tuple[str, str, str]:
    """The cells both tables share: arm, DOF and payload; adaptive / PID; the adaptive
    law's worst joint (whatever "adaptive" meant when the JSON was written)."""
    m, inertia = result["payload"]
    e, scale = row["E_A"], row["payload_scale"]
    ratio = ("-" if any(isinstance(v, str) for v in (e["adaptive"], e["pid"]))
             else f"{fmt(e['adaptive'] / e['pid'], 3)}")
    per_joint = row["per_joint_E_A"].get("adaptive")
    worst = ("-" if per_joint is None else
             f"{result['joints'][max(range(len(per_joint)), key=per_joint.__getitem__)]} "
             f"{fmt(max(per_joint) * 1e3, 3)}")
    head = (f"| {result['arm']} | {result['nv']} | {fmt(scale)} x ({fmt(m * scale, 3)} kg, "
            f"{fmt(inertia * scale, 3)} kg m^2) | ")
    return head, ratio, worst


def table(results: list[dict]) -> str:
    if not any("adaptive_paper" in row["E_A"] for result in results for row in result["runs"]):
        return _table_before_the_default_law(results)
    lines = ["| arm | DOF | payload | PID | model-based | adaptive (default) | adaptive (paper) "
             "| adaptive (robust) | default / PID | default's worst joint | default m̂, Î "
             "after 2 cycles |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for result in results:
        for row in result["runs"]:
            head, ratio, worst = _shared_cells(result, row)
            two = result.get("two_cycles") if row["payload_scale"] == 1.0 else None
            ident = ("" if two is None else
                     f"{fmt(100 * two['m_error'], 3, signed=True)} %, "
                     f"{fmt(100 * two['I_error'], 3, signed=True)} %")
            lines.append(head + " | ".join(
                _cell(row["E_A"].get(c, "-")) for c in ("pid", "model_based", "adaptive",
                                                       "adaptive_paper", "adaptive_robust"))
                + f" | {ratio} | {worst} | {ident} |")
    return "\n".join(lines)


ESTIMATE_MARKERS = "<!-- own-robot estimates: begin -->", "<!-- own-robot estimates: end -->"


def estimates_table(results: list[dict]) -> str:
    """The default law's m^, I^ after two cycles and after LONG_CYCLES (ideal sensing),
    next to how well the reference excites m and I (studies.payload_excitation): the batch
    fit's floor, and each parameter's own torque over the friction model's residual."""
    lines = ["| arm | m̂, Î after 2 cycles | m̂, Î after 20 cycles | batch-fit floor: m, I "
             "| own torque / friction residual: m, I |", "|---|---|---|---|---|"]

    def pair(errors):
        return (f"{fmt(100 * errors['m_error'], 3, signed=True)} %, "
                f"{fmt(100 * errors['I_error'], 3, signed=True)} %")

    for result in results:
        if "excitation" not in result:
            continue
        x = result["excitation"]
        lines.append(f"| {result['arm']} | {pair(result['two_cycles'])} | "
                     f"{pair(result['long_cycles'])} | {pair(x)} | {fmt(x['m_ratio'], 2)}, "
                     f"{fmt(x['I_ratio'], 2)} |")
    return "\n".join(lines)


def _table_before_the_default_law(results: list[dict]) -> str:
    """The table of the older JSON, whose "adaptive" is the paper's law (no default law)."""
    lines = ["| arm | DOF | payload | PID | model-based | adaptive | adaptive (robust) | "
             "adaptive / PID | adaptive's worst joint |",
             "|---|---|---|---|---|---|---|---|---|"]
    for result in results:
        for row in result["runs"]:
            head, ratio, worst = _shared_cells(result, row)
            lines.append(head + " | ".join(_cell(row["E_A"][c]) for c in (
                "pid", "model_based", "adaptive", "adaptive_robust")) + f" | {ratio} | {worst} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="+", default=list(ARMS))
    parser.add_argument("--armature", type=float, default=None,
                        help="apfc init --armature for every arm (its own table and JSON); "
                             "0: none")
    parser.add_argument("--json", default=None,
                        help="default: docs/results/own-robot/own_robot[_no_armature|_armature].json")
    parser.add_argument("--docs", default="docs/own-robot.md")
    parser.add_argument("--control-period", type=float, default=1e-3,
                        help="apfc init --control-period (the docs' tables: 1e-3)")
    parser.add_argument("--print", action="store_true", dest="print_only",
                        help="print the table; write neither the JSON nor the docs")
    parser.add_argument("--from-json", action="store_true",
                        help="only rewrite the table from an existing JSON")
    args = parser.parse_args()
    suffix = _suffix(args.armature)
    json_path = Path(args.json or f"docs/results/own-robot/own_robot{suffix}.json")
    BEGIN, END = (marker.format(suffix.replace("_", " ")) for marker in MARKERS)
    if args.from_json:
        results = json.loads(json_path.read_text())["results"]
    else:
        results = []
        for arm in args.arms:
            start = time.perf_counter()
            results.append(measure(arm, Path("out/own-robot"), args.armature,
                                   args.control_period))
            print(f"{arm}: {fmt(time.perf_counter() - start)} s")
        if args.print_only:
            print(table(results))
            return
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps({"armature": args.armature, "results": results},
                                        indent=2))
        print(f"wrote {json_path}")
    docs = Path(args.docs)
    text = replace_between(docs.read_text(), (BEGIN, END), table(results))
    if suffix == "":
        text = replace_between(text, ESTIMATE_MARKERS, estimates_table(results))
    docs.write_text(text)
    print(f"wrote the table in {docs}")


if __name__ == "__main__":
    main()
