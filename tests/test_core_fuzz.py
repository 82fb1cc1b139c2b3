"""Fuzz tests of every `apfc._core` entry point (issue 18): hypothesis draws the shapes and
values of each call of the catalog in apfc.studies.fuzz_core (wrong sizes, NaN, inf,
1e308, 5e-324, negative and huge counts), and every call must end in an allowed outcome:
it returns something that passes its check (no step "ok" with a NaN torque, no returned
run with a non-finite state), or raises ValueError / TypeError, or SimulationDiverged. A
crash kills the test run, which is a failure too.

Bounded in time: a fixed number of examples per entry point, no deadline per example.
Calls that once failed are kept below as regressions, replayed by their (case, seed) with
the numpy generator the measurement uses (python -m apfc.studies.fuzz_core).
"""

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from apfc.studies.fuzz_core import CASES, NumpyDraw, run_case

class HypothesisDraw:
    """The catalog's choices drawn by hypothesis (so that a failure shrinks). Each example
    has its own share of adversarial choices, as in the measurement."""

    def __init__(self, data):
        self.data = data
        self.level = data.draw(st.sampled_from([0.0, 0.05, 0.2, 0.5]))

    def integer(self, low, high):
        return self.data.draw(st.integers(low, high))

    def choice(self, options):
        return self.data.draw(st.sampled_from(list(options)))

    def real(self):
        return self.data.draw(st.floats(-1.0, 1.0))

    def bad(self):
        return self.level > 0 and self.data.draw(st.floats(0.0, 1.0)) < self.level


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=40, deadline=None, derandomize=False,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=st.data())
def test_core_entry_point(case, data):
    assert run_case(case, HypothesisDraw(data)) in ("returned", "refused", "diverged")


def test_every_entry_point_is_fuzzed():
    """The catalog reaches every public callable of _core (a new binding needs a case)."""
    from apfc import _core

    reached = {
        "RobotCore", "LuGreCore", "DirectionalFriction", "piecewise_from_lugre", "xi_FS",
        "PidController", "PidGains", "ModelBasedController", "SlidingGains",
        "FrictionFeedforwardController",
        "AdaptiveController", "AdaptiveGains", "PinocchioPlant", "MujocoPlant", "Sensing",
        "SensingSettings", "Actuation", "ActuationSettings", "PayloadEvent",
        "check_payload_events", "back_and_forth", "run_closed_loop", "bench",
        # AdaptiveGains' parts, set by fuzz_core.adaptive_gains
        "DeadZoneOptions", "BoxOptions", "Bounds", "RowBounds", "LeakageOptions",
        "CompositeOptions", "GainOptions",
        "StepTally",  # read from every fuzzed plant (case plant)
    }
    # the adaptive law's parts (_core.adaptation, case adaptation_parts) and the plant step's
    # order by method name (case plant_method_order)
    reached |= {"adaptation", "plant_method_order"}
    # the friction's drift (docs/method.md §12; case friction_drift)
    reached |= {"FrictionDrift", "FrictionScales", "JointThermal", "FrictionEvent",
                "JointFrictionCore", "check_friction_drift", "check_friction_drift_run"}
    public = {name for name in dir(_core) if not name.startswith("_")}
    enums_and_bases = {"StepStatus", "Adaptation", "FrictionVelocity", "Regressor", "Leakage",
                       "VelocityEstimate", "Controller", "Plant", "SimulationDiverged",
                       "CompositeStep", "CompositeInput", "CompositeGain", "CompositeHold",
                       "CompositeFilterOrder", "CompositeRegression"}
    assert public - enums_and_bases == reached


# (case, seed) of calls that once crashed or failed, replayed with the numpy generator.
REGRESSIONS = [
    ("run_closed_loop", 12831),  # statistics_window = 2^63 - 1: SIGSEGV (fixed in ClosedLoop)
    # the parts' test bindings: SIGSEGV before their bindings checked nv and the rows
    ("adaptation_parts", 3),    # ParameterBox with a negative joint count
    ("adaptation_parts", 677),  # a least-squares step on estimates of fewer rows
    ("adaptation_parts", 847),  # a least-squares step on inputs of fewer rows
    ("friction_drift", 327),  # the shared friction step at v = 1e308: an inf torque returned
    ("friction_drift", 16242),  # JointFrictionCore with nv = 1e9: 32 GB before it refused
]


@pytest.mark.parametrize("case, seed", REGRESSIONS)
def test_fuzz_regression(case, seed):
    assert run_case(case, NumpyDraw(seed)) in ("returned", "refused", "diverged")


@pytest.mark.parametrize("case", sorted(CASES))
def test_numpy_draw_reaches_each_case(case):
    """The measurement's generator: a few seeds of each case, with the allowed outcomes."""
    outcomes = {run_case(case, NumpyDraw(seed)) for seed in range(12)}
    assert outcomes <= {"returned", "refused", "diverged"}
