"""The `apfc` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def _demo(args) -> int:
    """Print the payload-separated terms of the built-in SCARA at one state (METHOD (4))."""
    import apfc

    robot = apfc.robots.scara(payload_offset=args.offset)
    q = np.array([0.3, -0.8, 0.05, 0.4])
    v = np.array([0.5, -1.0, 0.1, 2.0])
    terms = robot.terms(q, v)
    np.set_printoptions(precision=5, suppress=True, linewidth=120)
    print(f"{robot}")
    print(f"state: q = {q}, q' = {v}")
    for name in ("H_R", "C_R", "D_R", "H_m", "C_m", "D_m", "H_I", "C_I"):
        print(f"\n{name} =\n{getattr(terms, name)}")
    m, inertia = 2.0, 0.004
    H = terms.H(m, inertia)
    print(f"\nwith a payload m = {m} kg, I = {inertia} kg m^2:")
    print(f"H = H_R + m H_m + I H_I =\n{H}")
    print(f"eigenvalues of H: {np.linalg.eigvalsh(H)}")
    return 0


def _plot_friction(args) -> int:
    """The paper's Fig. 1 for one joint of a scenario (default: joint1 of the paper's)."""
    from apfc import figures

    figure, model = figures.scenario_friction(_scenario(args.scenario), args.joint)
    written = figures.save(figure, Path(args.out))
    print(f"{args.joint}: theta_FS = {np.array2string(model.theta_FS, precision=4)}")
    print(f"v_sw = {model.v_sw} (Stribeck vs = {model.lugre.vs})")
    for path in written:
        print(f"wrote {path}")
    return 0


def _scenario(path):
    from apfc.scenario import Scenario
    from apfc.scenarios import PAPER_SCARA

    return Scenario.from_toml(Path(path) if path else PAPER_SCARA)


def _reproduce(args) -> int:
    """Rerun the paper's experiment: four controllers, the table, Fig. 1 and Fig. 2."""
    from apfc.reproduce import format_table, reproduce

    from apfc.scenarios import SCENARIOS

    if args.scenario and args.robot:
        raise ValueError("give --scenario or --robot, not both")
    scenario = _scenario(SCENARIOS[args.robot] if args.robot else args.scenario)
    out = Path(args.out or f"out/reproduce-{scenario.name}")
    document = reproduce(scenario, out, args.json, args.plant)
    print(format_table(document))
    print()
    for path in document["written"]:
        if not path.endswith((".npz",)) and "/runs/" not in path:
            print(f"wrote {path}")
    print(f"wrote the logs of each run in {out / 'runs'}")
    return 0


def _simulate(args) -> int:
    """Run one controller on a scenario, print its metrics and save its logs."""
    import json

    from apfc.simulation import simulate

    result = simulate(_scenario(args.scenario), args.controller, args.plant)
    metrics = {k: v for k, v in result.metrics.items() if k != "final_estimates"}
    print(json.dumps(metrics, indent=2))
    if "final_estimates" in result.metrics:
        final = result.metrics["final_estimates"]
        print(f"final m^ = {final['m']:.4f} (true {final['m_true']}), "
              f"I^ = {final['I']:.5f} (true {final['I_true']})")
    for path in result.save(Path(args.out)):
        print(f"wrote {path}")
    return 0


def _bench(args) -> int:
    """Time the core's hot paths (rnea, controller step, plant substep, closed loop, MuJoCo,
    the paper run) in C++, and print the table."""
    from apfc import bench

    names = bench.ROBOTS if args.robot == "all" else (args.robot,)
    if args.repeats < 1 or args.iterations < 1:
        raise ValueError("--repeats and --iterations must be >= 1")
    document = bench.run(names, repeats=args.repeats, iterations=args.iterations)
    print(bench.format_table(document))
    if args.json:
        print(f"wrote {bench.write_json(document, args.json)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="apfc", description="Adaptive payload and friction compensation for robot arms")
    commands = parser.add_subparsers(dest="command", required=True)

    demo = commands.add_parser("demo", help=_demo.__doc__)
    demo.add_argument("--offset", type=float, nargs=3, default=(0.0, 0.0, 0.0),
                      metavar=("X", "Y", "Z"), help="payload COM in the tool flange frame [m]")
    demo.set_defaults(run=_demo)

    plot = commands.add_parser("plot-friction", help=_plot_friction.__doc__)
    plot.add_argument("--out", default="out/fig1_friction.png",
                      help="output path; .png and .svg are written")
    plot.add_argument("--joint", default="joint1", help="joint of the scenario (default joint1)")
    plot.add_argument("--scenario", default=None, help="scenario TOML (default: the paper's)")
    plot.set_defaults(run=_plot_friction)

    from apfc.simulation import CONTROLLERS, PLANTS

    rep = commands.add_parser("reproduce", help=_reproduce.__doc__)
    rep.add_argument("--scenario", default=None, help="scenario TOML (default: the paper's)")
    rep.add_argument("--robot", default=None, choices=("scara", "panda", "ur5"),
                     help="the shipped scenario of this robot (scara is the paper's)")
    rep.add_argument("--out", default=None,
                     help="directory for figures and logs (default: out/reproduce-SCENARIO)")
    rep.add_argument("--json", default=None, help="JSON summary (default: OUT/reproduce.json)")
    rep.add_argument("--plant", default="pinocchio", choices=PLANTS)
    rep.set_defaults(run=_reproduce)

    sim = commands.add_parser("simulate", help=_simulate.__doc__)
    sim.add_argument("scenario", help="scenario TOML")
    sim.add_argument("--controller", default="adaptive", choices=CONTROLLERS)
    sim.add_argument("--plant", default="pinocchio", choices=PLANTS)
    sim.add_argument("--out", default="out/simulate", help="directory for the logs")
    sim.set_defaults(run=_simulate)

    ben = commands.add_parser("bench", help=_bench.__doc__)
    ben.add_argument("--json", default=None, help="also write the figures to this JSON file")
    ben.add_argument("--robot", default="all", choices=("scara", "panda", "all"))
    ben.add_argument("--repeats", type=int, default=15,
                     help="timed repeats per figure; the median is reported (default 15)")
    ben.add_argument("--iterations", type=int, default=10000,
                     help="calls per repeat of the per-call loops (default 10000)")
    ben.set_defaults(run=_bench)

    from apfc import soak

    soak.configure(sub := commands.add_parser("soak", help=soak.run.__doc__))
    sub.set_defaults(run=soak.run)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ValueError as error:
        print(f"apfc {args.command}: error: {error}", file=sys.stderr)
        return 2
    except RuntimeError as error:  # a diverged simulation, named with its time and joint
        print(f"apfc {args.command}: {type(error).__name__}: {error}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
