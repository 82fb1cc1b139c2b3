"""The bench sweep (apfc.studies.bench.bench_sweep: 1000 adaptive_paper runs of paper_scara,
the payload drawn within +-5 %) with candidate plant steps, timed in one call against the
step of before docs/method.md §2.1 (issue 21's `wall_vs_legacy_step`): which shipped setting
would meet the sweep goal (<= 0.5), before any page is rerun with it.

Each candidate's sweep runs twice, in the order A B C ... C B A (each a whole sweep on a
LocalCluster of its own, its start included, as the bench times it), so that a load that
drifts steadily over the call weighs the same on every candidate. Accuracy of each
setting: `apfc convergence` (docs/performance.md).

    python -m apfc.studies.sweep_step_candidates [--runs 1000] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from apfc.robot.units import fmt
from apfc.studies.bench import (SWEEP_RUNS, fixed_step_timing, legacy_step, sweep_document,
                                 timed_sweep)
from apfc.sweep.spec import SweepSpec

# The candidates (scenario fields set on every run); "shipped" is paper_scara.toml as it is
# (rosenbrock2, 1 substep, plant_tolerance 1e-3 since 2026-12-18).
CANDIDATES = {
    "shipped": {},
    "rosenbrock2, 2 substeps (shipped until 2026-12-18)": {
        "timing": fixed_step_timing(plant_step=5e-4)},
    "legacy": legacy_step(),
}


def run(runs: int = SWEEP_RUNS, workers: int | None = None, candidates=None) -> dict:
    """{candidate: {"set", "walls_s", "mean_wall_s", "worker_cpu_ms", "ok", "E_A_first",
    "wall_vs_legacy"}}; "legacy" must be among the candidates."""
    candidates = dict(CANDIDATES if candidates is None else candidates)
    if "legacy" not in candidates:
        raise ValueError("the candidates must include 'legacy' (the ratio's denominator)")
    order = list(candidates) + list(reversed(candidates))
    walls: dict = {name: [] for name in candidates}
    cpu: dict = {name: [] for name in candidates}
    frames: dict = {}
    for name in order:
        wall, frame, _ = timed_sweep(SweepSpec.from_dict(sweep_document(runs, candidates[name])),
                                     workers)
        walls[name].append(wall)
        cpu[name] += frame["cpu_time_s"].tolist()
        frames[name] = frame
    legacy = float(np.mean(walls["legacy"]))
    result = {}
    for name, settings in candidates.items():
        frame = frames[name].sort_values("run_id")
        result[name] = {"set": settings, "walls_s": walls[name],
                        "mean_wall_s": float(np.mean(walls[name])),
                        "worker_cpu_ms": 1e3 * float(np.mean(cpu[name])),
                        "ok": int((frame["status"] == "ok").sum()),
                        "E_A_first": float(frame["E_A"].iloc[0]),
                        "wall_vs_legacy": float(np.mean(walls[name])) / legacy}
    return {"runs": runs, "order": order, "candidates": result}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=SWEEP_RUNS)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--json", default=None, metavar="FILE")
    args = parser.parse_args(argv)
    if args.runs < 1:
        print(f"sweep_step_candidates: --runs must be >= 1, got {args.runs}", file=sys.stderr)
        return 2
    report = run(args.runs, args.workers)
    text = json.dumps(report, indent=2)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(text + "\n")
    for name, row in report["candidates"].items():
        print(f"{name}: wall {fmt(row['mean_wall_s'], 3)} s (x{fmt(row['wall_vs_legacy'], 3)} "
              f"of the legacy step's), {fmt(row['worker_cpu_ms'], 3)} ms CPU a run, "
              f"{row['ok']} ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
