"""The `apfc` command line: one module per command, each a thin layer over the Python API.

A command is a module in this package with

- ``NAME``: the command as typed (``"plot-friction"``);
- ``HELP``: one line for ``apfc --help``;
- ``add_arguments(parser)``: its options, each with a help text (the default is shown
  by the formatter);
- ``run(args) -> int``: the exit code.

Adding a command is one module and one line in ``COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# The registry: module names in this package, in the order `apfc --help` lists them.
COMMANDS = (
    "demo",
    "plot_friction",
    "reproduce",
    "simulate",
    "bench",
    "results",
    "init",
    "check_gains",
    "sweep",
    "soak",
    "convergence",
    "excite",
    "identify",
)

# Exit codes: 2 for bad input (a ValueError, the argparse convention), 3 for a run that
# diverged (apfc.SimulationDiverged), 1 for an unwritable output caught late (OSError).
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_OS_ERROR = 1


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show every option's default, and no "(default: None)" for options without one."""

    def _get_help_string(self, action):
        if action.default is None or action.default is argparse.SUPPRESS or \
                isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


def command_modules():
    return [importlib.import_module(f"apfc.cli.{name}") for name in COMMANDS]


def build_parser() -> argparse.ArgumentParser:
    from apfc import __version__

    parser = argparse.ArgumentParser(
        prog="apfc", formatter_class=_Formatter,
        description="Adaptive payload and friction compensation for robot arms "
                    "(Márton & Lantos, IFAC 2007). The equations: docs/method.md.")
    parser.add_argument("--version", action="version", version=f"apfc {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in command_modules():
        sub = commands.add_parser(module.NAME, help=module.HELP, description=module.HELP,
                                  formatter_class=_Formatter)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv=None) -> int:
    from apfc.simulation import SimulationDiverged

    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except BrokenPipeError:
        # `apfc ... | head`: the reader has gone. Point stdout at /dev/null so that the
        # interpreter's final flush does not raise again, and exit quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except ValueError as error:
        print(f"apfc {args.command}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationDiverged as error:  # named with its time and joint
        print(f"apfc {args.command}: the run diverged: {error}", file=sys.stderr)
        return EXIT_DIVERGED
    except OSError as error:
        print(f"apfc {args.command}: error: {error}", file=sys.stderr)
        return EXIT_OS_ERROR


if __name__ == "__main__":
    sys.exit(main())
