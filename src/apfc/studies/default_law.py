"""The default law (docs/method.md §9.6) on every shipped scenario and on `apfc init`'s
scenarios of the example-robot-data arms: `apfc check-gains --delay`, coarse sensing with
one period of delay over several cycles, the payload range [0, 2x], and the two-cycle
identification of the default and of recommended_gradient. Writes the JSON that
docs/default-law.md is made from.

    python -m apfc.studies.default_law [--cycles 5] [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/default_law.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

from apfc.controllers.variants import scenario_document, sensing_spec
from apfc.gains import check_scenario
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.scenario.init import init
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.simulation import SimulationDiverged, simulate
from apfc.studies.doc_tables import write_between

CONTROLLERS = ("pid", "adaptive", "adaptive_paper")
PAYLOAD_SCALES = (0.0, 0.5, 1.0, 1.5, 2.0)
SENSING = "coarse_delay1"
IDENTIFY = ("recommended", "recommended_gradient")
MARKERS = "<!-- default-law table: begin -->", "<!-- default-law table: end -->"
CHECKED = ("pid", "model_based", "adaptive")  # what apfc check-gains checks by default


def repeated(document: dict, cycles: int) -> dict:
    """The scenario's reference repeated `cycles` times."""
    document = copy.deepcopy(document)
    period = document["reference"].get("period") or document["timing"]["duration"]
    document["reference"]["period"] = period
    document["timing"]["duration"] = cycles * period
    return document


def _run(scenario, controller) -> dict:
    try:
        metrics = simulate(scenario, controller).metrics
    except SimulationDiverged as error:
        return {"status": "diverged", "message": str(error), "E_A": None}
    return {"status": metrics["status"], "E_A": metrics["E_A"],
            "per_joint_E_A": metrics["per_joint"]["E_A"],
            "reason": metrics["status_reason"]}


def measure(scenario, cycles: int) -> dict:
    """One scenario: its gains check with a one-period delay, the three laws under
    SENSING over `cycles` cycles, and pid/adaptive over PAYLOAD_SCALES (ideal sensing,
    the true payload scaled by an event at t = 0: the controllers keep the nominal one)."""
    from apfc.studies.soak import identification
    source = Path(scenario.source) if scenario.source else None
    report = check_scenario(scenario, 2.0, delay=True)
    document = scenario_document(scenario)
    row = {"scenario": scenario.name, "nv": scenario.robot_model().nv,
           "payload": [scenario.payload.mass, scenario.payload.inertia],
           "check_gains_delay": {
               "safe": not report.unsafe,
               "worst": {c: report.worst(c).margin for c in CONTROLLERS},
               "unsafe": [f"{lp.controller} {lp.joint} {lp.gain} {fmt(lp.margin, 3)}"
                          for lp in report.unsafe]}}
    sensed = repeated(document, cycles)
    sensed["sensing"] = sensing_spec(scenario, SENSING)
    sensed = Scenario.from_dict(sensed, source=source)
    row["sensing"] = {c: _run(sensed, c) for c in CONTROLLERS}
    row["payload_range"] = []
    for scale in PAYLOAD_SCALES:
        changed = copy.deepcopy(document)
        m, inertia = scenario.payload.mass, scenario.payload.inertia
        events = [{"t": 0.0, "mass": scale * m, "inertia": scale * inertia}]
        for event in changed.get("payload_events") or []:
            events.append({**event, "mass": scale * event["mass"],
                           "inertia": scale * event["inertia"]})
        changed["payload_events"] = events
        run = Scenario.from_dict(changed, source=source)
        row["payload_range"].append({"scale": scale,
                                     **{c: _run(run, c) for c in ("pid", "adaptive")}})
    if not scenario.payload_events:
        row["identification"] = {}
        for variant in IDENTIFY:
            r = identification(scenario, variant, cycles=2)
            row["identification"][variant] = {k: r[k] for k in ("m_error", "I_error", "E_A")}
    return row


def _e(entry) -> str:
    if entry["E_A"] is None:
        return "**diverged**"
    flag = "" if entry["status"] == "ok" else f" ({entry['status']})"
    return f"{fmt(entry['E_A'], 3)}{flag}"


