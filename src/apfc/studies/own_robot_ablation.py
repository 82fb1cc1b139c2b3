"""Which term makes the adaptive controller lose to the PID on an `apfc init` scenario?

Runs the PID and the adaptive controller on a scenario at 1x, 2x and 0.5x its payload, with
one gain changed at a time (the rest as the file has them), and prints E_A per joint
(docs/method.md §8, mrad) with the adaptive's final payload estimates:

    python -m apfc.studies.own_robot_ablation out/own-robot/kinova.toml [...]

The variants: the PID without its integral (what the integral is worth), the friction
adaptation Gamma_FS x0 / x5 (x5: the PID's integral time, see docs/own-robot.md), the
payload adaptation gamma_m, gamma_I x0 / x10, Gamma_FD x0, D_FM x0.
"""

from __future__ import annotations

import argparse
import copy

import numpy as np

from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.simulation import simulate

SCALES = (1.0, 2.0, 0.5)


def _scaled(key: str, factor: float, table: str = "adaptive"):
    def change(document):
        gains = document["controllers"][table]
        gains[key] = (np.asarray(gains[key], dtype=float) * factor).tolist()
    return change


VARIANTS = {
    "as written": (None, ("pid", "adaptive_paper")),
    "PID K_I = 0": (_scaled("Ki", 0.0, "pid"), ("pid",)),
    "Gamma_FS x0": (_scaled("Gamma_FS", 0.0), ("adaptive_paper",)),
    "Gamma_FS x5": (_scaled("Gamma_FS", 5.0), ("adaptive_paper",)),
    "gamma_m, gamma_I x0": (lambda d: (_scaled("gamma_m", 0.0)(d), _scaled("gamma_I", 0.0)(d)),
                            ("adaptive_paper",)),
    "gamma_m, gamma_I x10": (lambda d: (_scaled("gamma_m", 10.0)(d),
                                        _scaled("gamma_I", 10.0)(d)), ("adaptive_paper",)),
    "Gamma_FD x0": (_scaled("Gamma_FD", 0.0), ("adaptive_paper",)),
    "D_FM x0": (_scaled("D_FM", 0.0), ("adaptive_paper",)),
}


def ablate(path, scales=SCALES, variants=tuple(VARIANTS)) -> list[str]:
    """The table's lines: per payload scale, each named variant of VARIANTS."""
    scenario = Scenario.from_toml(path)
    document = scenario.model_dump(exclude={"source"})
    joints = scenario.robot_model().joint_names
    lines = [f"{path}: E_A per joint in mrad ({', '.join(joints)})",
             "| payload | variant | controller | E_A | per joint | m^ / m | I^ / I |",
             "|---|---|---|---|---|---|---|"]
    for scale in scales:
        for variant in variants:
            change, controllers = VARIANTS[variant]
            changed = copy.deepcopy(document)
            changed["payload"]["mass"] *= scale
            changed["payload"]["inertia"] *= scale
            if change is not None:
                change(changed)
            run = Scenario.from_dict(changed, source=path)
            for controller in controllers:
                metrics = simulate(run, controller).metrics
                per_joint = " ".join(f"{fmt(e * 1e3, 3)}" for e in metrics["per_joint"]["E_A"])
                final = metrics.get("final_estimates")
                m, inertia = (("-", "-") if final is None else
                              (f"{fmt(final['m'] / final['m_true'], 3)}",
                               f"{fmt(final['I'] / final['I_true'], 3)}"))
                lines.append(f"| {fmt(scale)} x | {variant} | {controller} | "
                             f"{fmt(metrics['E_A'] * 1e3, 3)} | {per_joint} | {m} | {inertia} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="+")
    for path in parser.parse_args().scenarios:
        print("\n".join(ablate(path)))
        print()


if __name__ == "__main__":
    main()
