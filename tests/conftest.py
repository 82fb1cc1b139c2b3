"""Shared fixtures for the robot-model tests.

The expectations in these tests are computed independently with pinocchio's own
Python API; apfc is only the system under test.
"""

import os

import numpy as np
import pinocchio as pin
import pytest
from threadpoolctl import threadpool_limits

import apfc

# One BLAS thread in each test process and the processes the tests start (CLI runs, Dask
# workers): pytest-xdist runs a worker per core already, and two workers' OpenBLAS threads
# on two cores wait for one another; least squares of a few thousand rows then took 7.0 s
# of CPU in the suite, 0.3 s alone on one thread (tests/test_payload_excitation.py, docs/build.md).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
_BLAS_LIMIT = threadpool_limits(limits=1, user_api="blas")

ROBOT_NAMES = ("scara", "panda", "ur5")

SEED = 20070101

# Limits whose magnitude is above this are treated as "no limit" (pinocchio's default
# limits for programmatically built joints are +-DBL_MAX, which is finite).
_UNBOUNDED = 1e6


@pytest.fixture(scope="module", params=ROBOT_NAMES)
def robot(request):
    """An apfc robot, loaded once per module and robot name."""
    return apfc.robot.builtin.load(request.param)


@pytest.fixture
def rng():
    """Fixed-seed generator: each test draws the same numbers on every run."""
    return np.random.default_rng(SEED)


def random_configuration(model, rng):
    """pin.randomConfiguration within the model's limits, infinite/huge ones -> [-pi, pi].

    pinocchio's generator is seeded from `rng` so that the draw is reproducible.
    """
    lower = np.array(model.lowerPositionLimit, dtype=float)
    upper = np.array(model.upperPositionLimit, dtype=float)
    lower = np.where(np.isfinite(lower) & (lower > -_UNBOUNDED), lower, -np.pi)
    upper = np.where(np.isfinite(upper) & (upper < _UNBOUNDED), upper, np.pi)
    pin.seed(int(rng.integers(0, 2**31 - 1)))
    return pin.randomConfiguration(model, lower, upper)


def random_state(model, rng):
    """A random state (q, v, a) of a pinocchio model: q within limits, v, a ~ N(0, 1)."""
    q = random_configuration(model, rng)
    v = rng.normal(size=model.nv)
    a = rng.normal(size=model.nv)
    return q, v, a


@pytest.fixture
def draw_state(rng):
    """draw_state(model) -> (q, v, a), drawn from the test's fixed-seed `rng`."""

    def draw(model):
        return random_state(model, rng)

    return draw


# (mass, inertia, the name the error must give): every payload the code must refuse.
UNPHYSICAL_PAYLOADS = [
    (-1.0, 0.01, "payload mass"), (np.nan, 0.01, "payload mass"),
    (1.0, -0.01, "payload inertia"), (1.0, np.inf, "payload inertia"),
    ("heavy", 0.01, "payload mass"),
]


def pytest_collection_modifyitems(items):
    """The tests marked slow (each tens of seconds: the Radau closed loop, the sweeps that
    kill a Dask client or worker, the identification round trips) first, in their order:
    pytest-xdist's worksteal balances the workers by stealing queued tests, never a running
    one, so a long test that starts last leaves the other worker idle until it ends."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
