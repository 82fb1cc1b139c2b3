"""`apfc plot-friction`: the paper's Fig. 1 for one joint of a scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from apfc.cli._common import check_writable_file, load_scenario

NAME = "plot-friction"
HELP = "draw the paper's Fig. 1 (static friction and its two-line model, " \
       "docs/method.md §3) for one joint of a scenario"


def add_arguments(parser) -> None:
    parser.add_argument("--out", default="out/fig1_friction.png",
                        help="output path; a .png and an .svg are written")
    parser.add_argument("--joint", default="joint1", help="joint of the scenario")
    parser.add_argument("--scenario", default=None,
                        help="scenario TOML (default: the paper's, paper_scara)")


def run(args) -> int:
    from apfc import figures

    out = check_writable_file(Path(args.out), "--out")
    figure, model = figures.scenario_friction(load_scenario(args.scenario), args.joint)
    written = figures.save(figure, out)
    print(f"{args.joint}: theta_FS = {np.array2string(model.theta_FS, precision=4)}")
    print(f"v_sw = {model.v_sw} (Stribeck vs = {model.lugre.vs})")
    for path in written:
        print(f"wrote {path}")
    return 0
