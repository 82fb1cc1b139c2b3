"""`apfc simulate`: one controller on a scenario; a readable summary, the logs, and JSON
on request."""

from __future__ import annotations

import json
from pathlib import Path

from apfc.cli._common import check_writable_directory, check_writable_file, load_scenario

NAME = "simulate"
HELP = "run one controller on a scenario, print its tracking errors per joint and save its logs"


def add_arguments(parser) -> None:
    from apfc.controllers import registry
    from apfc.simulation import PLANTS

    parser.add_argument("scenario", help="scenario TOML file")
    # no choices=: the registry's names are checked at run time (a one-line error naming
    # the known ones), so that a controller registered later is accepted too
    parser.add_argument("--controller", default=registry.DEFAULT, metavar="NAME",
                        help="the control law, from apfc.controllers.registry: "
                             f"{', '.join(registry.names())} (docs/method.md §5-§9; "
                             f"{registry.DEFAULT}: the default law, {registry.PAPER}: the paper's)")
    parser.add_argument("--plant", default=None, choices=PLANTS,
                        help="the simulated arm (default: the scenario's `plant`, pinocchio)")
    parser.add_argument("--out", default="out/simulate",
                        help="directory for the logs (.npz and .json per run)")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the metrics as JSON to FILE ('-' for stdout alone)")
    parser.add_argument("--log", default=None, metavar="FILE",
                        help="also write what the arm's driver would record (measured "
                             "position and velocity, applied torque, the desired state and "
                             "the estimates, by joint name): .csv, or a ROS 2 bag .mcap/.db3 "
                             "(apfc.logs)")


def summary(scenario, result) -> str:
    """The run's metrics in words, one line per joint with its unit."""
    from apfc.robot.units import fmt, joint_units, position_unit_label

    units = joint_units(scenario.robot_model())
    m = result.metrics
    width = max(len(name) for name in result.joint_names)
    from apfc.controllers.registry import label

    lines = [f"{scenario.name}: {label(result.controller)} on the {result.plant} plant, "
             f"{fmt(result.t[-1] - result.t[0])} s",
             f"E_A = {fmt(m['E_A'])} ({position_unit_label(units)}: the paper's mean over joints),"
             " friction share of the effort " + (fmt(m['friction_share'], 3)
                                                  if m["friction_share"] is not None
                                                  else "undefined (no effort)"),
             "",
             f"  {'joint':<{width}}  {'E_A,i':>10}  {'rms |e|':>10}  {'max |e|':>10}  unit"]
    per_joint = m["per_joint"]
    for i, name in enumerate(result.joint_names):
        lines.append(f"  {name:<{width}}  {fmt(per_joint['E_A'][i]):>10}  "
                     f"{fmt(per_joint['rms_error'][i]):>10}  "
                     f"{fmt(per_joint['max_error'][i]):>10}  {units[i].position}")
    if "status" in m:  # apfc.simulation.status: ok, tracking_lost or estimates_runaway
        lines += ["", f"status: {m['status']}"
                      + (f" ({m['status_reason']})" if m["status_reason"] else "")]
    if "plant_tolerance" in m:
        from apfc.simulation import tolerance_summary

        lines += ["", "plant: " + tolerance_summary(m["plant_tolerance"])]
    if "final_estimates" in m:
        final = m["final_estimates"]
        lines += ["", f"final m^ = {fmt(final['m'])} kg (true {fmt(final['m_true'])}), "
                      f"I^ = {fmt(final['I'])} kg m^2 (true {fmt(final['I_true'])})"]
    return "\n".join(lines)


def metrics_document(result) -> dict:
    return {"scenario": result.scenario, "controller": result.controller,
            "plant": result.plant, "joint_names": result.joint_names,
            "metrics": result.metrics}


def run(args) -> int:
    from apfc.simulation import simulate
    from apfc.controllers import registry
    registry.get(args.controller)  # an unknown name: one line, before the scenario is read
    scenario = load_scenario(args.scenario)
    out = check_writable_directory(args.out, "--out")
    to_stdout = args.json == "-"
    if args.json and not to_stdout:
        check_writable_file(args.json, "--json")
    if args.log:
        from apfc.logs import log_format

        check_writable_file(args.log, "--log")
        log_format(args.log)
    result = simulate(scenario, args.controller, args.plant)
    written = result.save(out)
    if args.log:
        from apfc.logs import from_result, write_log

        written.append(write_log(args.log, from_result(result, scenario.reference_samples())))
    if to_stdout:  # machine-readable output alone on stdout
        print(json.dumps(metrics_document(result), indent=2))
        return 0
    print(summary(scenario, result))
    print()
    if args.json:
        Path(args.json).write_text(json.dumps(metrics_document(result), indent=2))
        written.append(Path(args.json))
    for path in written:
        print(f"wrote {path}")
    return 0
