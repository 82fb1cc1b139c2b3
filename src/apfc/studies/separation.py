"""Time-scale separation (docs/method.md (9.5c), the variant recommended_separated) against
the default law (recommended) on every shipped scenario and on `apfc init`'s scenarios of
the example-robot-data arms: the two-cycle identification (ideal sensing, no events; on
the UR5 also after 3 and 10 cycles), five
cycles under coarse sensing with one period of delay (default_law's loop), and three
minutes of the soak (coarse_delay1, its torque limits and payload events). Writes the JSON
that docs/default-law.md's "Time-scale separation" table is made from.

    python -m apfc.studies.separation [--arms xarm7 ur3 ...] [--no-shipped]
        [--json docs/results/default-law/separation.json] [--docs docs/default-law.md]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from apfc.controllers import registry
from apfc.controllers.variants import FRICTION_FORGETTING, scenario_document, sensing_spec
from apfc.robot.units import fmt
from apfc.scenario import Scenario
from apfc.simulation import SimulationDiverged, simulate
from apfc.studies import soak
from apfc.studies.default_law import SENSING, arms_parser, repeated, run_study


@dataclass(frozen=True)
class Candidate:
    """What the default law is compared with: a named variant, with `fields` more set in
    the scenario's own [controllers.adaptive] table (tunable fields of the default law),
    reported under `key` in the JSON and as `label` in the table. `study` names the
    comparison's JSON (docs/results/default-law/<study>.json) and its table's markers in
    docs/default-law.md."""
    key: str
    variant: str
    label: str
    fields: dict = field(default_factory=dict)
    study: str = ""

    @property
    def json(self) -> str:
        return f"docs/results/default-law/{self.study}.json"

    @property
    def markers(self) -> tuple[str, str]:
        name = self.study.replace("-", " ")
        return f"<!-- {name} table: begin -->", f"<!-- {name} table: end -->"


DEFAULT = Candidate("recommended", "recommended", "default")
SEPARATED = Candidate("recommended_separated", "recommended_separated", "separated",
                      study="separation")
CYCLES = 5  # default_law's coarse_delay1 runs
SOAK_HOURS = 0.05  # three minutes: six payload events
MARKERS = SEPARATED.markers
# The scenario whose two-cycle I^ the separation costs most among the shipped ones: its
# identification after more cycles, to see whether the gap closes.
LATER = {"ur5": (3, 10)}


def with_fields(scenario: Scenario, fields: dict) -> Scenario:
    """The scenario with `fields` set in its [controllers.adaptive] table."""
    if not fields:
        return scenario
    document = scenario_document(scenario)  # the table's own fields, then these
    document["controllers"]["adaptive"].update(fields)
    return Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)


def _sensed(scenario: Scenario, variant: str, cycles: int) -> dict:
    """E_A and status of the variant over `cycles` cycles under SENSING."""
    document = repeated(soak.variant_scenario(scenario, variant, SENSING).model_dump(
        exclude={"source"}), cycles)
    document["sensing"] = sensing_spec(scenario, SENSING)
    run = Scenario.from_dict(document, source=Path(scenario.source) if scenario.source else None)
    try:
        metrics = simulate(run, registry.PAPER).metrics  # the variant's table as written
    except SimulationDiverged as error:
        return {"status": "diverged", "E_A": None, "message": str(error)}
    return {"status": metrics["status"], "E_A": metrics["E_A"]}


def measure(scenario: Scenario, cycles: int = CYCLES, soak_hours: float = SOAK_HOURS,
            candidate: Candidate = SEPARATED) -> dict:
    """One scenario, the default law and the candidate: identification (where the scenario
    has no payload events), the coarse_delay1 cycles, and the soak with events."""
    row = {"scenario": scenario.name, "nv": scenario.robot_model().nv, "variants": {}}
    tau_max = soak.torque_limits(scenario)
    for compared in (DEFAULT, candidate):
        variant, run = compared.variant, with_fields(scenario, compared.fields)
        entry = {"sensing": _sensed(run, variant, cycles)}
        if not run.payload_events:
            found = soak.identification(run, variant, cycles=2)
            entry["identification"] = {k: found[k] for k in ("m_error", "I_error", "E_A")}
            for later in LATER.get(run.name, ()):
                found = soak.identification(run, variant, cycles=later)
                entry.setdefault("identification_later", {})[str(later)] = {
                    k: found[k] for k in ("m_error", "I_error")}
        result = soak.soak(run, variant, SENSING, soak_hours, tau_max).summary()
        entry["soak"] = {k: result[k] for k in ("E_A_mean", "status", "diverged_at", "cpu_time")}
        row["variants"][compared.key] = entry
    return row


def _ratio(row: dict, part: str, candidate: Candidate = SEPARATED) -> str:
    """The candidate's E_A over the default's in `part` ("sensing" or "soak"), with any
    status other than ok."""
    key = "E_A" if part == "sensing" else "E_A_mean"
    a, b = (row["variants"][v][part] for v in (candidate.key, DEFAULT.key))
    if a.get(key) is None or b.get(key) is None:
        return "-"
    flags = "".join(f" ({v['status']})" for v in (a, b) if v["status"] != "ok")
    return f"{fmt(a[key] / b[key], 3)}{flags}"


def _identified(row: dict, variant: str) -> str:
    found = row["variants"][variant].get("identification")
    if found is None:
        return "-"
    return (f"{fmt(100 * found['m_error'], 3, signed=True)} %, "
            f"{fmt(100 * found['I_error'], 3, signed=True)} %")


def table(rows: list[dict], candidate: Candidate = SEPARATED) -> str:
    name = candidate.label
    lines = [f"| scenario | 3 min, coarse_delay1, payload events: E_A {name} / default | "
             f"{SENSING}, {CYCLES} cycles, no events: {name} / default | m̂, Î after 2 "
             f"cycles, default | {name} |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scenario']} | {_ratio(r, 'soak', candidate)} | "
                     f"{_ratio(r, 'sensing', candidate)} | {_identified(r, DEFAULT.key)} | "
                     f"{_identified(r, candidate.key)} |")
    return "\n".join(lines)


def compare(argv, description: str, candidate: Candidate, header: dict | None = None) -> int:
    """The study's command for one candidate: measure every scenario, write the JSON
    (`header`, by default the candidate's fields, then the runs' settings and rows) and the
    table between the candidate's markers in --docs."""
    args = arms_parser(description, candidate.json).parse_args(argv)
    header = {"fields": candidate.fields} if header is None else header
    return run_study(args, lambda scenario: measure(scenario, candidate=candidate),
                     f"out/{candidate.key}",
                     {**header, "sensing": SENSING, "cycles": CYCLES, "soak_hours": SOAK_HOURS},
                     lambda rows: table(rows, candidate), candidate.markers)


def main(argv=None) -> int:
    return compare(argv, __doc__.splitlines()[0], SEPARATED,
                   {"friction_forgetting": FRICTION_FORGETTING})


if __name__ == "__main__":
    raise SystemExit(main())
