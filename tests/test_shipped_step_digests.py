"""The shipped plant step's runs bit for bit (issue 21's cost cuts: the LuGre partials'
single exp and reuse, the unrolled Cholesky, the plant's own copies and q + dq). The
digests of q, v, tau, tau_F and z at every control instant, and E_A, were written by the
build before those cuts (main at 1c389bb; the same runs' digests, with S, V, the estimates
and the metrics too, were compared against it over 94 runs, both plants, both methods).
The cases: the SCARA's setting of then (rosenbrock2, 2 substeps, TWO_SUBSTEPS) on both
plants, one substep with a tolerance (the SCARA's shipped setting since 2026-12-18), and a
drifting friction (thermal, wear and an event that changes the parameters mid-run, after
which no partial computed before it may be reused)."""

import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from apfc.scenario import Scenario, friction_drift
from apfc.scenario.shipped import SCENARIO_DIR
from apfc.simulation import simulate

GOLDEN = Path(__file__).parent / "data" / "shipped_step_runs.json"
DRIFT = {"friction_thermal": {"time_constant": 0.05, "resistance": 5.0, "copper_loss": 1e-3},
         "friction_wear": {"Fc": 0.5},
         "friction_events": [{"t": 0.1, "joint": "joint1", "Fv": 0.5}]}
# The SCARA's shipped timing when the digests were written (None: the field removed)
TWO_SUBSTEPS = {"plant_step": 5e-4, "plant_tolerance": None}
# (label, scenario, [timing] changes, other tables, controller, plant)
CASES = [
    ("paper_scara-adaptive_paper-pinocchio", "paper_scara", TWO_SUBSTEPS, {}, "adaptive_paper",
     "pinocchio"),
    ("paper_scara-adaptive_paper-mujoco", "paper_scara", TWO_SUBSTEPS, {}, "adaptive_paper",
     "mujoco"),
    ("paper_scara-tolerance-pinocchio", "paper_scara",
     {"plant_step": 1e-3, "plant_tolerance": 1e-3}, {}, "adaptive", "pinocchio"),
    ("paper_scara-drift-pinocchio", "paper_scara", {**TWO_SUBSTEPS, "duration": 0.6}, DRIFT,
     "adaptive", "pinocchio"),
    ("paper_scara-drift-mujoco", "paper_scara", {**TWO_SUBSTEPS, "duration": 0.6}, DRIFT,
     "adaptive", "mujoco"),
    ("ur5-adaptive-pinocchio", "ur5", {}, {}, "adaptive", "pinocchio"),
]


def run_digest(case) -> tuple[str, str]:
    _, name, timing, tables, controller, plant = case
    path = SCENARIO_DIR / f"{name}.toml"
    document = tomllib.loads(path.read_text())
    timing = {**document["timing"], **timing}
    document["timing"] = {key: value for key, value in timing.items() if value is not None}
    document.update(tables)
    if controller == "adaptive":
        # the default law as it was when the digests were written: its least-squares gain
        # in covariance form (since 2026-12-17 the default keeps it in information form,
        # docs/default-law.md; these cases check the plant's step, not the law)
        document["controllers"]["adaptive"].update(
            composite=True, composite_friction=True, composite_step="implicit",
            composite_gain="least_squares")
    result = simulate(Scenario.from_dict(document, source=path), controller, plant)
    h = hashlib.sha256()
    for key in ("q", "v", "tau", "tau_F", "z"):
        h.update(np.ascontiguousarray(getattr(result, key), dtype="<f8").tobytes())
    return h.hexdigest(), float(result.metrics["E_A"]).hex()


@pytest.mark.parametrize("case", CASES, ids=lambda c: c[0])
def test_the_shipped_step_reproduces_the_runs_before_the_cuts_bit_for_bit(case, monkeypatch):
    # The drift's scales at every control instant, as before the refresh tolerance
    # (docs/method.md §12.4; tests/test_friction_drift.py checks the tolerance itself).
    monkeypatch.setattr(friction_drift, "REFRESH_TOLERANCE", 0.0)
    golden = {g["case"]: g for g in json.loads(GOLDEN.read_text())}[case[0]]
    sha256, E_A = run_digest(case)
    assert E_A == golden["E_A"]
    assert sha256 == golden["sha256"]
