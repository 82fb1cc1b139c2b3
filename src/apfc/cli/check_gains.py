"""`apfc check-gains`: each joint's sampled-loop margin per controller (apfc.check_gains)."""

from apfc.check_gains import configure as add_arguments
from apfc.check_gains import run

NAME = "check-gains"
HELP = ("print each joint's stability margin per controller at the control period; exit 1 "
        "naming the joint and the gain when unsafe")

__all__ = ["HELP", "NAME", "add_arguments", "run"]
