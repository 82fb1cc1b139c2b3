"""Instructions per controller step (callgrind), for each law of `apfc bench` on its states:
instruction counts do not drift with the machine's load, as the bench's times do.

    valgrind --tool=callgrind --collect-atstart=no \
      --toggle-collect='apfc::AdaptiveController::computeTorque*' \
      --callgrind-out-file=DIR/cg.%p.out python tools/step_instructions.py run DIR 1000
    python tools/step_instructions.py summary DIR 1000

`run` builds every law once (imports and set-up are not counted: collection is on only
inside AdaptiveController::computeTorque), then steps each in a forked child (one
callgrind file per child, DIR/labels.txt maps them) through ITERATIONS steps of
apfc.studies.bench's states; `summary` prints Ir per step and the ratio to the paper law's.
The laws: the paper's (adaptive_paper), the recommended variant with the covariance form
(least_squares) and the information form (information) of its gain, recommended_gradient.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

LAWS = ("paper", "least_squares", "information", "gradient")


def run(out: Path, iterations: int) -> None:
    import numpy as np

    from apfc import _core
    from apfc.simulation import build_controller
    from apfc.studies import bench, soak

    jobs = []
    for robot in bench.ROBOTS:
        scenario = bench.scenario_for(robot)
        states = bench._states(scenario, np.random.default_rng(bench.SEED))
        for law in LAWS:
            if law == "paper":
                controller = build_controller(scenario, "adaptive_paper")
            elif law == "gradient":
                controller = soak.variant_scenario(scenario, "recommended_gradient",
                                                   "coarse").build().controller("adaptive_paper")
            else:
                controller = bench._recommended_with_gain(scenario, law)
            jobs.append((f"{robot}.{law}", controller, states))
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "labels.txt", "w") as labels:
        for label, controller, states in jobs:
            pid = os.fork()
            if pid == 0:
                _core.bench.controller_step_us(controller, *states, 1, iterations)
                os._exit(0)
            os.waitpid(pid, 0)
            labels.write(f"{pid} {label}\n")


def summary(out: Path, iterations: int) -> None:
    counts = {}
    for line in (out / "labels.txt").read_text().splitlines():
        pid, label = line.split()
        text = subprocess.run(["callgrind_annotate", str(out / f"cg.{pid}.out")],
                              capture_output=True, text=True, check=True).stdout
        total = re.search(r"([\d,]+)\s+(?:\(100.0%\)\s+)?PROGRAM TOTALS", text).group(1)
        counts[label] = int(total.replace(",", "")) / iterations
    for label, count in counts.items():
        paper = counts[label.split(".")[0] + ".paper"]
        print(f"{label:22s} {count:9.0f} Ir/step  {count / paper:5.2f}x the paper law's")


if __name__ == "__main__":
    command, directory, count = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
    run(directory, count) if command == "run" else summary(directory, count)
