"""The choice of the recommended variant's R and lambda_0 (docs/method.md §9.5): for each
R in {10, 1, 0.1}/K_S at lambda_0 = COMPOSITE_FORGETTING, and each lambda_0 in
{0.1, 0.5, 2}/s at R = 1/K_S, m^ and I^ after two cycles with ideal sensing on the SCARA,
Panda and UR5, and E_A of a 3-minute coarse-sensing soak of the SCARA.

    python -m apfc.studies.soak_recommended_grid
"""

from __future__ import annotations

import numpy as np

from apfc import controllers
from apfc.studies import soak
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.robot.units import fmt

ROBOTS = ("paper_scara", "panda", "ur5")


def with_settings(weight_factor: float, forgetting: float):
    """variant_modifications with recommended's R = weight_factor / K_S and lambda_0."""
    original = soak.variant_modifications

    def modified(scenario, name, sensing, theta_fd_face=soak.THETA_FD_FACE):
        overrides = original(scenario, name, sensing, theta_fd_face)
        if name == "recommended":
            n = scenario.robot_model().nv
            K_S = controllers.per_joint(scenario.controllers.K_S, n, "K_S")
            overrides = {**overrides, "composite_weight": (weight_factor / K_S).tolist(),
                         "composite_forgetting": forgetting}
        return overrides

    return modified


def main() -> None:
    scenarios = {name: Scenario.from_toml(SCENARIO_DIR / f"{name}.toml") for name in ROBOTS}
    tau_max = soak.torque_limits(scenarios["paper_scara"])
    grid = [(10.0, soak.COMPOSITE_FORGETTING), (1.0, soak.COMPOSITE_FORGETTING),
            (0.1, soak.COMPOSITE_FORGETTING), (1.0, 0.5), (1.0, 2.0)]
    original = soak.variant_modifications
    print("| R | lambda_0 | " + " | ".join(f"{r}: m^, I^" for r in ROBOTS)
          + " | SCARA coarse 3 min E_A |")
    print("|---|---|" + "---|" * len(ROBOTS) + "---|")
    try:
        for factor, forgetting in grid:
            soak.variant_modifications = with_settings(factor, forgetting)
            cells = []
            for scenario in scenarios.values():
                found = soak.identification(scenario, "recommended")
                cells.append(f"{fmt(100 * found['m_error'], 3, signed=True)} %, "
                             f"{fmt(100 * found['I_error'], 3, signed=True)} %")
            run = soak.soak(scenarios["paper_scara"], "recommended", "coarse", 0.05, tau_max)
            print(f"| {fmt(factor)}/K_S | {fmt(forgetting)}/s | " + " | ".join(cells)
                  + f" | {fmt(np.mean(run.window_E_A), 3)} |")
    finally:
        soak.variant_modifications = original


if __name__ == "__main__":
    main()
