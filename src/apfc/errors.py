"""The errors apfc raises, one type per kind of bad input.

Every bad-input error is a ValueError (``except ValueError`` catches them all, the
contract the README states); the subclasses say where the input was wrong. A run that
diverges raises SimulationDiverged, a RuntimeError from the C++ core, naming the time and
the joint (the MuJoCo plant raises a subclass of it).
"""

from __future__ import annotations

from apfc._core import SimulationDiverged


class ApfcInputError(ValueError):
    """Base of apfc's bad-input errors. `str(error)` is one line (what the command line
    prints); `details`, if given, holds the rest (every schema error, one per line), which
    `apfc --verbose` prints below it."""

    def __init__(self, message: str, details: str = ""):
        super().__init__(message)
        self.details = details


class ScenarioError(ApfcInputError):
    """A scenario file that is missing, not TOML, or invalid (names the file and field)."""


class RobotError(ApfcInputError):
    """An unknown robot, a URDF that cannot be read, a missing optional robot package."""


class FrictionError(ApfcInputError):
    """Friction parameters outside their physical range (names the joint and parameter)."""


class GainsError(ApfcInputError):
    """Controller gains of the wrong size or sign."""


class TrajectoryError(ApfcInputError):
    """A reference that cannot be built or read (sizes, timing, CSV)."""


class LogError(ApfcInputError):
    """A joint log (CSV or ROS 2 bag) that cannot be read or used (names the file and what)."""
class SweepSpecError(ApfcInputError):
    """A sweep spec that is missing, not TOML, or invalid (names the file and the key or axis)."""


class OutputError(ApfcInputError):
    """An output path that cannot be written (checked before a run starts)."""


class CoreInputError(ApfcInputError):
    """Bad input to the C++ core (apfc::InvalidArgument): a size, a count, a step or a value
    out of range; the message names the argument (docs/cpp.md, "Errors")."""


__all__ = [
    "ApfcInputError",
    "CoreInputError",
    "FrictionError",
    "GainsError",
    "LogError",
    "OutputError",
    "RobotError",
    "ScenarioError",
    "SimulationDiverged",
    "SweepSpecError",
    "TrajectoryError",
]
