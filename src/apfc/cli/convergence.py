"""`apfc convergence`: the plant step's accuracy and cost on a scenario
(apfc.studies.convergence)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from apfc.cli._common import check_writable_file, load_scenario

NAME = "convergence"
HELP = ("measure the plant step's convergence on a scenario: E_A, e(t), tau(t) and z(t) "
        "against a fine reference, their observed orders, the cost per simulated second")


def add_arguments(parser) -> None:
    from apfc.simulation import CONTROLLERS, PLANTS
    from apfc.studies.convergence import METHODS

    parser.add_argument("scenario", help="scenario TOML file")
    parser.add_argument("--controller", default="adaptive", choices=CONTROLLERS,
                        help="the control law (docs/method.md §5-§7)")
    parser.add_argument("--plant", default=None, choices=PLANTS,
                        help="the simulated arm (default: the scenario's `plant`, pinocchio)")
    parser.add_argument("--method", action="append", choices=METHODS, default=None,
                        help="a plant step method to measure (repeatable; default: all)")
    parser.add_argument("--tolerance", type=float, action="append", default=None,
                        help="also rosenbrock2 at one substep with this timing.plant_tolerance "
                             "(repeatable)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed repeats per run (the cost is the fastest)")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the report as JSON to FILE ('-' for stdout alone)")


def run(args) -> int:
    from apfc.robot.units import fmt
    from apfc.studies.convergence import METHODS, convergence, markdown_table

    load_scenario(args.scenario)  # one-line errors for a bad file, before any run
    if args.repeats < 1:
        raise ValueError(f"--repeats must be at least 1, got {args.repeats}")
    to_stdout = args.json == "-"
    if args.json and not to_stdout:
        check_writable_file(args.json, "--json")

    def progress(row):
        if not to_stdout:
            print(f"  {row['method']} at {fmt(row['plant_step'])} s: "
                  f"e {fmt(100 * row['e_error'], 3)} %, tau {fmt(100 * row['tau_error'], 3)} %",
                  file=sys.stderr, flush=True)

    for tolerance in args.tolerance or ():
        if not tolerance > 0:
            raise ValueError(f"--tolerance must be positive, got {tolerance}")
    report = convergence(args.scenario, args.controller, args.plant,
                         tuple(args.method or METHODS), args.repeats, progress,
                         tuple(args.tolerance or ()))
    if to_stdout:
        print(json.dumps(report, indent=1))
        return 0
    print(markdown_table(report))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
        print(f"\nwrote {args.json}")
    return 0
