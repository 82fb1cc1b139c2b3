"""The choice of the recommended variant's R and lambda_0 (docs/method.md §9.5): for each
R in {10, 1, 0.1, 0.01}/K_S and each lambda_0 in {0.1, 0.5, 2}/s, m^ and I^ after two
cycles with ideal sensing on the SCARA, Panda and UR5, and E_A of a 3-minute
coarse-sensing soak of the SCARA (with the soak's payload events). The choice (`chosen`):
of the settings that meet the two-cycle goal on all three arms, the one with the lowest
soak E_A. --composite-gain information runs the same grid with the gain's information form
(docs/method.md §9.5), into its own JSON and table.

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
WEIGHT_FACTORS = (10.0, 1.0, 0.1, 0.01)  # R = factor / K_S
FORGETTING_RATES = (0.1, 0.5, 2.0)  # lambda_0 [1/s]
GRID = tuple((factor, rate) for factor in WEIGHT_FACTORS for rate in FORGETTING_RATES)
# The two-cycle goal of the recommended variant (docs/soak.md): |m^ - m| <= 5 %, |I^ - I| <= 20 %.
GOAL_M, GOAL_I = 0.05, 0.20
SOAKED = "paper_scara"
SOAK_HOURS = 0.05  # the 3-minute coarse soak
# The variants' rules as shipped: every setting of the grid wraps these, not another's wrap.
_MODIFICATIONS = variants.modifications


def with_settings(weight_factor: float, forgetting: float, composite_gain: str | None = None):
    """variants.modifications with recommended's R = weight_factor / K_S and lambda_0 (and
    the form of its least-squares gain, with the plain forgetting, if given)."""

    def modified(scenario, name, *args, robot=None, **kwargs):
        overrides = _MODIFICATIONS(scenario, name, *args, robot=robot, **kwargs)
        if name == "recommended":  # robot: given while the scenario is being built
            n = (robot if robot is not None else scenario.robot_model()).nv
            K_S = controllers.per_joint(scenario.controllers.K_S, n, "K_S")
            overrides = {**overrides, "composite_weight": (weight_factor / K_S).tolist(),
                         "composite_forgetting": forgetting}
            if composite_gain is not None:  # that form, with the plain forgetting
                overrides.update(variants.GAIN_FORMS[composite_gain])
        return overrides

    return modified


def measure(scenarios: dict[str, Scenario], grid=GRID, soaked: str = SOAKED,
            hours: float = SOAK_HOURS, composite_gain: str | None = None) -> list[dict]:
    """Per (R factor, lambda_0) of the grid: recommended's two-cycle identification on each
    scenario and E_A of its coarse soak of `hours` on scenarios[soaked]."""
    tau_max = soak.torque_limits(scenarios[soaked])
    rows = []
    # soak.identification and soak.soak build the variant through variants.scenario_with,
    # which looks the rules up as variants.modifications: the setting goes there
    try:
        for factor, forgetting in grid:
            variants.modifications = with_settings(factor, forgetting, composite_gain)
            found = {name: soak.identification(scenario, "recommended")
                     for name, scenario in scenarios.items()}
            run = soak.soak(scenarios[soaked], "recommended", "coarse", hours, tau_max)
            rows.append({"weight_factor": factor, "forgetting": forgetting,
                         "identification": found, "E_A": float(np.mean(run.window_E_A))})
    finally:
        variants.modifications = _MODIFICATIONS
    return rows


def meets_the_goal(row: dict, m_margin: float = GOAL_M, I_margin: float = GOAL_I) -> bool:
    """m^ within m_margin and I^ within I_margin of the truth after two cycles on every arm."""
    return all(abs(found["m_error"]) <= m_margin and abs(found["I_error"]) <= I_margin
               for found in row["identification"].values())


def chosen(rows: list[dict]) -> dict | None:
    """The setting that meets the two-cycle goal on every arm with the lowest soak E_A
    (None: none does)."""
    candidates = [row for row in rows if meets_the_goal(row)]
    return min(candidates, key=lambda row: row["E_A"]) if candidates else None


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
    best = chosen(rows)
    lines += ["", "Chosen (the two-cycle goal met on every arm, the lowest soak E_A): " + (
        f"R = {fmt(best['weight_factor'])}/K_S, lambda_0 = {fmt(best['forgetting'])}/s."
        if best is not None else "none of the settings meets the goal.")]
    return lines


JSON = Path("docs/results/soak/recommended_grid.json")
GAINS = ("least_squares", "information")  # the two forms of the least-squares gain


def markers(composite_gain: str | None) -> tuple[str, str]:
    """The page's markers of the table: the variant as it is, or one form of its gain."""
    name = "recommended grid" + (f" {composite_gain}" if composite_gain else "")
    return f"<!-- {name}: begin -->", f"<!-- {name}: end -->"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m apfc.studies.soak_recommended_grid",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--json", default=str(JSON), help="the rows, written (default: %(default)s)")
    parser.add_argument("--docs", default="docs/soak.md", help="the page whose table is rewritten")
    parser.add_argument("--from-json", action="store_true",
                        help="only rewrite the page's table from --json")
    parser.add_argument("--composite-gain", choices=GAINS, default=None,
                        help="the form of the least-squares gain (default: the variant's own); "
                             "its table goes between its own markers")
    args = parser.parse_args(argv)
    if args.from_json:
        rows = json.loads(Path(args.json).read_text())["rows"]
    else:
        scenarios = {name: Scenario.from_toml(SCENARIO_DIR / f"{name}.toml") for name in ROBOTS}
        rows = measure(scenarios, composite_gain=args.composite_gain)
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"rows": rows}, indent=2) + "\n")
        print(f"wrote {args.json}")
    print("\n".join(table(rows)))
    if write_between(Path(args.docs), markers(args.composite_gain), "\n".join(table(rows))):
        print(f"wrote the table in {args.docs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
