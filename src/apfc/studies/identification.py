"""The identification round trip of docs/identification.md, on simulated logs with known truth.

    python -m apfc.studies.identification [--robots scara panda ur5] [--sensing coarse good]
        [--out out/identification] [--reuse]

For each robot's shipped scenario and sensing preset it runs the three commands

    apfc excite SCENARIO -o DIR/excite.toml --sensing PRESET
    apfc simulate DIR/excite.toml --controller pid --log DIR/run.mcap --out DIR/sim
    apfc identify DIR/run.mcap --scenario DIR/excite.toml -o DIR/identified.toml \
        --figure DIR/friction.png --json DIR/identified.json

and compares the identified values with the scenario's truth: the relative error of every
friction parameter per joint and direction and of the payload, and how many standard
errors it is. The rows go to DIR/../roundtrip.json (appended per robot and preset).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from apfc.cli import main as apfc
from apfc.scenario import Scenario
from apfc.scenarios import SCENARIOS

NAMES = ("Fc", "Fs", "vs", "Fv")
GOALS = {"Fc": 0.05, "Fs": 0.10, "vs": 0.25, "Fv": 0.05, "mass": 0.03, "inertia": 0.10}


def round_trip(robot: str, sensing: str, out: Path, reuse: bool = False) -> dict:
    directory = out / f"{robot}_{sensing}"
    directory.mkdir(parents=True, exist_ok=True)
    excite, log = directory / "excite.toml", directory / "run.mcap"
    timing = {}
    if not (reuse and log.exists() and excite.exists()):
        started = time.perf_counter()
        assert apfc(["excite", str(SCENARIOS[robot]), "-o", str(excite), "--sensing",
                     sensing]) == 0
        timing["excite_s"] = time.perf_counter() - started
        started = time.perf_counter()
        assert apfc(["simulate", str(excite), "--controller", "pid", "--log", str(log),
                     "--out", str(directory / "sim")]) == 0
        timing["simulate_s"] = time.perf_counter() - started
    started = time.perf_counter()
    assert apfc(["identify", str(log), "--scenario", str(excite), "-o",
                 str(directory / "identified.toml"), "--figure", str(directory / "friction.png"),
                 "--json", str(directory / "identified.json")]) == 0
    timing["identify_s"] = time.perf_counter() - started
    identified = json.loads((directory / "identified.json").read_text())
    return compare(Scenario.from_toml(excite), identified, robot, sensing, timing)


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
                row[name] = estimate / true - 1
                row[f"{name}_se"] = abs(estimate - true) / se if se and np.isfinite(se) else None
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", default=["scara", "panda", "ur5"])
    parser.add_argument("--sensing", nargs="+", default=["coarse", "good"])
    parser.add_argument("--out", default="out/identification")
    parser.add_argument("--reuse", action="store_true",
                        help="keep an existing excite.toml and run.mcap: identify again only")
    args = parser.parse_args(argv)
    out = Path(args.out)
    results_path = out / "roundtrip.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else []
    for robot in args.robots:
        for sensing in args.sensing:
            summary = round_trip(robot, sensing, out, args.reuse)
            results = [r for r in results if (r["robot"], r["sensing"]) != (robot, sensing)]
            results.append(summary)
            results_path.write_text(json.dumps(results, indent=2))
            print(f"{robot} {sensing}: m {summary['mass']:+.2%}, I {summary['inertia']:+.2%}, "
                  f"goals {summary['goals_met']}, within 3 SE {summary['within_3_se']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
