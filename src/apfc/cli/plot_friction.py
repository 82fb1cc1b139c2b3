"""`apfc plot-friction`: the paper's Fig. 1 for one joint of a scenario."""

from __future__ import annotations

from pathlib import Path

from apfc.cli._common import check_writable_file, load_scenario

NAME = "plot-friction"
HELP = "draw the paper's Fig. 1 (static friction and its two-line model, " \
       "docs/method.md §3) for one joint of a scenario"


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="out/fig1_friction.png",
                        help="output path; a .png and an .svg are written")
    parser.add_argument("--joint", default=None,
                        help="joint of the scenario (default: its first joint with friction)")
    parser.add_argument("--scenario", default=None,
                        help="scenario TOML (default: the paper's, paper_scara)")


def run(args) -> int:
    from apfc import figures
    from apfc.robot.units import fmt

    out = check_writable_file(Path(args.out), "--out")
    scenario = load_scenario(args.scenario)
    joint = args.joint or default_joint(scenario)
    figure, model = figures.scenario_friction(scenario, joint)
    written = figures.save(figure, out)
    print(f"{joint}: theta_FS = {fmt(model.theta_FS)}")
    print(f"v_sw = {fmt(model.v_sw)} (Stribeck vs = {fmt(model.lugre.vs)})")
    for path in written:
        print(f"wrote {path}")
    return 0


def default_joint(scenario) -> str:
    """The scenario's first joint (in the robot's order) that has friction."""
    with_friction = {spec.joint for spec in scenario.friction}
    for joint in scenario.robot_model().joint_names:
        if joint in with_friction:
            return joint
    raise ValueError(f"scenario {scenario.name!r} has no friction to plot")
