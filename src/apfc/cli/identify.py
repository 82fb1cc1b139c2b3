"""`apfc identify`: friction per joint and direction, and the payload, from a log."""

from __future__ import annotations

import json
import time
from pathlib import Path

from apfc.cli._common import check_writable_file, load_scenario

NAME = "identify"
HELP = ("identify each joint's static friction and the payload from a log (.csv, .mcap, "
        ".db3), with standard errors; write them as scenario tables")


def add_arguments(parser) -> None:
    parser.add_argument("log", help="the log: CSV or a ROS 2 bag (apfc.logs)")
    parser.add_argument("--scenario", required=True,
                        help="the scenario that gives the robot (URDF, lock, payload frame "
                             "and offset, rotor inertia) and the priors")
    parser.add_argument("-o", "--out", required=True, help="identified.toml to write")
    parser.add_argument("--figure", default=None, metavar="FILE.png",
                        help="also draw the friction points and fitted curves per joint")
    parser.add_argument("--json", default=None, metavar="FILE",
                        help="also write the estimates, standard errors and timing as JSON")
    parser.add_argument("--cutoff", type=float, default=8.0,
                        help="the zero-phase low-pass on positions and torques, Hz (0: off, "
                             "for a noise-free or already filtered log)")
    parser.add_argument("--effort-sampled", action="store_true",
                        help="the effort is sampled at each time stamp (a torque sensor); by "
                             "default it is the torque held until the next sample (a "
                             "command, as apfc simulate logs it)")
    parser.add_argument("--no-payload", action="store_true",
                        help="keep the scenario's payload; identify the friction only")
    parser.add_argument("--presliding-cutoff", type=float, default=None, metavar="HZ",
                        help="the low-pass of the pre-sliding fit (default 20 Hz, 10 x the "
                             "segment's frequency; 0 with --cutoff 0)")
    parser.add_argument("--presliding-only", action="store_true",
                        help="fit sigma0 and sigma1 alone, from the log's pre-sliding "
                             "segments (apfc excite --presliding-only), with the static "
                             "friction and the payload of --scenario")
    parser.add_argument("--fit-offset", action="store_true",
                        help="also fit the payload's centre of mass (its offset in the payload "
                             "frame) with m and I, each with its standard error")


def run(args) -> int:
    from apfc.identify import identify
    from apfc.identify import report
    from apfc.logs import read_log
    from apfc.robot.units import fmt

    scenario = load_scenario(args.scenario)
    outputs = [check_writable_file(args.out, "--out")]
    for option, value in (("--figure", args.figure), ("--json", args.json)):
        if value:
            outputs.append(check_writable_file(value, option))
    robot = scenario.robot_model()
    started, cpu = time.perf_counter(), time.process_time()
    log = read_log(args.log, robot.joint_names, ignore=_locked(scenario),
                   desired=args.presliding_only)
    read_s, read_cpu = time.perf_counter() - started, time.process_time() - cpu
    if args.presliding_only:
        return _presliding_only(args, scenario, robot, log, outputs, started, cpu, read_s,
                                read_cpu)
    ident = identify(log, robot, prior=(scenario.payload.mass, scenario.payload.inertia),
                     cutoff=args.cutoff, identify_payload=not args.no_payload,
                     effort_held=not args.effort_sampled,
                     fit_offset=args.fit_offset and not args.no_payload)
    from apfc.identify import presliding

    static = [[ident.curve(j, d) for d in (0, 1)] for j in range(len(ident.joint_names))]
    priors = report.prior_sigmas(scenario, ident.joint_names,
                                 [max(ident.friction[j, :, 1]) for j in range(len(static))])
    fits = presliding.identify(log, robot, static, (ident.mass, ident.inertia), priors,
                               cutoff=_presliding_cutoff(args),
                               effort_held=not args.effort_sampled, where=f"log {args.log}")
    fit_s = time.perf_counter() - started - read_s
    fit_cpu = time.process_time() - cpu - read_cpu
    v_max = {f.joint: list(f.v_max) if isinstance(f.v_max, list) else [f.v_max] * 2
             for f in scenario.friction}
    doc = report.document(ident, scenario, v_max or None, fits)
    text = report.toml_text(doc, ident, scenario.name)
    Path(args.out).write_text(text)
    print(f"{len(ident.points)} steady segments, {ident.dynamic_rows} dynamic rows from "
          f"{fmt(ident.log_duration)} s of log (read {fmt(read_s)} s, fit {fmt(fit_s)} s; CPU "
          f"{fmt(read_cpu)} s and {fmt(fit_cpu)} s)")
    if doc["identification"]["mass_error"] >= 0:
        print(f"payload: m = {fmt(ident.mass, 5)} ± {fmt(ident.mass_error, 2)} kg, "
              f"I = {fmt(ident.inertia, 5)} ± {fmt(ident.inertia_error, 2)} kg m^2")
    if ident.payload_offset is not None:
        fit = ident.payload_offset
        print("payload with its offset: c = [" + ", ".join(
            f"{fmt(x, 4)} ± {fmt(e, 2)}" for x, e in zip(fit.offset, fit.offset_error))
            + f"] m, m = {fmt(fit.mass, 5)} ± {fmt(fit.mass_error, 2)} kg, "
            f"I = {fmt(fit.inertia, 5)} ± {fmt(fit.inertia_error, 2)} kg m^2")
    width = max(len(n) for n in ident.joint_names)
    print(f"  {'joint':<{width}}  dir  {'Fc':>9} {'Fs':>9} {'vs':>9} {'Fv':>9}   (± 1 SE)")
    for j, name in enumerate(ident.joint_names):
        for d, word in ((0, "+"), (1, "-")):
            f, e = ident.friction[j, d], ident.friction_error[j, d]
            print(f"  {name:<{width}}   {word}   " + " ".join(f"{fmt(x):>9}" for x in f)
                  + "   ± " + " ".join(f"{fmt(x, 2)}" for x in e))
    _print_presliding(fits, fmt)
    if args.figure:
        truth = scenario.friction_models() or None
        report.figure(ident, args.figure, truth=None if truth is None else truth)
    _write_json_and_list(args, scenario, doc, outputs, read_s, fit_s, read_cpu, fit_cpu)
    return 0


