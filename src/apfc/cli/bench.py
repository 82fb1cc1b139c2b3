"""`apfc bench`: the cost of the core's hot paths, timed in C++ in one run."""

from __future__ import annotations

import json
import sys

from apfc.cli._common import check_writable_file

NAME = "bench"
HELP = "time the core's hot paths (rnea, controller step, plant substep, closed loop, " \
       "MuJoCo, the paper's run) and print the table (docs/performance.md)"


def add_arguments(parser) -> None:
    from apfc.studies import bench

    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the measured numbers to this JSON file; - prints "
                             "the JSON alone on stdout (the table goes to stderr)")
    parser.add_argument("--robot", default="all", choices=(*bench.ROBOTS, "all"),
                        help="robot(s) to time")
    parser.add_argument("--repeats", type=int, default=15,
                        help="timed repeats per number; the median is reported")
    parser.add_argument("--iterations", type=int, default=10000,
                        help="calls per repeat of the per-call loops")
    parser.add_argument("--sweep-runs", type=int, default=bench.SWEEP_RUNS,
                        help="runs of the sweep section (apfc sweep on a LocalCluster); "
                             "0 skips it")
    parser.add_argument("--parts", action="store_true",
                        help="time only the recommended law's parts, one soak variant per "
                             "part, as ratios to the paper's law (docs/performance.md)")


def run(args) -> int:
    from apfc.studies import bench

    if args.repeats < 1 or args.iterations < 1 or args.sweep_runs < 0:
        raise ValueError("--repeats and --iterations must be >= 1, --sweep-runs >= 0")
    to_stdout = args.json == "-"  # as for simulate, reproduce and convergence
    if args.json and not to_stdout:
        check_writable_file(args.json, "--json")
    table_out = sys.stderr if to_stdout else sys.stdout
    names = bench.ROBOTS if args.robot == "all" else (args.robot,)
    if args.parts:
        document = {"parts": {name: bench.law_parts(name, args.repeats, args.iterations)
                              for name in names}}
        print("\n".join(bench.format_parts(name, parts)
                        for name, parts in document["parts"].items()), file=table_out)
    else:
        document = bench.run(names, repeats=args.repeats, iterations=args.iterations,
                             sweep_runs=args.sweep_runs)
        print(bench.format_table(document), file=table_out)
    if to_stdout:
        print(json.dumps(document, indent=2))
    elif args.json:
        print(f"wrote {bench.write_json(document, args.json)}")
    return 0
