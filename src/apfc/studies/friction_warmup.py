"""The published warm-up (docs/method.md §12.2) on a shipped arm: an hour (or --hours) of
the scenario's reference repeated from a cold start, with [friction_thermal] at its
defaults (and --effect-scale), under one controller; prints each joint's temperature and
the true Fc and Fv scales every --every minutes. A check that the default time constants
reach a warm steady state within the hour, not a controller study.

    python -m apfc.studies.friction_warmup --robot scara --hours 1
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from apfc import simulation
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIOS
from apfc.robot.units import fmt


def warmup_scenario(robot: str, hours: float, effect_scale: float = 1.0) -> Scenario:
    """The robot's shipped scenario, its reference repeated for `hours` (whole cycles),
    with the published warm-up: [friction_thermal] at its defaults but effect_scale."""
    base = Scenario.from_toml(SCENARIOS[robot])
    document = base.model_dump(exclude={"source"}, exclude_none=True)
    period = document["reference"].get("period") or document["timing"]["duration"]
    document["reference"]["period"] = period
    document["timing"]["duration"] = math.ceil(hours * 3600.0 / period - 1e-9) * period
    document["friction_thermal"] = {"effect_scale": effect_scale}
    return Scenario.from_dict(document, source=Path(base.source) if base.source else None)


def warmup(robot: str, hours: float = 1.0, controller: str = "model_based",
           effect_scale: float = 1.0, every_minutes: float = 10.0) -> dict:
    """t (s), temperature (rows x nv) and friction_scales (rows x 4 nv) every
    `every_minutes`, with the run's wall time."""
    experiment = warmup_scenario(robot, hours, effect_scale).build()
    plant = simulation.build_plant(experiment)  # cold, at rest at q_d(0)
    law = experiment.controller(controller)
    start = time.perf_counter()
    log = simulation.closed_loop(
        experiment, law, plant,
        log_every=int(round(every_minutes * 60.0 / experiment.timing.control_period)))
    return {"t": log["t"], "temperature": log["temperature"],
            "friction_scales": log["friction_scales"], "wall_s": time.perf_counter() - start,
            "joint_names": list(experiment.robot.joint_names),
            "time_constant": [j.time_constant for j in experiment.friction_drift.thermal],
            "resistance": [j.resistance for j in experiment.friction_drift.thermal]}


def format_table(result: dict) -> str:
    names = result["joint_names"]
    lines = ["t (min) | " + " | ".join(f"T {n} (°C)" for n in names)
             + " | " + " | ".join(f"Fc/Fv {n}" for n in names)]
    for t, T, s in zip(result["t"], result["temperature"], result["friction_scales"]):
        lines.append(f"{fmt(t / 60, 3):>7} | " + " | ".join(f"{fmt(x, 3)}" for x in T) + " | "
                     + " | ".join(f"{fmt(s[4 * k])}/{fmt(s[4 * k + 2])}" for k in range(len(names))))
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(SCENARIOS), default="scara")
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--controller", default="model_based")
    parser.add_argument("--effect-scale", type=float, default=1.0)
    parser.add_argument("--every", type=float, default=10.0, help="minutes between rows")
    args = parser.parse_args(argv)
    result = warmup(args.robot, args.hours, args.controller, args.effect_scale, args.every)
    print(format_table(result))
    print(f"R_th (K/W): {', '.join(f'{fmt(r, 3)}' for r in result['resistance'])}; "
          f"tau_th (s): {', '.join(f'{fmt(t)}' for t in result['time_constant'])}; "
          f"wall {fmt(result['wall_s'])} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
