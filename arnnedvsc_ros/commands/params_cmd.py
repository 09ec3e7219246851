"""``arnnedvsc params``: print the parameter schema (Markdown) or a default preset."""

from __future__ import annotations

import argparse

from arnnedvsc_ros import params

NAME = "params"
HELP = "Print every parameter as a Markdown table, or validate a preset."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--markdown", action="store_true", help="the docs/parameters.md table")
    p.add_argument("--check", metavar="FILE", help="validate a ros__parameters preset")
    p.add_argument("--defaults", action="store_true", help="a preset with every default")


def run(args: argparse.Namespace) -> int:
    if args.check:
        params.load(args.check)
        print(f"{args.check}: valid")
    elif args.defaults:
        print(params.to_preset(params.defaults()), end="")
    else:
        print(params.markdown_table(), end="")
    return 0
