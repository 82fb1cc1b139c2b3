"""`apfc init`: a commented scenario for any URDF arm that runs as it is (apfc.scenario.init);
with --list-frames, the robot's frames and joints instead, to choose --payload-frame and
--lock from."""

from __future__ import annotations

from apfc.scenario import init as init_scenario
NAME = "init"
HELP = ("write a commented scenario for a robot (built-in or URDF) with gains safe for the "
        "control period and the payload range")


def add_arguments(parser) -> None:
    init_scenario.configure(parser)
    parser.add_argument("--list-frames", action="store_true",
                        help="print every frame (name, type, parent joint) and every joint "
                             "of the robot, and write nothing")
    # -o is needed only to write a scenario: checked in run, so --list-frames goes without.
    for action in parser._actions:
        if action.dest == "out":
            action.required = False


def run(args) -> int:
    from apfc.errors import ScenarioError

    if args.list_frames:
        list_frames(args)
        return 0
    if args.out is None:
        raise ScenarioError("-o/--out is required: the scenario TOML to write")
    return init_scenario.run(args)


def list_frames(args) -> None:
    """The frames and joints of the robot --robot or --urdf names (locks applied)."""
    from pathlib import Path

    from apfc.robot import builtin as robots
    from apfc.robot import frame_table, read_urdf

    model = read_urdf(robots.urdf_path(args.robot) if args.robot else Path(args.urdf))
    table = frame_table(model, list(args.lock or []))
    width = max(len(name) for name, _, _ in table)
    print(f"{model.name}: {len(table)} frames (name, type, parent joint)")
    for name, kind, parent in table:
        print(f"  {name:<{width}}  {kind:<11}  {parent}")
    joints = sorted({parent for _, _, parent in table} - {"universe"},
                    key=[parent for _, _, parent in table].index)
    print(f"{len(joints)} joints: {', '.join(joints)}")


__all__ = ["HELP", "NAME", "add_arguments", "run"]
