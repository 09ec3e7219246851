"""The ``arnnedvsc`` command: one subcommand per module in :mod:`arnnedvsc_ros.commands`."""

from __future__ import annotations

import argparse
import importlib
import sys

from arnnedvsc_ros.commands import COMMANDS
from arnnedvsc_ros.params import ParameterError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arnnedvsc",
        description="ARNNEDVSC (Hwang & Hung 2019) on a differential mobile robot.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_name in COMMANDS:
        module = importlib.import_module(f"arnnedvsc_ros.commands.{module_name}")
        p = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except ParameterError as exc:
        print(f"arnnedvsc {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"arnnedvsc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
