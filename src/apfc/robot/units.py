"""The physical unit of each joint: revolute joints move in rad and take N m, prismatic
ones move in m and take N. Figures and printed tables label their axes with these."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class JointUnits:
    position: str
    velocity: str
    effort: str
    prismatic: bool


REVOLUTE = JointUnits("rad", "rad/s", "N·m", False)
PRISMATIC = JointUnits("m", "m/s", "N", True)


def joint_units(robot) -> list[JointUnits]:
    """One JointUnits per velocity coordinate of an apfc.Robot, in joint order."""
    model = robot.pinocchio_model()
    units = []
    for joint in list(model.joints)[1:]:
        kind = PRISMATIC if "P" in joint.shortname().replace("Planar", "") else REVOLUTE
        units += [kind] * joint.nv
    return units


def position_unit_label(units: list[JointUnits]) -> str:
    """"rad", "m", or "rad and m" when a robot mixes both."""
    kinds = sorted({u.position for u in units}, key=["rad", "m"].index)
    return " and ".join(kinds)


# -- printed numbers -----------------------------------------------------------------------
SIGNIFICANT_DIGITS = 4


def fmt(value, digits: int = SIGNIFICANT_DIGITS, signed: bool = False) -> str:
    """A number as printed by every command: `digits` significant digits, no float noise
    (-99.03999999999999 -> -99.04; 0.049999997938846366 -> 0.05); a sequence or array as
    "(a, b, ...)" of such numbers; inf and nan as themselves. signed: "+" before a
    positive number (a change or an error: +3.2, -1.5)."""
    import numpy as np

    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim):
        return "(" + ", ".join(fmt(v, digits, signed) for v in value) + ")"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, (int, np.integer)):
        return f"{int(value):+d}" if signed else str(int(value))
    value = float(value)
    if value == 0.0:
        return "0"
    return f"{value:+.{digits}g}" if signed else f"{value:.{digits}g}"
