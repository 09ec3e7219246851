"""``arnnedvsc params``: print the parameter schema (Markdown) or a default preset."""

from __future__ import annotations

import argparse
from pathlib import Path

from arnnedvsc_ros import params

NAME = "params"
HELP = "Print every parameter as a Markdown table, or validate a preset."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--markdown", action="store_true", help="the docs/parameters.md table")
    p.add_argument("--check", metavar="FILE", help="validate a ros__parameters preset")
    p.add_argument("--defaults", action="store_true", help="a preset with every default")
    p.add_argument("--write-docs", metavar="FILE", help="write the parameters page (docs)")


DOC_HEAD = """# Parameters

Every parameter of every node and of the offline commands, generated from
`arnnedvsc_ros/params.py` by `arnnedvsc params --write-docs docs/parameters.md` (a test keeps
the two equal). A preset file (`config/*.yaml`) is a `ros__parameters` file under `/**`, so
one file configures every node and `arnnedvsc sim`; each node declares only the names it
uses. Ranges: `(` `)` strict, `[` `]` inclusive. "live": may change while the node runs
(`ros2 param set`); the controller validates a change against the whole law and rejects it
with the reason.

"""


def run(args: argparse.Namespace) -> int:
    if args.write_docs:
        Path(args.write_docs).write_text(DOC_HEAD + params.markdown_table())
        print(f"wrote {args.write_docs}")
    elif args.check:
        params.load(args.check)
        print(f"{args.check}: valid")
    elif args.defaults:
        print(params.to_preset(params.defaults()), end="")
    else:
        print(params.markdown_table(), end="")
    return 0
