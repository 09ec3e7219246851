"""``arnnedvsc analyze BAG [BAG ...] --out DIR``: metrics, comparison table and plots of runs."""

from __future__ import annotations

import argparse
import sys

NAME = "analyze"
HELP = ("Analyse recorded runs (bags of `arnnedvsc run/sim --bag` or `ros2 bag record -s "
        "mcap`): metrics.json, metrics.csv, a side-by-side table and overlaid PNG plots.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bags", nargs="+", metavar="BAG", help="bag directories")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--namespace", help="the robot's namespace when a bag holds several")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--plot-points", type=int, default=20_000,
                   help="samples per curve in the plots (long runs are thinned)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--allow-outside", action="store_true",
                   help="read storage files that metadata.yaml places outside the bag folder "
                   "(absolute paths, .., symlinks out); refused by default")
    p.add_argument("--label", action="append", default=[], metavar="NAME",
                   help="the name of a bag's curves and column (repeatable, in bag order; "
                   "default: the bag's folder, or its parent's for a folder named 'bag')")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.bag.folder import allow_outside

    allow_outside(args.allow_outside)
    from arnnedvsc_ros.analysis.batch import analyze
    from arnnedvsc_ros.commands.guards import check_out_dir

    check_out_dir(args.out)  # before any bag is read
    check_not_in_bag(args.out, args.bags)
    _, errors = analyze(args.bags, args.out, namespace=args.namespace,
                        plots=not args.no_plots, progress=not args.quiet,
                        plot_points=args.plot_points, labels=args.label)
    for err in errors:
        print(f"arnnedvsc analyze: {err}", file=sys.stderr)
    return 1 if errors else 0


def check_not_in_bag(out: str, bags: list[str]) -> None:
    """``--out`` must not be (or lie in) a bag directory: the PNGs and tables would mix with
    the recording (and a later reindex or copy would carry them)."""
    from pathlib import Path

    from arnnedvsc_ros.params import ParameterError

    o = Path(out).resolve()
    for b in bags:
        bag = Path(b).resolve()
        if bag.is_file():
            bag = bag.parent
        if o == bag or bag in o.parents:
            raise ParameterError("--out", out, f"lies in the bag directory {b}; write the "
                                 f"analysis beside it, e.g. --out {Path(b).parent / 'analysis'}")
    for d in (o, *o.parents):  # another bag (not one of those analysed)
        if d.is_dir() and ((d / "metadata.yaml").is_file() or any(d.glob("*.mcap"))):
            raise ParameterError("--out", out, f"lies in the bag directory {d}; write the "
                                 f"analysis beside it, e.g. --out {d.parent / 'analysis'}")
