"""Shipped scenario files (read them with apfc.Scenario.from_toml).

`SCENARIOS` maps a robot name to its shipped scenario: the paper's experiment (docs/method.md §8)
on the SCARA, and the same experiment, built with the same rules, on a Panda and a UR5."""

from __future__ import annotations

from pathlib import Path

SCENARIO_DIR = Path(__file__).parent
PAPER_SCARA = SCENARIO_DIR / "paper_scara.toml"
PANDA = SCENARIO_DIR / "panda.toml"
UR5 = SCENARIO_DIR / "ur5.toml"

#: robot name -> its shipped scenario file (`apfc reproduce --robot NAME`)
SCENARIOS = {"scara": PAPER_SCARA, "panda": PANDA, "ur5": UR5}
