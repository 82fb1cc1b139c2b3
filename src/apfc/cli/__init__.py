"""The `apfc` command line: one module per command, each a thin layer over the Python API.

A command is a module in this package with

- ``NAME``: the command as typed (``"plot-friction"``);
- ``HELP``: one line for ``apfc --help``;
- ``add_arguments(parser)``: its options, each with a help text (the default is shown
  by the formatter);
- ``run(args) -> int``: the exit code.

Adding a command is one module and one line in ``COMMANDS``. Two modules are not commands:
``_common`` (what several commands share) and ``fuzz_inputs`` (the fuzzer of the command
line's inputs, which drives ``main`` in-process: docs/reliability.md).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback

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
# diverged (apfc.SimulationDiverged), 1 for an unwritable output caught late (OSError),
# 4 for an internal error (any other exception: a bug of apfc's, never the input's fault).
# Each prints one line on stderr; --verbose adds the details, --debug the traceback.
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_OS_ERROR = 1
EXIT_INTERNAL = 4
EXIT_INTERRUPTED = 130


class _Formatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show every option's default, and no "(default: None)" for options without one."""

    def _get_help_string(self, action):
        if action.default is None or action.default is argparse.SUPPRESS or \
                isinstance(action.default, bool):
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """A bad command line is one line too (argparse prints the usage before it)."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def command_modules():
    return [importlib.import_module(f"apfc.cli.{name}") for name in COMMANDS]


def _error_options(parser, default) -> None:
    parser.add_argument("--verbose", action="store_true", default=default,
                        help="on an error, print its details below the one-line message")
    parser.add_argument("--debug", action="store_true", default=default,
                        help="on an error, print the Python traceback")


def build_parser() -> argparse.ArgumentParser:
    from apfc import __version__

    parser = _Parser(
        prog="apfc", formatter_class=_Formatter,
        description="Adaptive payload and friction compensation for robot arms "
                    "(Márton & Lantos, IFAC 2007). The equations: docs/method.md.")
    parser.add_argument("--version", action="version", version=f"apfc {__version__}")
    _error_options(parser, False)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in command_modules():
        sub = commands.add_parser(module.NAME, help=module.HELP, description=module.HELP,
                                  formatter_class=_Formatter)
        module.add_arguments(sub)
        # Also after the command (`apfc simulate x.toml --verbose`); SUPPRESS keeps a
        # flag given before it.
        _error_options(sub, argparse.SUPPRESS)
        sub.set_defaults(run=module.run)
    return parser


def main(argv=None, reported: list | None = None) -> int:
    """Run one command line; the exit code. `reported`, if a list, receives each exception
    that an error line reports (a harness that classifies outcomes, as the input fuzzer
    apfc.cli.fuzz_inputs does, reads it there)."""
    from apfc.simulation import SimulationDiverged

    args = build_parser().parse_args(argv)

    def report(kind: str, error: BaseException, code: int) -> int:
        if reported is not None:
            reported.append(error)
        return _report(args, kind, error, code)

    try:
        return args.run(args)
    except BrokenPipeError:
        # `apfc ... | head`: the reader has gone. Point stdout at /dev/null so that the
        # interpreter's final flush does not raise again, and exit quietly.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except ValueError as error:
        return report("error", error, EXIT_BAD_INPUT)
    except SimulationDiverged as error:  # named with its time and joint
        return report("the run diverged", error, EXIT_DIVERGED)
    except OSError as error:
        return report("error", error, EXIT_OS_ERROR)
    except KeyboardInterrupt:
        print(f"apfc {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:  # noqa: BLE001 - a bug: one line, the traceback on request
        return report("internal error", error, EXIT_INTERNAL)


def _report(args, kind: str, error: BaseException, code: int) -> int:
    """The error in one line on stderr; its details with --verbose, the traceback with
    --debug. The exit code is returned."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    message = lines[0] if lines else type(error).__name__
    if code == EXIT_INTERNAL:
        message = (f"{type(error).__name__}: {message}, rerun with --debug for the traceback"
                   if not args.debug else f"{type(error).__name__}: {message}")
    print(f"apfc {args.command}: {kind}: {message}", file=sys.stderr)
    if args.verbose:
        details = [*lines[1:], *str(getattr(error, "details", "") or "").splitlines()]
        for line in details:
            print(f"  {line.strip()}", file=sys.stderr)
    if args.debug:
        traceback.print_exception(error, file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
