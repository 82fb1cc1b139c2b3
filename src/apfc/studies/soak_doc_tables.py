"""The markdown rows of docs/soak.md from the soak.json files that `apfc soak` writes, or
(--identify) the table of E_A on the shipped scenario and m^, I^ after two cycles of
`apfc soak SCENARIO --identify`, for every adaptive variant.

    python -m apfc.studies.soak_doc_tables out/soak-scara-coarse/soak.json ...
    python -m apfc.studies.soak_doc_tables --identify src/apfc/scenario/shipped/paper_scara.toml ...
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from apfc.robot.units import fmt
from apfc.scenario import Scenario

NAMES = {"pid": "PID", "model_based": "model-based"}


def number(x, digits: int = 3) -> str:
    if x is None:
        return "-"
    return fmt(x, digits) if abs(x) < 1e4 else fmt(x, 2)


def rows(path: Path) -> list[str]:
    document = json.loads(path.read_text())
    pid = next((r["torque_variation"] for r in document["rows"] if r["controller"] == "pid"), None)
    lines = []
    for i, r in enumerate(document["rows"]):
        where = f"{document['scenario']}, {document['sensing']}" if i == 0 else ""
        big = r["largest"]
        # the run's status (docs/method.md §8): a finished run can have lost tracking
        status = (r.get("status", "ok") if r["diverged_at"] is None
                  else f"diverged at {fmt(r['diverged_at'])} s")
        lines.append("| " + " | ".join([
            where, NAMES.get(r["controller"], r["controller"]), number(r["E_A_mean"]),
            number(r["E_A_last_window"]), number(r["last_over_best"]),
            f"{fmt(r['torque_variation'] / pid, 3)}" if pid else "-",
            number(big.get("m")), number(big.get("I")), number(big.get("theta_FS")),
            number(big.get("theta_FD")), f"{fmt(r['wall_time'])}", f"{fmt(r['cpu_time'])}",
            status]) + " |")
    return lines


def identify_rows(paths: list[str], variants=None) -> list[str]:
    """The --identify table's rows: per scenario, each adaptive variant (default every one
    of soak.CONTROLLERS after the baselines), its E_A on the scenario and m^, I^ after two
    cycles."""
    from apfc.studies import soak
    lines = []
    for path in paths:
        scenario = Scenario.from_toml(path)
        # the variants follow soak's baselines (three since friction_feedforward joined)
        every = soak.CONTROLLERS[len(soak.BASELINES):]
        for i, variant in enumerate(every if variants is None else variants):
            found = soak.identification(scenario, variant)
            held = " (held at the face 0)" if found["I"] == 0.0 else ""
            lines.append(f"| {scenario.name if i == 0 else ''} | {variant} | "
                         f"{fmt(soak.ideal_run(scenario, variant))} | "
                         f"{fmt(100 * found['m_error'], 3, signed=True)} % | "
                         f"{fmt(100 * found['I_error'], 3, signed=True)} %{held} |")
    return lines


def identify(paths: list[str]) -> None:
    print("| robot | variant | E_A | m^ error | I^ error |")
    print("|---|---|---|---|---|")
    for line in identify_rows(paths):
        print(line)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m apfc.studies.soak_doc_tables",
        description="docs/soak.md's tables: the rows of `apfc soak` JSON files, or with "
                    "--identify the two-cycle identification of each scenario's variants")
    parser.add_argument("--identify", action="store_true",
                        help="the paths are scenario TOML files: run the identification table")
    parser.add_argument("paths", nargs="+", help="soak.json files (scenario TOML with --identify)")
    args = parser.parse_args(argv)
    missing = [p for p in args.paths if not Path(p).is_file()]
    if missing:
        print(f"error: no such file: {', '.join(missing)}", file=sys.stderr)
        return 2
    if args.identify:
        identify(args.paths)
        return 0
    print("| scenario, sensing | controller | E_A mean | last 10 min | last/best | TV/PID "
          "| max m^ | max I^ | max theta_FS | max theta_FD | wall s | CPU s | status |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name in args.paths:
        print("\n".join(rows(Path(name))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
