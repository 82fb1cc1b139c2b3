"""E_A of every registered controller under ideal, "good" and "coarse" sensing (docs/method.md §9)
on the SCARA (paper_scara.toml) and the Panda (panda.toml), and on pick_and_place.toml,
written as JSON so that the docs can be generated from it. Divergences are results too:
they are recorded with their time and joint.

    python -m apfc.studies.sensing_study --json out/sensing.json [--markdown out/sensing.md]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import tomllib

import numpy as np

from apfc.scenario import shipped as scenarios
from apfc.studies.results_doc import sensing_table
from apfc.scenario import Scenario
from apfc.simulation import CONTROLLERS, SimulationDiverged, simulate
from apfc.robot.units import fmt

CASES = [  # (scenario file, sensing preset or None, delay in control periods)
    *((path, preset, 0) for path in (scenarios.PAPER_SCARA, scenarios.PANDA, scenarios.PICK_AND_PLACE)
      for preset in (None, "good", "coarse")),
    # the same with one period between measurement and torque (the computation's delay)
    *((path, preset, 1) for path in (scenarios.PAPER_SCARA, scenarios.PANDA)
      for preset in (None, "good")),
    # the same encoders with the velocity's lag compensated (docs/drift.md; added 2026-12-18)
    *((path, preset, 0) for path in (scenarios.PAPER_SCARA, scenarios.PANDA, scenarios.PICK_AND_PLACE)
      for preset in ("good_compensated", "coarse_compensated")),
]


def total_variation(t: np.ndarray, tau: np.ndarray) -> float:
    """sum_i int |dtau_i/dt| dt of the commanded torque (N m/s summed over joints, mixed units)."""
    return float(np.abs(np.diff(tau, axis=0)).sum() / (t[-1] - t[0]))


def with_delay(scenario: Scenario, path: Path, delay: int) -> Scenario:
    if delay == 0:
        return scenario
    document = tomllib.loads(path.read_text())
    sensing = scenario.sensing.model_dump() if scenario.sensing else {}
    document["sensing"] = {**sensing, "delay": delay}
    document["name"] = f"{scenario.name}_delay{delay}"
    return Scenario.from_dict(document, source=path)


def run_case(path: Path, preset: str | None, delay: int, controller: str) -> dict:
    scenario = with_delay(scenarios.with_sensing(path, preset), path, delay)
    sensing = (preset or "ideal") + (f" + {delay} period delay" if delay else "")
    row = {"scenario": path.stem, "sensing": sensing, "delay": delay, "controller": controller}
    try:
        result = simulate(scenario, controller)
    except SimulationDiverged as error:
        row.update(diverged=True, time=error.time, joint=int(error.joint), message=str(error))
        return row
    row.update(diverged=False, E_A=result.metrics["E_A"],
               torque_variation=total_variation(result.t, result.tau))
    if "events" in result.metrics:
        row["events"] = result.metrics["events"]
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="where to write the results")
    parser.add_argument("--markdown", type=Path, default=None, help="also write a markdown table")
    args = parser.parse_args(argv)
    rows = []
    for path, preset, delay in CASES:
        for controller in CONTROLLERS:
            rows.append(run_case(path, preset, delay, controller))
            r = rows[-1]
            print(f"{r['scenario']:>16} {r['sensing']:>6} {controller:>16}: "
                  + (f"diverged at t = {fmt(r['time'])} s" if r["diverged"] else f"E_A = {fmt(r['E_A'], 5)}"),
                  file=sys.stderr)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    used = dict.fromkeys(preset for _, preset, _ in CASES if preset is not None)
    presets = {name: scenarios.SENSING_PRESETS[name] for name in used}  # the cases' own
    args.json.write_text(json.dumps({"kind": "sensing", "presets": presets,
                                     "runs": rows}, indent=2))
    table = sensing_table(rows)
    if args.markdown:
        args.markdown.write_text(table + "\n")
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