def table(rows: list[dict]) -> str:
    lines = [f"| scenario | check-gains --delay (worst margin: PID, default, paper) | "
             f"{SENSING}: PID | default | paper | default / PID | payload 0-2x: worst "
             "default / PID | default m̂, Î after 2 cycles | recommended_gradient m̂, Î |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        g = r["check_gains_delay"]
        w = g["worst"]
        # apfc check-gains --delay passes on its controllers (pid, model_based, adaptive);
        # the paper's law keeps the paper's gains, its margin is shown beside
        checked = [u for u in g["unsafe"] if u.split()[0] in CHECKED]
        check = ("pass" if not checked else "**fail**") + \
            f" ({fmt(w['pid'], 3)}, {fmt(w['adaptive'], 3)}, {fmt(w['adaptive_paper'], 3)})"
        s = r["sensing"]
        ratio = ("-" if s["pid"]["E_A"] is None or s["adaptive"]["E_A"] is None
                 else f"{fmt(s['adaptive']['E_A'] / s['pid']['E_A'], 3)}")
        ratios = [p["adaptive"]["E_A"] / p["pid"]["E_A"] for p in r["payload_range"]
                  if p["adaptive"]["E_A"] is not None and p["pid"]["E_A"] is not None]
        lost = [p["scale"] for p in r["payload_range"]
                if p["adaptive"]["status"] != "ok"]
        payload = (f"{fmt(max(ratios), 3)}" if ratios else "-") + \
            (f" (not ok at {', '.join(f'{fmt(x, 3)}x' for x in lost)})" if lost else "")
        ident = r.get("identification") or {}

        def pair(variant):
            v = ident.get(variant)
            return "-" if v is None else (f"{fmt(100 * v['m_error'], 3, signed=True)} %, "
                                          f"{fmt(100 * v['I_error'], 3, signed=True)} %")
        lines.append(f"| {r['scenario']} | {check} | {_e(s['pid'])} | {_e(s['adaptive'])} | "
                     f"{_e(s['adaptive_paper'])} | {ratio} | {payload} | "
                     f"{pair('recommended')} | {pair('recommended_gradient')} |")
    return "\n".join(lines)


def scenario_paths(arms, shipped: bool, out: Path) -> list[Path]:
    """The shipped scenarios (when `shipped`), then `apfc init`'s scenario of each arm,
    written to `out`."""
    paths = sorted(SCENARIO_DIR.glob("*.toml")) if shipped else []
    out.mkdir(parents=True, exist_ok=True)
    return paths + [init(robot_name=arm, out=out / f"{arm}.toml") for arm in arms]


def measure_each(paths, measure_one) -> list[dict]:
    """measure_one(scenario) for each scenario file, with its wall time in the row and on
    stdout."""
    rows = []
    for path in paths:
        start = time.perf_counter()
        rows.append(measure_one(Scenario.from_toml(path)))
        rows[-1]["wall_time_s"] = time.perf_counter() - start
        print(f"{path.name}: {fmt(rows[-1]['wall_time_s'])} s", flush=True)
    return rows


def arms_parser(description: str, json_default: str) -> argparse.ArgumentParser:
    """The options of a study over the shipped scenarios and `apfc init`'s arms that writes
    a JSON and a table in docs/default-law.md: --arms, --no-shipped, --json, --docs,
    --from-json."""
    from apfc.studies.own_robot_table import ARMS

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--arms", nargs="*", default=list(ARMS),
                        help="apfc init's arms (example-robot-data)")
    parser.add_argument("--no-shipped", action="store_true", help="only the init arms")
    parser.add_argument("--json", default=json_default)
    parser.add_argument("--docs", default="docs/default-law.md")
    parser.add_argument("--from-json", action="store_true",
                        help="only rewrite the table from the JSON")
    return parser


def main(argv=None) -> int:
    parser = arms_parser(__doc__.splitlines()[0], "docs/results/default-law/default_law.json")
    parser.add_argument("--cycles", type=int, default=5)
    args = parser.parse_args(argv)
    return run_study(args, lambda scenario: measure(scenario, args.cycles), "out/default-law",
                     {"cycles": args.cycles, "sensing": SENSING, "payload_scales": PAYLOAD_SCALES},
                     table, MARKERS)


def run_study(args, measure_one, out: str, header: dict, table_of, markers) -> int:
    """An arms_parser study's body: measure each scenario (or, --from-json, read the rows
    back), write the JSON ({**header, "rows": rows}), print the table and write it into
    --docs between `markers`."""
    json_path = Path(args.json)
    if args.from_json:
        rows = json.loads(json_path.read_text())["rows"]
    else:
        rows = measure_each(scenario_paths(args.arms, not args.no_shipped, Path(out)),
                            measure_one)
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps({**header, "rows": rows}, indent=2))
        print(f"wrote {json_path}")
    print(table_of(rows))
    if write_between(Path(args.docs), markers, table_of(rows)):
        print(f"wrote the table in {args.docs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
