"""`apfc sweep`: many runs of a scenario over a spec's axes, on Dask (apfc.sweep.command)."""

from apfc.sweep.command import HELP, run
from apfc.sweep.command import configure as add_arguments

NAME = "sweep"

__all__ = ["HELP", "NAME", "add_arguments", "run"]
