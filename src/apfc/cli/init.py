"""`apfc init`: a commented scenario for any URDF arm that runs as it is (apfc.init_scenario)."""

from apfc.init_scenario import configure as add_arguments
from apfc.init_scenario import run

NAME = "init"
HELP = ("write a commented scenario for a robot (built-in or URDF) with gains safe for the "
        "control period and the payload range")

__all__ = ["HELP", "NAME", "add_arguments", "run"]
