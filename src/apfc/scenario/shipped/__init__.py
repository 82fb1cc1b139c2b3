"""Shipped scenario files (read them with apfc.Scenario.from_toml).

`SCENARIOS` maps a robot name to its shipped scenario: the paper's experiment (docs/method.md §8)
on the SCARA, and the same experiment, built with the same rules, on a Panda and a UR5."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from apfc.scenario import Scenario

SCENARIO_DIR = Path(__file__).parent
PAPER_SCARA = SCENARIO_DIR / "paper_scara.toml"
PANDA = SCENARIO_DIR / "panda.toml"
UR5 = SCENARIO_DIR / "ur5.toml"

#: robot name -> its shipped scenario file (`apfc reproduce --robot NAME`)
SCENARIOS = {"scara": PAPER_SCARA, "panda": PANDA, "ur5": UR5}
PICK_AND_PLACE = SCENARIO_DIR / "pick_and_place.toml"
# paper_scara at 1.75x speed, 0.75x friction: where the PID loses to the model-based controller
PAPER_ORDERING_SCARA = SCENARIO_DIR / "paper_ordering_scara.toml"

# Sensing presets (docs/method.md §9), a [sensing] table to put into any scenario with
# `with_sensing`. Revolute joints get the angle per count, prismatic joints the length.
#  good:   17-bit motor encoders behind a 50:1 gear, 2 pi / 2^17 / 50 rad on the link
#          (a 20 mm-lead ball screw, 0.02 / 2^17 m, on a prismatic joint); velocity by
#          backward difference through a 200 Hz first-order low-pass.
#  coarse: 14-bit link-side encoders, 2 pi / 2^14 rad, 20 um on a prismatic joint;
#          backward difference through the same 200 Hz low-pass.
# Both at the scenario's control period (1 kHz in the shipped ones), without noise.
#  <preset>_delay<k>: the same, with k control periods between the measurement and the
#          torque (sensing.delay): a bus and a computation that take a period each.
#  <preset>_compensated: the same encoders, the velocity's lag compensated to second order
#          (v^ + delta a_d - delta_2 j_d, docs/method.md §9.2, step 4c; first order until
#          2026-12-18); the coarse one through a 50 Hz low-pass instead of 200 Hz:
#          at 200 Hz a 14-bit encoder's count per period (0.38 rad/s at 1 kHz) reaches the
#          torque as noise; with the lag compensated the 50 Hz filter tracks better (a scan
#          of the cutoff: docs/drift.md, "Sensing whose velocity estimate is compensated").
SENSING_PRESETS = {
    "good": {"revolute": 2 * math.pi / 2**17 / 50, "prismatic": 0.02 / 2**17,
             "velocity": "difference", "velocity_filter": 200.0},
    "coarse": {"revolute": 2 * math.pi / 2**14, "prismatic": 20e-6,
               "velocity": "difference", "velocity_filter": 200.0},
}
SENSING_PRESETS.update({f"{base}_delay{k}": {**SENSING_PRESETS[base], "delay": k}
                        for base, k in (("good", 1), ("coarse", 1), ("coarse", 2))})
SENSING_PRESETS.update({
    "good_compensated": {**SENSING_PRESETS["good"], "velocity_lag_compensation": True,
                         "velocity_lag_order": 2},
    "coarse_compensated": {**SENSING_PRESETS["coarse"], "velocity_filter": 50.0,
                           "velocity_lag_compensation": True, "velocity_lag_order": 2},
})


def sensing_table(preset: str, prismatic: list[bool]) -> dict:
    """The [sensing] table of `preset` for joints of which `prismatic` says which slide."""
    if preset not in SENSING_PRESETS:
        raise ValueError(f"unknown sensing preset {preset!r}; known: {', '.join(SENSING_PRESETS)}")
    p = SENSING_PRESETS[preset]
    table = {"encoder_resolution": [p["prismatic"] if slide else p["revolute"] for slide in prismatic],
             "velocity": p["velocity"], "velocity_filter": p["velocity_filter"]}
    if p.get("delay"):
        table["delay"] = p["delay"]
    if p.get("velocity_lag_compensation"):
        table["velocity_lag_compensation"] = True
        table["velocity_lag_order"] = p["velocity_lag_order"]
    return table


def with_sensing(path, preset: str | None):
    """The scenario file at `path` with the [sensing] table of `preset` (None: as it is).
    The name gets the suffix "_<preset>"."""
    scenario = Scenario.from_toml(path)
    if preset is None:
        return scenario
    model = scenario.robot_model().pinocchio_model()
    prismatic = ["P" in model.joints[j].shortname() for j in range(1, model.njoints)]
    document = tomllib.loads(Path(path).read_text())
    document["sensing"] = sensing_table(preset, prismatic)
    document["name"] = f"{document['name']}_{preset}"
    return Scenario.from_dict(document, source=Path(path))
