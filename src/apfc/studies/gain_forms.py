"""The recommended variant with each form of its least-squares gain (docs/method.md §9.5:
covariance "least_squares", information "information"), side by side: m^ and I^ error and
E_A after two cycles of the reference, on the shipped scenarios (ideal sensing, and coarse
sensing with one period of delay) and on `apfc init`'s scenario of example-robot-data arms
(ideal sensing). Ideal runs drop the payload events; coarse runs keep those inside the run.

    python -m apfc.studies.gain_forms [--shipped paper_scara panda ...] [--arms xarm7 ur3 ...]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from apfc.controllers import variants
from apfc.robot.units import fmt
from apfc.scenario import Scenario, shipped
from apfc.scenario.init import init
from apfc.simulation import SimulationDiverged, simulate

FORMS = variants.GAIN_FORMS  # each form's fields in the recommended variant's table


def two_cycles(scenario, sensing: str, form: str, cycles: int = 2) -> dict:
    """The recommended variant with the gain `form` for `cycles` cycles: m^ and I^ relative
    errors at the end, E_A and the status (or {"status": "diverged"})."""
    if form not in FORMS:
        raise ValueError(f"unknown gain form {form!r}; known: {', '.join(FORMS)}")
    document = variants.scenario_with(scenario, "recommended", "ideal").model_dump(
        exclude={"source"})
    document["controllers"]["adaptive"].update(FORMS[form])
    period = document["reference"].get("period") or document["timing"]["duration"]
    document["reference"]["period"] = period
    document["timing"]["duration"] = cycles * period
    events = document.get("payload_events") or []
    document["payload_events"] = [] if sensing == "ideal" else [
        e for e in events if e["t"] < document["timing"]["duration"]]
    if sensing != "ideal":
        document["sensing"] = variants.sensing_spec(scenario, sensing)
    try:
        run = simulate(Scenario.from_dict(document, source=Path(scenario.source)),
                       "adaptive_paper")  # the variant's table as written
    except SimulationDiverged:
        return {"status": "diverged"}
    final = run.metrics["final_estimates"]
    return {"m": final["m"] / scenario.payload.mass - 1,
            "I": final["I"] / scenario.payload.inertia - 1,
            "E_A": run.metrics["E_A"], "status": run.metrics["status"]}


def show(name: str, sensing: str, scenario) -> None:
    for form in FORMS:
        start = time.time()
        row = two_cycles(scenario, sensing, form)
        cells = " ".join(f"{k}={fmt(v, 3, signed=True)}" if isinstance(v, float) else f"{k}={v}"
                         for k, v in row.items())
        print(f"{name:15s} {sensing:14s} {form:14s} {cells}  ({fmt(time.time() - start, 2)} s)",
              flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shipped", nargs="*",
                        default=["paper_scara", "pick_and_place", "panda", "ur5"])
    parser.add_argument("--arms", nargs="*",
                        default=["xarm7", "ur3", "ur10", "z1", "so101", "kinova"])
    args = parser.parse_args(argv)
    for name in args.shipped:
        scenario = Scenario.from_toml(shipped.SCENARIO_DIR / f"{name}.toml")
        for sensing in ("ideal", "coarse_delay1"):
            show(name, sensing, scenario)
    with tempfile.TemporaryDirectory() as folder:
        for arm in args.arms:
            show(arm, "ideal", Scenario.from_toml(init(robot_name=arm,
                                                       out=Path(folder) / f"{arm}.toml")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
