"""The errors apfc raises, one type per kind of bad input.

Every bad-input error is a ValueError (``except ValueError`` catches them all, the
contract the README states); the subclasses say where the input was wrong. A run that
diverges raises SimulationDiverged, a RuntimeError from the C++ core, naming the time and
the joint (the MuJoCo plant raises a subclass of it).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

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


# --- Small argument checks shared by the Python front end. Each error names the argument.
def as_vector(value, name: str, size: int | None = None) -> np.ndarray:
    """A contiguous float64 1-D array; ValueError naming `name` if it is not one."""
    try:
        array = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a vector of numbers: {error}") from None
    if array.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {array.shape}")
    if size is not None and array.shape[0] != size:
        raise ValueError(f"{name} has {array.shape[0]} entries, expected {size}")
    # A short vector (every call into the core: ~10^6 in the tests) is checked by its sum in
    # Python, 0.5 us against numpy's np.all(np.isfinite(...)) 3-6 us: a NaN or an infinity
    # makes the sum non-finite (so does an overflow of finite values: the exact check then
    # passes them).
    short = array.size <= 16
    if (not short or not math.isfinite(sum(array.tolist()))) and not np.isfinite(array).all():
        bad = int(np.flatnonzero(~np.isfinite(array))[0])
        raise ValueError(f"{name}[{bad}] is not finite ({array[bad]})")
    return array


def as_number(value, name: str) -> float:
    """A real number (NaN passes: range checks are the caller's)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def as_pair(value, name: str) -> tuple[float, float]:
    """A (positive-direction, negative-direction) pair; a single number means both."""
    if isinstance(value, Sequence) or isinstance(value, np.ndarray):
        if len(value) != 2:
            raise ValueError(
                f"{name} must be a number or a (positive, negative) pair, got {len(value)} values"
            )
        return as_number(value[0], f"{name}[0]"), as_number(value[1], f"{name}[1]")
    number = as_number(value, name)
    return number, number


def require_positive(value: float, name: str) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be positive and finite, got {value}")
    return value


def did_you_mean(name, choices) -> str:
    """" (did you mean 'a' or 'b'?)" for the choices closest to a misspelt `name`, or ""."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=3, cutoff=0.6)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
