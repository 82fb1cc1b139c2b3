"""Instructions per controller step (callgrind), for each law of `apfc bench` on its states:
instruction counts do not drift with the machine's load, as the bench's times do
(docs/performance.md, "The step's cost in instructions").

    valgrind --tool=callgrind --collect-atstart=no \\
      --toggle-collect='apfc::AdaptiveController::computeTorque*' \\
      --callgrind-out-file=DIR/cg.%p.out python -m apfc.studies.step_instructions run DIR 1000
    python -m apfc.studies.step_instructions summary DIR 1000

`run` builds every law once (imports and set-up are not counted: collection is on only
inside AdaptiveController::computeTorque), then steps each in a forked child (one
callgrind file per child, DIR/labels.txt maps them) through ITERATIONS steps of
apfc.studies.bench's states; `summary` prints Ir per step and the ratio to the first label
of the same robot (the paper law's). The laws: the paper's, the default (the recommended
variant: the information form with the scaled forgetting), the recommended variant with
the covariance form (least_squares) and the information form with the plain forgetting
(information) of its gain, recommended_gradient.

`substeps` does the same for the plant's substep without and with the published warm-up's
friction drift (docs/method.md §12; apfc bench's substep_thermal_vs_constant, by
instructions, which the machine's load does not move):

    valgrind --tool=callgrind --collect-atstart=no \
      --toggle-collect='apfc::PinocchioPlant::substep(*' \
      --callgrind-out-file=DIR/cg.%p.out python -m apfc.studies.step_instructions substeps DIR 2000
    python -m apfc.studies.step_instructions summary DIR 2000

`warmup` counts the same substeps in a moving run (the shipped reference from a cold start
under the model-based controller, for the whole cycles nearest ITERATIONS control periods)
without drift, with the published warm-up refreshed at every control instant, and under
apfc's refresh tolerance (docs/method.md §12.4); with the same toggle, summary's Ir are per
control period when ITERATIONS is a whole number of cycles (19800: nine of the shipped 2.2 s):

    valgrind --tool=callgrind --collect-atstart=no \
      --toggle-collect='apfc::PinocchioPlant::substep(*' \
      --callgrind-out-file=DIR/cg.%p.out python -m apfc.studies.step_instructions warmup DIR 19800
    python -m apfc.studies.step_instructions summary DIR 19800
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from apfc import _core
from apfc.robot.units import fmt
from apfc.scenario import Scenario, friction_drift
from apfc.scenario import shipped as scenarios
from apfc.simulation import simulate
from apfc.studies import bench, step_replay

LAWS = ("paper", "default", "least_squares", "information", "gradient")
TOTALS = re.compile(r"([\d,]+)\s+(?:\(100.0%\)\s+)?PROGRAM TOTALS")


def _in_children(out: Path, jobs) -> list[str]:
    """Each (label, work) of `jobs` in a forked child of its own, one after the other
    (callgrind writes a file per child; DIR/labels.txt maps its pid to the label); the
    labels, in order."""
    out.mkdir(parents=True, exist_ok=True)
    labels = []
    with open(out / "labels.txt", "w") as written:
        for label, work in jobs:
            pid = os.fork()
            if pid == 0:  # the child works and leaves at once (no interpreter shutdown)
                code = 1
                try:
                    work()
                    code = 0
                except BaseException as error:  # said here: the parent sees only the status
                    print(f"step_instructions: {label}: {type(error).__name__}: {error}",
                          file=sys.stderr, flush=True)
                finally:
                    os._exit(code)
            exit_code = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
            if exit_code != 0:
                raise RuntimeError(f"the child for {label} failed (exit status {exit_code})")
            written.write(f"{pid} {label}\n")
            labels.append(label)
    return labels


def run(out: Path, iterations: int, robots=bench.ROBOTS, laws=LAWS) -> list[str]:
    """Step each law ITERATIONS times in a child of its own; the labels, in order."""
    def jobs():
        for robot in robots:
            scenario = bench.scenario_for(robot)
            states = bench.controller_states(scenario, np.random.default_rng(bench.SEED))
            for law in laws:
                controller = step_replay.law_controller(scenario, law)
                yield f"{robot}.{law}", lambda c=controller, s=states: \
                    _core.bench.controller_step_us(c, *s, 1, iterations)
    return _in_children(out, jobs())


def substeps(out: Path, iterations: int, robots=bench.ROBOTS) -> list[str]:
    """The plant's substep ITERATIONS times from apfc bench's state (bench.substep_state),
    on one plant object with its drift off ("constant") and on ("thermal"), each in a child
    of its own; the labels, in order."""
    def jobs():
        for robot in robots:
            scenario = bench.scenario_for(robot)
            plant, (q0, tau0) = bench.core_plant(scenario), bench.substep_state(scenario)
            for name, drift in bench.drift_settings(scenario).items():
                plant.set_friction_drift(drift)  # the child, forked next, steps with it
                yield f"{robot}.{name}", lambda: _core.bench.plant_substep_us(
                    plant, q0, np.zeros(len(q0)), tau0, 1, iterations)
    return _in_children(out, jobs())


def warmup(out: Path, periods: int, robots=bench.ROBOTS) -> list[str]:
    """The plant's substeps in a moving run: the shipped reference repeated for the whole
    number of its cycles nearest PERIODS control periods, from a cold start under the
    model-based controller, without drift ("constant"), with the published warm-up
    refreshed at every control instant ("warmup_every_instant", refresh tolerance 0) and
    under apfc's refresh tolerance ("warmup"; docs/method.md §12.4), each `simulate` in a
    child of its own; the labels, in order. With callgrind toggled on
    PinocchioPlant::substep, summary's Ir are per control period when PERIODS is a whole
    number of cycles."""
    def jobs():
        for robot in robots:
            document = bench.scenario_for(robot).model_dump(exclude={"source"})
            # the shipped motion repeated (its own period), whole cycles nearest PERIODS
            cycle, dt = document["timing"]["duration"], document["timing"]["control_period"]
            document["reference"]["period"] = cycle
            document["timing"]["duration"] = cycle * max(1, round(periods * dt / cycle))
            warm = {**document, "friction_thermal": {}}
            for name, tables, tolerance in (
                    ("constant", document, friction_drift.REFRESH_TOLERANCE),
                    ("warmup_every_instant", warm, 0.0),
                    ("warmup", warm, friction_drift.REFRESH_TOLERANCE)):
                def work(tables=tables, tolerance=tolerance, source=scenarios.SCENARIOS[robot]):
                    # the child's own module state, read where the scenario builds its drift
                    friction_drift.REFRESH_TOLERANCE = tolerance
                    simulate(Scenario.from_dict(tables, source=source), "model_based",
                             "pinocchio")
                yield f"{robot}.{name}", work
    return _in_children(out, jobs())


def instructions(annotated: str) -> int:
    """The PROGRAM TOTALS of callgrind_annotate's output."""
    found = TOTALS.search(annotated)
    if found is None:
        raise ValueError("no PROGRAM TOTALS line in callgrind_annotate's output")
    return int(found.group(1).replace(",", ""))


