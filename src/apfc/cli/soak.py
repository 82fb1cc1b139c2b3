"""`apfc soak`: the adaptation laws for hours under sensing, torque limits and payload
events (apfc.studies.soak; docs/soak.md)."""

from __future__ import annotations

NAME = "soak"
HELP = "run the controllers for --hours simulated hours under sensing, torque limits and " \
       "payload events; print the table, write the JSON and the estimates plot"


def add_arguments(parser) -> None:
    from apfc.studies import soak

    soak.configure(parser)


def run(args) -> int:
    from apfc.studies import soak

    return soak.run(args)