def _write_json_and_list(args, scenario, doc, outputs, read_s, fit_s, read_cpu, fit_cpu):
    """--json (the identified document with the read and fit times), then the files written."""
    if args.json:
        Path(args.json).write_text(json.dumps(
            {"scenario": scenario.name, "log": str(args.log), "read_seconds": read_s,
             "fit_seconds": fit_s, "read_cpu_seconds": read_cpu, "fit_cpu_seconds": fit_cpu,
             **doc}, indent=2, default=float))
    for path in outputs:
        print(f"wrote {path}")


def _presliding_cutoff(args) -> float:
    from apfc.errors import ApfcInputError
    from apfc.identify.presliding import CUTOFF

    value = args.presliding_cutoff
    if value is None:
        return 0.0 if args.cutoff == 0 else CUTOFF
    if not (value >= 0 and value < float("inf")):
        raise ApfcInputError(f"--presliding-cutoff must be a frequency >= 0 Hz (0: no "
                             f"filter), got {value}")
    return value


def _print_presliding(fits, fmt) -> None:
    for name, fit in fits.items():
        if isinstance(fit, str):
            print(f"  {name}: sigma0, sigma1 not identified (the priors are kept): {fit}")
            continue
        marks = {k: "" if fit.identified.get(k) else " (not identified: the prior is kept)"
                 for k in ("sigma0", "sigma1")}
        print(f"  {name}: sigma0 = {fmt(fit.sigma0, 5)} ± {fmt(fit.sigma0_error, 2)}"
              f"{marks['sigma0']}, sigma1 = {fmt(fit.sigma1, 5)} ± {fmt(fit.sigma1_error, 2)}"
              f"{marks['sigma1']} from the pre-sliding segment {fmt(fit.t0, 4)}-"
              f"{fmt(fit.t1, 4)} s ({fmt(fit.counts, 3)} counts of motion)"
              + (f"; {fit.why}" if fit.why else ""))


def _presliding_only(args, scenario, robot, log, outputs, started, cpu, read_s, read_cpu):
    """apfc identify --presliding-only: sigma0 and sigma1 from the pre-sliding segments, with
    the scenario's static friction and payload."""
    import tomli_w

    from apfc.errors import ScenarioError
    from apfc.identify import presliding, report
    from apfc.identify.fit import position_resolution, uniform_samples
    from apfc.robot.units import fmt

    names = list(robot.joint_names)
    prior = {f.joint: f for f in scenario.friction}
    missing = [n for n in names if n not in prior]
    if missing:
        raise ScenarioError(f"--presliding-only needs the static friction of every joint in "
                            f"--scenario {args.scenario}; it has none for {', '.join(missing)}")
    static = [[(prior[n].Fc[d], prior[n].Fs[d], prior[n].vs[d], prior[n].Fv[d]) for d in (0, 1)]
              for n in names]
    priors = [(float(prior[n].sigma0), float(prior[n].sigma1)) for n in names]
    fits = presliding.identify(log, robot, static, (scenario.payload.mass,
                                                    scenario.payload.inertia), priors,
                               cutoff=_presliding_cutoff(args),
                               effort_held=not args.effort_sampled, where=f"log {args.log}",
                               require=True)
    fit_s = time.perf_counter() - started - read_s
    fit_cpu = time.process_time() - cpu - read_cpu
    _, _, (q,) = uniform_samples(log.t - log.t[0], log.position)
    doc = report.presliding_document(scenario, names, fits, log.duration, position_resolution(q))
    Path(args.out).write_text(
        f"# Identified by apfc identify --presliding-only from a {fmt(log.duration, 4)} s log of "
        f"scenario {scenario.name!r}:\n# sigma0 and sigma1 where "
        "[[identification.presliding]] says so; Fc, Fs, vs, Fv are the scenario's (NOT "
        "identified here).\n" + tomli_w.dumps(doc))
    print(f"pre-sliding fit of {fmt(log.duration)} s of log (read {fmt(read_s)} s, fit "
          f"{fmt(fit_s)} s; CPU {fmt(read_cpu)} s and {fmt(fit_cpu)} s); the static friction "
          "and the payload are the scenario's")
    _print_presliding(fits, fmt)
    if args.figure:
        print("note: --figure draws the static friction fit, which --presliding-only does "
              "not make; no figure written")
        outputs = [o for o in outputs if str(o) != str(args.figure)]
    _write_json_and_list(args, scenario, doc, outputs, read_s, fit_s, read_cpu, fit_cpu)
    return 0


def _locked(scenario):
    lock = scenario.robot.lock
    return tuple(lock) if isinstance(lock, list) else tuple(lock.keys())
