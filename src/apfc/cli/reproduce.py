"""`apfc reproduce`: the paper's experiment (docs/method.md §8), its table and figures."""

from __future__ import annotations

import json
from pathlib import Path

from apfc.cli._common import check_writable_directory, check_writable_file, load_scenario

NAME = "reproduce"
HELP = "rerun the paper's experiment: every registered controller, the E_A table, Figs. 1-3; a " \
       "diverging controller is marked, not fatal " \
       "(docs/method.md §8, docs/results.md)"


def add_arguments(parser) -> None:
    from apfc.scenario.shipped import SCENARIOS
    from apfc.simulation import PLANTS

    parser.add_argument("--scenario", default=None,
                        help="scenario TOML (default: the paper's, paper_scara)")
    parser.add_argument("--robot", default=None, choices=tuple(SCENARIOS),
                        help="the shipped scenario of this robot (scara is the paper's); "
                             "not with --scenario")
    parser.add_argument("--out", default=None,
                        help="directory for figures and logs (default: out/reproduce-SCENARIO)")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="JSON summary (default: OUT/reproduce.json); - for stdout alone "
                             "(OUT/reproduce.json is written too)")
    parser.add_argument("--plant", default=None, choices=PLANTS,
                        help="the simulated arm (default: the scenario's `plant`, pinocchio)")


def run(args) -> int:
    from apfc.studies.reproduce import format_table, reproduce
    from apfc.scenario.shipped import SCENARIOS

    if args.scenario and args.robot:
        raise ValueError("give --scenario or --robot, not both")
    scenario = load_scenario(SCENARIOS[args.robot] if args.robot else args.scenario)
    out = check_writable_directory(Path(args.out or f"out/reproduce-{scenario.name}"), "--out")
    check_writable_directory(out / "runs", "--out")
    to_stdout = args.json == "-"
    json_path = check_writable_file(args.json, "--json") if args.json and not to_stdout else None
    document = reproduce(scenario, out, json_path, args.plant)
    if to_stdout:  # machine-readable output alone on stdout, as in `apfc simulate`
        print(json.dumps({k: v for k, v in document.items() if k != "written"}, indent=2))
        return 0
    print(format_table(document))
    print()
    for path in document["written"]:
        if not path.endswith(".npz") and "/runs/" not in path:
            print(f"wrote {path}")
    print(f"wrote the logs of each run in {out / 'runs'}")
    return 0
