"""The recommended variant's theta_FD face against the torque's variation (docs/soak.md,
"theta_FD's face"): short soaks of the PID and of `recommended` with theta_FD's upper
face at c D_FM for each c, on each scenario and sensing preset.

    python -m apfc.studies.soak_theta_fd_face [--minutes 3] [--faces 1 0.5 0.25 0]
"""

from __future__ import annotations

import argparse

from apfc.studies import soak
from apfc.scenario import Scenario
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.robot.units import fmt

SCENARIOS = SCENARIO_DIR


def face_cells(scenario: Scenario, sensing: str, faces, hours: float,
               tau_max) -> list[tuple[float, float]]:
    """Per face c: (E_A mean, torque variation / the PID's) of `recommended` with theta_FD's
    upper face at c D_FM, over a soak of `hours` under the sensing preset."""
    pid = soak.soak(scenario, "pid", sensing, hours, tau_max).torque_variation
    cells = []
    for face in faces:
        run = soak.soak(scenario, "recommended", sensing, hours, tau_max, face)
        cells.append((run.summary()["E_A_mean"], run.torque_variation / pid))
    return cells


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=3.0)
    parser.add_argument("--faces", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.0])
    parser.add_argument("--scenarios", nargs="+", default=["paper_scara", "panda"])
    parser.add_argument("--sensing", nargs="+", default=["coarse", "good"])
    args = parser.parse_args(argv)
    hours = args.minutes / 60.0
    print("| soak | " + " | ".join(f"c = {fmt(c)}: E_A, TV/PID" for c in args.faces) + " |")
    print("|---|" + "---|" * len(args.faces))
    for name in args.scenarios:
        scenario = Scenario.from_toml(SCENARIOS / f"{name}.toml")
        tau_max = soak.torque_limits(scenario)
        for sensing in args.sensing:
            cells = [f"{fmt(e, 3)}, {fmt(ratio, 3)}"
                     for e, ratio in face_cells(scenario, sensing, args.faces, hours, tau_max)]
            print(f"| {name}, {sensing} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
