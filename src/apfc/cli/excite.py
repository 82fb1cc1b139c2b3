"""`apfc excite`: a scenario that runs an identification motion on the same arm."""

from __future__ import annotations

import tomllib
from pathlib import Path

from apfc.cli._common import check_writable_file, load_scenario

NAME = "excite"
HELP = ("write a scenario that runs an identification motion (friction segments per "
        "joint, then an exciting trajectory for the payload), its reference as CSV beside it")


def add_arguments(parser) -> None:
    parser.add_argument("scenario", help="the scenario of the arm (robot, limits, priors)")
    parser.add_argument("-o", "--out", required=True, help="the scenario TOML to write")
    parser.add_argument("--sensing", default=None, choices=("good", "coarse"),
                        help="put this sensing preset (apfc.scenario.shipped) into the scenario "
                             "(default: the scenario's own [sensing])")
    presliding = parser.add_mutually_exclusive_group()
    presliding.add_argument("--presliding", action="store_true",
                            help="append a small-amplitude pre-sliding segment per joint, for "
                                 "sigma0 and sigma1 (docs/identification.md)")
    presliding.add_argument("--presliding-only", action="store_true",
                            help="write the pre-sliding segments alone (no friction runs, no "
                                 "payload segment): for `apfc identify --presliding-only` "
                                 "with the static friction already known")
    parser.add_argument("--seed", type=int, default=0,
                        help="the seed of the exciting trajectory's random starts")


def run(args) -> int:
    import tomli_w

    from apfc.identify.excitation import design
    from apfc.robot.units import fmt
    from apfc.scenario import Scenario
    from apfc.scenario.shipped import sensing_table

    scenario = load_scenario(args.scenario)
    out = check_writable_file(args.out, "--out")
    csv_path = out.with_name(out.stem + "_reference.csv")
    check_writable_file(csv_path, "--out")
    mode = "only" if args.presliding_only else "append" if args.presliding else None
    excitation = design(scenario, seed=args.seed, presliding=mode)
    document = tomllib.loads(Path(scenario.source).read_text())
    if document.get("robot", {}).get("urdf"):
        urdf = (Path(scenario.source).parent / document["robot"]["urdf"]).resolve()
        document["robot"]["urdf"] = str(urdf)
    document["name"] = f"{scenario.name}_excite"
    document["description"] = (f"Identification motion for {scenario.name} (apfc excite): "
                               + ", ".join(f"{label} {fmt(t0)}-{fmt(t1)} s"
                                           for label, t0, t1 in _merged(excitation.segments)))
    document["reference"] = {"kind": "csv", "path": csv_path.name}
    document.setdefault("timing", {})["duration"] = excitation.reference.duration
    document.pop("payload_events", None)
    if args.sensing:
        model = scenario.robot_model().pinocchio_model()
        prismatic = ["P" in model.joints[j].shortname() for j in range(1, model.njoints)]
        document["sensing"] = sensing_table(args.sensing, prismatic)
    excitation.reference.to_csv(csv_path)
    out.write_text("# Written by apfc excite: run it with `apfc simulate THIS --controller pid "
                   "--log run.mcap`\n# (or play the reference CSV on the arm), then "
                   "`apfc identify run.mcap --scenario THIS -o identified.toml`.\n"
                   + tomli_w.dumps(document))
    Scenario.from_toml(out)  # it loads as written
    runs = sum(label.startswith("friction") for label, *_ in excitation.segments)
    parts = ([f"{runs} friction runs, then the payload segment"] if mode != "only" else []) \
        + ([f"{robot_joints(excitation)} pre-sliding segments"] if mode else [])
    print(f"identification motion: {fmt(excitation.reference.duration)} s "
          f"({', then '.join(parts)})")
    if mode != "only":
        print(f"payload regressor condition number: {fmt(excitation.condition_number, 3)} "
              f"(a random motion's: {fmt(excitation.random_condition_number, 3)})")
    if mode:
        from apfc.identify.excitation import presliding_amplitude

        robot = scenario.robot_model()
        for j, name in enumerate(robot.joint_names):
            reference, motion = presliding_amplitude(scenario, robot, excitation.home, j)
            print(f"  {name}: pre-sliding reference amplitude {fmt(reference, 3)}, expected "
                  f"motion {fmt(motion, 3)} (the prior's linearised loop)")
    for name, speeds in excitation.speeds.items():
        print(f"  {name}: speeds " + ", ".join(f"{fmt(s, 3)}" for s in speeds))
    print(f"wrote {out}\nwrote {csv_path}")
    return 0


def robot_joints(excitation) -> int:
    return sum(label.startswith("presliding") for label, *_ in excitation.segments)


def _merged(segments):
    """One entry per joint's friction runs, and the payload segment."""
    merged = []
    for label, t0, t1 in segments:
        key = " ".join(label.split()[:2])
        if merged and merged[-1][0] == key:
            merged[-1] = (key, merged[-1][1], t1)
        else:
            merged.append((key, t0, t1))
    return merged
