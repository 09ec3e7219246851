"""``arnnedvsc sweep``: a grid / Monte-Carlo of offline runs, parallel and resumable."""

from __future__ import annotations

import argparse
import json
import sys

NAME = "sweep"
HELP = ("Run scenarios x controllers x parameter sets x seeds offline, in parallel "
        "(or on a Dask cluster), resumable; write results.csv and box plots.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.yaml", help="sweep spec (see config/sweep_small.yaml)")
    p.add_argument("--out", required=True, help="output directory (results.jsonl is resumed)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a Dask distributed scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.commands.guards import check_out_dir
    from arnnedvsc_ros.sweep import run_sweep

    check_out_dir(args.out)
    try:
        summary = run_sweep(args.spec, args.out, args.workers, args.scheduler,
                            progress=not args.quiet)
    except RuntimeError as exc:
        print(f"arnnedvsc sweep: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2))
    return 0 if summary["failed"] == 0 else 3
