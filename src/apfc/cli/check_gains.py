"""`apfc check-gains SCENARIO`: each joint's stability margin for each controller in the
sampled loop (apfc.gains), with the payload anywhere in [0, scale x nominal]; one verdict
line, and the parts of the scenario's law that the check does not cover."""

from __future__ import annotations

import sys

import numpy as np


def configure(parser) -> None:
    parser.add_argument("scenario", help="scenario TOML")
    parser.add_argument("--payload-scale", type=float, default=2.0,
                        help="check payloads in [0, SCALE x the scenario's]")
    parser.add_argument("--delay", action="store_true", default=None,
                        help="also assume one period of computation delay")
    parser.add_argument("--controller", action="append", default=None, metavar="NAME",
                        help="check this controller (apfc.controllers.registry; repeat for more; 'all': "
                             "every one). Default: pid, model_based and the default law "
                             "adaptive, the laws a user runs without choosing (the paper's "
                             "law, adaptive_paper, keeps the paper's gains whatever they give)")


def not_covered(scenario, delay: bool = False, controllers=("adaptive",)) -> list[str]:
    """The settings of `scenario` whose effect on the loop apfc.gains.check does not model
    (it checks the PID, the model-based law and the adaptive laws' sliding, payload and
    static-friction loops, optionally with one period of delay). The default law's settings
    are those it derives (apfc.controllers.variants.default_modifications), the others' their table's."""
    from apfc.controllers import registry, variants
    laws = []
    if registry.DEFAULT in controllers:
        laws.append(variants.default_modifications(scenario))
    if any(name in controllers for name in registry.adaptive_names() if name != registry.DEFAULT):
        laws.append(scenario.controllers.adaptive.model_dump())
    a = {name: any(law.get(name) not in (None, False, "none", "gradient", "measured")
                   for law in laws)
         for name in ("composite", "regressor", "leakage")}
    a["least_squares"] = any(law.get("composite")
                             and law.get("composite_gain") in ("least_squares", "information")
                             for law in laws)
    a["leakages"] = sorted({law.get("leakage") for law in laws} - {None, "none"})
    parts = []
    if "friction_feedforward" in controllers:
        parts.append("the friction feedforward's model error against the plant's friction, a "
                     "bounded disturbance rather than a loop gain "
                     "(controllers.friction_feedforward.model)")
    if a["composite"]:
        parts.append("the composite adaptation (controllers.adaptive.composite)")
    if a["least_squares"]:
        parts.append("the least-squares gain P(t) beyond P(0) (controllers.adaptive.composite_gain)")
    if a["regressor"]:
        parts.append("the desired-state regressor and its feedback k_e "
                     "(controllers.adaptive.regressor)")
    for leakage in a["leakages"]:
        parts.append(f"the {leakage}-modification (controllers.adaptive.leakage)")
    sensing = scenario.sensing
    if sensing is not None:
        if sensing.delay > (1 if delay else 0):
            parts.append(f"a sensing delay of {sensing.delay} period(s) (sensing.delay"
                         + ("" if delay else "; --delay checks one") + ")")
        if sensing.velocity != "exact" or any(np.atleast_1d(sensing.velocity_filter)):
            parts.append("the velocity estimate and its filter (sensing.velocity, "
                         "sensing.velocity_filter)")
    if scenario.actuation is not None:
        parts.append("the torque and rate limits ([actuation])")
    return parts


def run(args) -> int:
    """Print each joint's gain margin per controller and one verdict line; exit 1 naming
    the unsafe ones."""
    from apfc.gains import REQUIRED_MARGIN, check_scenario
    from apfc.scenario import Scenario
    from apfc.robot.units import fmt
    from apfc.controllers import registry
    names = args.controller or ["pid", "model_based", registry.DEFAULT]
    if "all" in names:
        names = list(registry.names())
    for name in names:
        registry.get(name)  # an unknown name: one line naming the known ones
    scenario = Scenario.from_toml(args.scenario)
    report = check_scenario(scenario, args.payload_scale, delay=bool(args.delay),
                            controllers=names)
    print(report.format())
    for part in not_covered(scenario, bool(args.delay), names):
        print(f"not covered by this check: {part}")
    print(report.verdict())
    for loop in report.unsafe:
        print(f"apfc check-gains: unsafe: {loop.controller} joint {loop.joint}: {loop.gain} "
              f"(gain margin {fmt(loop.margin, 3)} < {fmt(REQUIRED_MARGIN)}; "
              f"{loop.detail})", file=sys.stderr)
    return 1 if report.unsafe else 0


NAME = "check-gains"
HELP = ("print each joint's stability margin per controller at the control period; exit 1 "
        "naming the joint and the gain when unsafe")
add_arguments = configure

__all__ = ["HELP", "NAME", "add_arguments", "run"]
