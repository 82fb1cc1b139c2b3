"""Open-loop replay of the controllers' steps, to compare two builds of the core (issue 23):
the same inputs for every build, so that a change of rounding in a law shows in its own
outputs and is not grown by the plant (docs/performance.md, "The runs are the same").

    python -m apfc.studies.step_replay record FILE.npz      # on each build
    python -m apfc.studies.step_replay compare A.npz B.npz  # bit for bit, or max |diff| / max |x|

Each law (the paper's, recommended_gradient, the recommended variant with either form of
its least-squares gain, and the default law) steps through STEPS steps along the shipped
scenario's reference of paper_scara and panda, with a seeded tracking error
(q + N(0, 2e-3), v + N(0, 2e-2)); tau and the estimates of every step are recorded.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from apfc.controllers import registry
from apfc.robot.units import fmt
from apfc.simulation import build_controller
from apfc.studies import bench, soak

LAWS = ("paper", "gradient", "least_squares", "information", "recommended", "default")
ROBOTS = ("scara", "panda")
STEPS = 3000
SEED = 7
POSITION_ERROR, VELOCITY_ERROR = 2e-3, 2e-2  # rad, rad/s: the seeded tracking error's std


def law_controller(scenario, law: str):
    """The controller of one of LAWS on the scenario (a fresh one: its estimates at rest)."""
    if law == "paper":
        return build_controller(scenario, registry.PAPER)
    if law == "gradient":
        variant = soak.variant_scenario(scenario, "recommended_gradient", "coarse")
        return variant.build().controller(registry.PAPER)
    if law == "default":
        return build_controller(scenario, registry.DEFAULT)
    if law == "recommended":  # the variant's table as given: the scaled information form
        return bench.recommended_with_gain(scenario)
    return bench.recommended_with_gain(scenario, law)


def record(steps: int = STEPS, robots=ROBOTS, laws=LAWS) -> dict[str, np.ndarray]:
    """{"ROBOT.LAW.tau": (K, nv), "ROBOT.LAW.est": (K, estimates)} over K = min(steps,
    the reference's samples) steps of each law, from the same seeded inputs."""
    out = {}
    for robot in robots:
        scenario = bench.scenario_for(robot)
        reference = scenario.reference_samples()
        K = min(steps, reference.q.shape[0])
        rng = np.random.default_rng(SEED)
        q = reference.q[:K] + rng.normal(scale=POSITION_ERROR, size=reference.q[:K].shape)
        v = reference.v[:K] + rng.normal(scale=VELOCITY_ERROR, size=reference.q[:K].shape)
        dt = scenario.timing.control_period
        for law in laws:
            controller = law_controller(scenario, law)
            taus, estimates = [], []
            for k in range(K):
                tau, _ = controller.step(dt * k, q[k], v[k], reference.q[k], reference.v[k],
                                         reference.a[k])
                taus.append(np.array(tau))
                estimates.append(np.array(controller.estimates_vector()))
            out[f"{robot}.{law}.tau"] = np.array(taus)
            out[f"{robot}.{law}.est"] = np.array(estimates)
    return out


def compare(a: dict, b: dict) -> dict[str, float]:
    """Per key of a: 0.0 if b's array is a's bit for bit, else max |a - b| / max |a|
    (inf for a key b lacks or holds with another shape)."""
    out = {}
    for key, x in a.items():
        y = b.get(key)
        if y is None or np.shape(y) != np.shape(x):
            out[key] = float("inf")
        elif np.array_equal(x, y):
            out[key] = 0.0
        else:
            out[key] = float(np.abs(x - y).max() / max(np.abs(x).max(), 1e-300))
    return out


def _load(path: Path) -> dict:
    try:
        with np.load(path) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a replay file ({error})") from None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m apfc.studies.step_replay",
                                     description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    rec = commands.add_parser("record", help="step every law and write FILE.npz")
    rec.add_argument("file", type=Path)
    rec.add_argument("--steps", type=int, default=STEPS)
    cmp = commands.add_parser("compare", help="compare two recordings")
    cmp.add_argument("a", type=Path)
    cmp.add_argument("b", type=Path)
    args = parser.parse_args(argv)
    try:
        if args.command == "record":
            if args.steps < 1:
                raise ValueError(f"--steps must be at least 1, got {args.steps}")
            np.savez(args.file, **record(args.steps))
            print(f"wrote {args.file}")
            return 0
        differences = compare(_load(args.a), _load(args.b))
    except (ValueError, OSError) as error:
        print(f"step_replay: error: {error}", file=sys.stderr)
        return 2
    for key, difference in differences.items():
        text = "bit for bit" if difference == 0.0 else f"max |diff| / max |x| = {fmt(difference, 3)}"
        print(f"{key:28s} {text}")
    return 0 if all(d == 0.0 for d in differences.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
