"""The choice of the recommended variant's R and lambda_0 (docs/method.md §9.5): for each
R in {10, 1, 0.1}/K_S at lambda_0 = COMPOSITE_FORGETTING, and each lambda_0 in
{0.1, 0.5, 2}/s at R = 1/K_S, m^ and I^ after two cycles with ideal sensing on the SCARA,
Panda and UR5, and E_A of a 3-minute coarse-sensing soak of the SCARA.

    python -m apfc.studies.soak_recommended_grid
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from apfc import controllers
from apfc.controllers import variants
from apfc.studies import soak
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.robot.units import fmt
from apfc.studies.doc_tables import write_between

ROBOTS = ("paper_scara", "panda", "ur5")
GRID = ((10.0, soak.COMPOSITE_FORGETTING), (1.0, soak.COMPOSITE_FORGETTING),
        (0.1, soak.COMPOSITE_FORGETTING), (1.0, 0.5), (1.0, 2.0))
SOAKED = "paper_scara"
SOAK_HOURS = 0.05  # the 3-minute coarse soak
# The variants' rules as shipped: every setting of the grid wraps these, not another's wrap.
_MODIFICATIONS = variants.modifications


def with_settings(weight_factor: float, forgetting: float):
    """variants.modifications with recommended's R = weight_factor / K_S and lambda_0."""

    def modified(scenario, name, *args, robot=None, **kwargs):
        overrides = _MODIFICATIONS(scenario, name, *args, robot=robot, **kwargs)
        if name == "recommended":  # robot: given while the scenario is being built
            n = (robot if robot is not None else scenario.robot_model()).nv
            K_S = controllers.per_joint(scenario.controllers.K_S, n, "K_S")
            overrides = {**overrides, "composite_weight": (weight_factor / K_S).tolist(),
                         "composite_forgetting": forgetting}
        return overrides

    return modified


def measure(scenarios: dict[str, Scenario], grid=GRID, soaked: str = SOAKED,
            hours: float = SOAK_HOURS) -> list[dict]:
    """Per (R factor, lambda_0) of the grid: recommended's two-cycle identification on each
    scenario and E_A of its coarse soak of `hours` on scenarios[soaked]."""
    tau_max = soak.torque_limits(scenarios[soaked])
    rows = []
    # soak.identification and soak.soak build the variant through variants.scenario_with,
    # which looks the rules up as variants.modifications: the setting goes there
    try:
        for factor, forgetting in grid:
            variants.modifications = with_settings(factor, forgetting)
            found = {name: soak.identification(scenario, "recommended")
                     for name, scenario in scenarios.items()}
            run = soak.soak(scenarios[soaked], "recommended", "coarse", hours, tau_max)
            rows.append({"weight_factor": factor, "forgetting": forgetting,
                         "identification": found, "E_A": float(np.mean(run.window_E_A))})
    finally:
        variants.modifications = _MODIFICATIONS
    return rows


def table(rows: list[dict]) -> list[str]:
    names = list(rows[0]["identification"]) if rows else list(ROBOTS)
    lines = ["| R | lambda_0 | " + " | ".join(f"{r}: m^, I^" for r in names)
             + " | SCARA coarse 3 min E_A |",
             "|---|---|" + "---|" * len(names) + "---|"]
    for row in rows:
        cells = [f"{fmt(100 * found['m_error'], 3, signed=True)} %, "
                 f"{fmt(100 * found['I_error'], 3, signed=True)} %"
                 for found in row["identification"].values()]
        lines.append(f"| {fmt(row['weight_factor'])}/K_S | {fmt(row['forgetting'])}/s | "
                     + " | ".join(cells) + f" | {fmt(row['E_A'], 3)} |")
    return lines


JSON = Path("docs/results/soak/recommended_grid.json")
MARKERS = "<!-- recommended grid: begin -->", "<!-- recommended grid: end -->"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m apfc.studies.soak_recommended_grid",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--json", default=str(JSON), help="the rows, written (default: %(default)s)")
    parser.add_argument("--docs", default="docs/soak.md", help="the page whose table is rewritten")
    parser.add_argument("--from-json", action="store_true",
                        help="only rewrite the page's table from --json")
    args = parser.parse_args(argv)
    if args.from_json:
        rows = json.loads(Path(args.json).read_text())["rows"]
    else:
        scenarios = {name: Scenario.from_toml(SCENARIO_DIR / f"{name}.toml") for name in ROBOTS}
        rows = measure(scenarios)
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"rows": rows}, indent=2) + "\n")
        print(f"wrote {args.json}")
    print("\n".join(table(rows)))
    if write_between(Path(args.docs), MARKERS, "\n".join(table(rows))):
        print(f"wrote the table in {args.docs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
