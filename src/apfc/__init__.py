"""apfc: adaptive payload and friction compensation for robot arms.

Implements Marton & Lantos (IFAC 2007) on Pinocchio: the payload-separated dynamics, LuGre
friction and its piecewise-linear model, the paper's controllers and a stiff-safe plant.
The equations are written out in docs/method.md (the paper with its slips fixed).
"""

from apfc import errors
from apfc.robot import builtin as robots
from apfc.errors import (FrictionError, GainsError, OutputError, RobotError, ScenarioError,
                         SweepSpecError, TrajectoryError)
from apfc.friction import LuGre, PiecewiseLinearFriction, dynamic_bound, xi_FD, xi_FS
from apfc.robot import PayloadTerms, Regressors, Robot
from apfc.scenario import Scenario
from apfc.simulation import Result, SimulationDiverged, simulate

__version__ = "0.1.0"

__all__ = [
    "FrictionError",
    "GainsError",
    "OutputError",
    "RobotError",
    "ScenarioError",
    "SweepSpecError",
    "TrajectoryError",
    "errors",
    "LuGre",
    "PayloadTerms",
    "PiecewiseLinearFriction",
    "Regressors",
    "Result",
    "Robot",
    "Scenario",
    "SimulationDiverged",
    "dynamic_bound",
    "robots",
    "simulate",
    "xi_FD",
    "xi_FS",
]


def __getattr__(name):  # apfc.sweep (pandas, Dask) is imported on first use
    if name == "sweep":
        import apfc.sweep

        return apfc.sweep
    raise AttributeError(f"module 'apfc' has no attribute {name!r}")