def summary(out: Path, iterations: int) -> dict[str, dict]:
    """{label: {"per_step": Ir per step, "vs_first": its ratio to the first label of the
    same robot (the paper law's, or the substep without drift)}} from DIR's callgrind
    files."""
    counts, first = {}, {}
    for line in (out / "labels.txt").read_text().splitlines():
        pid, label = line.split()
        text = subprocess.run(["callgrind_annotate", str(out / f"cg.{pid}.out")],
                              capture_output=True, text=True, check=True).stdout
        counts[label] = instructions(text) / iterations
        first.setdefault(label.split(".")[0], label)
    return {label: {"per_step": count, "vs_first": count / counts[first[label.split(".")[0]]],
                    "first": first[label.split(".")[0]]}
            for label, count in counts.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m apfc.studies.step_instructions",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("run", "substeps", "warmup", "summary"))
    parser.add_argument("directory", type=Path)
    parser.add_argument("iterations", type=int)
    args = parser.parse_args(argv)
    try:
        if args.iterations < 1:
            raise ValueError(f"iterations must be at least 1, got {args.iterations}")
        if args.command in ("run", "substeps", "warmup"):
            {"run": run, "substeps": substeps, "warmup": warmup}[args.command](
                args.directory, args.iterations)
            return 0
        rows = summary(args.directory, args.iterations)
    except (ValueError, OSError, KeyError, RuntimeError, subprocess.CalledProcessError) as error:
        print(f"step_instructions: error: {error}", file=sys.stderr)
        return 2
    for label, row in rows.items():
        print(f"{label:22s} {fmt(round(row['per_step'])):>9s} Ir/step  "
              f"{fmt(row['vs_first'], 3):>5s}x {row['first']}'s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
