"""Ablation of C_I: the adaptive controller with the payload's inertia term C_I (docs/method.md §1,
(4)) against the paper's model, which drops it (`controllers.adaptive.include_C_I`).

C_I = Jw^T Jw' is zero for a SCARA (Jw constant) but not for a Panda or a UR5. Without it
the controller's model misses I C_I qr', which the adaptation then pushes into I^ (and
the other estimates) as a bias. `include_C_I(scenario)` runs both on the same scenario
and reports E_A and how I^ converges:

    python -m apfc.studies.ablation --robot panda [--cycles 5] [--no-friction] [--plant mujoco]
    python -m apfc.studies.ablation --page   # every case of docs/ablation.md, its JSON and table
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from apfc.scenario import Scenario
from apfc.simulation import simulate
from apfc.robot.units import fmt
from apfc.studies.doc_tables import write_between

VARIANTS = {"with_C_I": True, "without_C_I": False}
# docs/ablation.md's cases: (robot, cycles, friction), the paper's law on the Pinocchio plant
PAGE_CASES = (("panda", 1, True), ("panda", 5, True), ("panda", 1, False), ("panda", 5, False),
              ("ur5", 1, True), ("ur5", 5, True), ("ur5", 5, False))
PAGE_JSON = Path("docs/results/ablation.json")
PAGE_MARKERS = "<!-- ablation table: begin -->", "<!-- ablation table: end -->"
I_BAND = 0.10  # "converged": |I^ - I| <= 10 % of I from then on


def variant(scenario: Scenario, include_C_I: bool, cycles: int = 1,
            friction: bool = True) -> Scenario:
    """The scenario with include_C_I set, its reference repeated `cycles` times, and
    optionally its friction removed (a frictionless plant, no friction adaptation, so
    that only the payload model differs)."""
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    document = scenario.model_dump(exclude={"source"}, exclude_none=True)
    adaptive = document["controllers"]["adaptive"]
    adaptive["include_C_I"] = include_C_I
    timing = document["timing"]
    if document["reference"]["kind"] == "back_and_forth":
        document["reference"].setdefault("period", timing["duration"])
        timing["duration"] *= cycles
    elif cycles != 1:
        raise ValueError("cycles > 1 needs a back_and_forth reference")
    if not friction:
        document["friction"] = []
        adaptive.update(D_FM=0.0, Gamma_FS=0.0, Gamma_FD=0.0)
    return Scenario.from_dict(document, source=scenario.source)


def _convergence(t: np.ndarray, estimate: np.ndarray, truth: float, period: float) -> dict:
    error = np.abs(estimate - truth) / truth
    outside = np.flatnonzero(error > I_BAND)
    if outside.size == 0:
        settled = float(t[0])
    elif outside[-1] + 1 < t.size:
        settled = float(t[outside[-1] + 1])
    else:
        settled = None  # still outside the band at the end
    last = t >= t[-1] - period
    return {
        "final": float(estimate[-1]),
        "last_cycle_mean": float(estimate[last].mean()),
        "last_cycle_relative_error": float(np.abs(estimate[last].mean() - truth) / truth),
        "last_cycle_max_relative_error": float(error[last].max()),
        "settled_within_10pct_at": settled,
    }


def include_C_I(scenario: Scenario, controller: str = "adaptive_paper", plant: str | None = None,
                cycles: int = 1, friction: bool = True) -> dict:
    """Run `controller` ("adaptive_paper" = the paper's law, or "adaptive_robust"; include_C_I = false is a
    field of the paper's law, which the default law does not take) with and
    without C_I. Returns {"setup": ..., "with_C_I": {...}, "without_C_I": {...}}, each
    variant with E_A (whole run and last cycle), m^ final and I^'s convergence."""
    if not controller.startswith("adaptive"):
        raise ValueError(f"the C_I ablation needs an adaptive controller, got {controller!r}")
    out = {"setup": {"scenario": scenario.name, "controller": controller,
                     "plant": plant or scenario.plant, "cycles": cycles, "friction": friction,
                     "I_true": scenario.payload.inertia, "m_true": scenario.payload.mass}}
    for name, flag in VARIANTS.items():
        run_scenario = variant(scenario, flag, cycles, friction)
        result = simulate(run_scenario, controller, plant)
        period = run_scenario.timing.duration / cycles
        last = result.t >= result.t[-1] - period
        history = result.estimate_history()
        out[name] = {
            "E_A": result.metrics["E_A"],
            "last_cycle_E_A": float(np.abs(result.e[last]).mean()),
            "m_final": float(history["m"][-1]),
            "I": _convergence(result.t, history["I"], scenario.payload.inertia, period),
            "I_history": history["I"],
            "t": result.t,
        }
    return out


def format_ablation(document: dict) -> str:
    s = document["setup"]
    rows = [f"C_I ablation on {s['scenario']} ({s['controller']}, {s['plant']} plant, "
            f"{s['cycles']} cycle(s), {'with' if s['friction'] else 'without'} friction; "
            f"true m = {s['m_true']}, I = {s['I_true']})",
            f"{'variant':<14}{'E_A':>11}{'last cycle':>12}{'m^ end':>9}{'I^ end':>9}"
            f"{'I^ last cycle':>15}{'|err|':>8}{'within 10 % from':>18}"]
    for name in VARIANTS:
        v = document[name]
        settled = v["I"]["settled_within_10pct_at"]
        rows.append(f"{name:<14}{fmt(v['E_A']):>11}{fmt(v['last_cycle_E_A']):>12}"
                    f"{fmt(v['m_final']):>9}{fmt(v['I']['final']):>9}"
                    f"{fmt(v['I']['last_cycle_mean']):>15}"
                    f"{fmt(100 * v['I']['last_cycle_relative_error']):>7}%"
                    f"{'never' if settled is None else f'{fmt(settled)} s':>18}")
    ratio = document["without_C_I"]["E_A"] / document["with_C_I"]["E_A"]
    rows.append(f"E_A without C_I / with C_I = {fmt(ratio, 3)}")
    return "\n".join(rows)


def page_cases(scenarios: dict) -> list[dict]:
    """Every case of docs/ablation.md, without the histories (the page needs the summaries)."""
    documents = []
    for robot, cycles, friction in PAGE_CASES:
        document = include_C_I(Scenario.from_toml(scenarios[robot]), cycles=cycles,
                               friction=friction)
        for name in VARIANTS:
            del document[name]["I_history"], document[name]["t"]
        document["setup"]["robot"] = robot
        documents.append(document)
    return documents


def page_table(documents: list[dict]) -> str:
    """The markdown table of docs/ablation.md, one row per case."""
    rows = ["| the paper's law | E_A with C_I | E_A without (ratio) | Î at T, with / without | "
            "Î last-cycle mean, with / without | Î within 10 % from, with / without |",
            "|---|---|---|---|---|---|"]
    for document in documents:
        s, with_, without = document["setup"], document["with_C_I"], document["without_C_I"]

        def settled(v):
            at = v["I"]["settled_within_10pct_at"]
            return "never" if at is None else f"{fmt(at, 3)} s"

        case = (f"{s['robot']}, {'shipped scenario' if s['friction'] else 'no friction'}, "
                f"{s['cycles']} cycle{'s' if s['cycles'] > 1 else ''} (true I {fmt(s['I_true'])})")
        rows.append(
            f"| {case} | {fmt(with_['E_A'], 4)} | {fmt(without['E_A'], 4)} "
            f"(×{fmt(without['E_A'] / with_['E_A'], 3)}) | {fmt(with_['I']['final'], 3)} / "
            f"{fmt(without['I']['final'], 3)} | {fmt(with_['I']['last_cycle_mean'], 3)} / "
            f"{fmt(without['I']['last_cycle_mean'], 3)} | {settled(with_)} / {settled(without)} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    from apfc.scenario.shipped import SCENARIOS

    parser = argparse.ArgumentParser(prog="python -m apfc.studies.ablation",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda", choices=sorted(SCENARIOS))
    parser.add_argument("--scenario", default=None, help="a scenario file (overrides --robot)")
    parser.add_argument("--controller", default="adaptive_paper",
                        choices=("adaptive_paper", "adaptive_robust"))
    parser.add_argument("--plant", default=None, choices=("pinocchio", "mujoco"))
    parser.add_argument("--cycles", type=int, default=1)
    parser.add_argument("--no-friction", action="store_true")
    parser.add_argument("--page", action="store_true",
                        help=f"run every case of docs/ablation.md, write {PAGE_JSON} and the table")
    parser.add_argument("--from-json", action="store_true",
                        help=f"only rewrite docs/ablation.md's table from {PAGE_JSON}")
    args = parser.parse_args(argv)
    if args.page or args.from_json:
        if args.from_json:
            documents = json.loads(PAGE_JSON.read_text())["cases"]
        else:
            documents = page_cases(SCENARIOS)
            PAGE_JSON.parent.mkdir(parents=True, exist_ok=True)
            PAGE_JSON.write_text(json.dumps({"cases": documents}, indent=2))
            print(f"wrote {PAGE_JSON}")
        print(page_table(documents))
        if write_between(Path("docs/ablation.md"), PAGE_MARKERS, page_table(documents)):
            print("wrote the table in docs/ablation.md")
        return 0
    scenario = Scenario.from_toml(args.scenario or SCENARIOS[args.robot])
    print(format_ablation(include_C_I(scenario, args.controller, args.plant, args.cycles,
                                      not args.no_friction)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
