"""The ``arnnedvsc`` command: one subcommand per module in :mod:`arnnedvsc_ros.commands`."""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from arnnedvsc_ros.commands import COMMANDS
from arnnedvsc_ros.params import ParameterError

UNKNOWN = "unknown parameter"  # the start of params.validate's rule for a name it lacks


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arnnedvsc",
        description="ARNNEDVSC (Hwang & Hung 2019) on a differential mobile robot.",
        epilog="`arnnedvsc COMMAND --help` shows a command's options.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands")
    for module_name in COMMANDS:
        module = importlib.import_module(f"arnnedvsc_ros.commands.{module_name}")
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def _message(exc: ParameterError) -> str:
    """The error's one line, with a "did you mean" for a misspelt parameter name."""
    from arnnedvsc_ros.commands.guards import suggest

    text = " ".join(str(exc).split())  # one line, whatever the rule held
    if exc.rule.startswith(UNKNOWN):
        text += suggest(exc.name)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        # no command: say which there are (stdout, like --help) and fail like argparse does
        parser.print_help()
        return 2
    from arnnedvsc_ros.bag.errors import BagError

    try:
        return int(args._run(args) or 0)
    except ParameterError as exc:
        print(f"arnnedvsc {args.command}: {_message(exc)}", file=sys.stderr)
        return 2
    except BagError as exc:
        print(f"arnnedvsc {args.command}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"arnnedvsc {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`arnnedvsc bag info DIR | head -1`): stop quietly, as a
        # shell tool killed by SIGPIPE does; stdout goes nowhere so the exit flush is silent
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
