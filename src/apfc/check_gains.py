"""`apfc check-gains SCENARIO`: each joint's stability margin for each controller in the
sampled loop (apfc.gains), with the payload anywhere in [0, scale x nominal]."""

from __future__ import annotations

import sys


def configure(parser) -> None:
    parser.add_argument("scenario", help="scenario TOML")
    parser.add_argument("--payload-scale", type=float, default=2.0,
                        help="check payloads in [0, SCALE x the scenario's]")
    parser.add_argument("--delay", action="store_true", default=None,
                        help="also assume one period of computation delay")
    parser.add_argument("--controller", action="append", default=None, metavar="NAME",
                        help="check this controller (apfc.registry; repeat for more; 'all': "
                             "every one). Default: pid, model_based and the default law "
                             "adaptive, the laws a user runs without choosing (the paper's "
                             "law, adaptive_paper, keeps the paper's gains whatever they give)")


def run(args) -> int:
    """Print each joint's gain margin per controller; exit 1 naming the unsafe ones."""
    from apfc.gains import REQUIRED_MARGIN, check_scenario
    from apfc.scenario import Scenario

    from apfc import registry

    names = args.controller or ["pid", "model_based", registry.DEFAULT]
    if "all" in names:
        names = list(registry.names())
    for name in names:
        registry.get(name)  # an unknown name: one line naming the known ones
    report = check_scenario(Scenario.from_toml(args.scenario), args.payload_scale,
                            delay=bool(args.delay), controllers=names)
    print(report.format())
    for loop in report.unsafe:
        print(f"apfc check-gains: unsafe: {loop.controller} joint {loop.joint}: {loop.gain} "
              f"(gain margin {loop.margin:.3g} < {REQUIRED_MARGIN:g}; {loop.detail})", file=sys.stderr)
    return 1 if report.unsafe else 0
