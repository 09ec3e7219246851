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
`arnnedvsc_ros/params/schema.py` by `arnnedvsc params --write-docs docs/parameters.md` (a test keeps
the two equal). The symbols in the descriptions (H1, T2, xi, gamma, n_s1, ...) are those of
[equations.md](equations.md). A preset file (`config/*.yaml`) is a `ros__parameters`
file under `/**`, so one file configures every node and `arnnedvsc sim`; each node declares
only the names it uses. Ranges: `(` `)` strict, `[` `]` inclusive. "live": may change while
the node runs
(`ros2 param set`); the controller validates a change against the whole law and rejects it
with the reason.

Every number has a finite range. One type rule holds for `sim`, `run` and every node: a
double takes an integer (`c3: 400` is 400.0), an integer takes no double (`substeps: 25.0`
is refused), and a quoted number is a string (`c3: '400.0'` is refused). A preset may also
have node sections (`controller:`, `/robot1/plant_simulator:`); it is refused if a key
repeats, a section matches no node, a section sets a name its node does not use, or two
nodes that use a name would see different values (two sections, or one section and the
default): give such a value once under `/**`. The controller declares only the names of its
`controller.type` (no `pi.*` on ARNNEDVSC, no `arnn.*` on DVSC). A run is at most
4,000,000 samples (`sim.duration / sample_time`).

"""


def run(args: argparse.Namespace) -> int:
    if args.write_docs:
        Path(args.write_docs).write_text(DOC_HEAD + params.markdown_table())
        print(f"wrote {args.write_docs}")
    elif args.check:
        check_preset(args.check)
        print(f"{args.check}: valid")
    elif args.defaults:
        print(params.to_preset(params.defaults()), end="")
    else:
        print(params.markdown_table(), end="")
    return 0


# top-level keys a sweep or tune spec has and a preset (node sections) has not
SPEC_KEYS = {"controllers": "sweep", "space": "tune", "objective": "tune"}


def check_preset(path: str) -> None:
    """``params.load`` of ``path``, its errors blamed on --check; a sweep or tune spec is
    named as such, with the command that reads it."""
    try:
        params.load(path)
    except params.ParameterError as exc:
        if exc.name != "--config":
            raise
        rule = exc.rule
        try:
            doc = params.load_yaml(Path(path).read_text())
        except Exception:  # unreadable: the rule already says so
            doc = None
        if isinstance(doc, dict) and "base" in doc:
            kind = next((k for key, k in SPEC_KEYS.items() if key in doc), "sweep")
            base = Path(path).parent / str(doc["base"])
            rule = (f"is a {kind} spec, not a preset (run it with `arnnedvsc {kind} {path} "
                    f"--out DIR`; its base preset `{base}` is what --check takes)")
        raise params.ParameterError("--check", path, rule) from None
