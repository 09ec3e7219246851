"""``arnnedvsc analyze BAG [BAG ...] --out DIR``: metrics, comparison table and plots of runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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


def analyze(bags: list[str | Path], out: str | Path, *, namespace: str | None = None,
            plots: bool = True, progress: bool = False, plot_points: int = 20_000,
            echo=print) -> tuple[dict, list[str]]:
    """Analyse ``bags`` into ``out``; returns (metrics by bag name, errors).

    A bag that cannot be analysed at all is reported in ``errors`` and left out; the others
    are still analysed and written.
    """
    from arnnedvsc_ros.analysis.load import load_run
    from arnnedvsc_ros.analysis.report import (
        comparison_table,
        plot,
        run_metrics,
        unique_names,
        write_csv,
        write_json,
    )
    from arnnedvsc_ros.bag.errors import BagError

    paths = [Path(b) for b in bags]
    names = unique_names(paths)
    runs, metrics, errors = {}, {}, []
    for path, name in zip(paths, names, strict=True):
        try:
            run = load_run(path, name=name, namespace=namespace, progress=progress)
        except BagError as exc:
            errors.append(str(exc))
            continue
        runs[name] = run
        metrics[name] = run_metrics(run)
        for what in run.missing:
            echo(f"{name}: topic {what} not in the bag: the metrics that need it are null "
                 "and its plots are skipped")
        for note in run.notes:
            echo(f"{name}: {note}")
    out = Path(out)
    if metrics:
        out.mkdir(parents=True, exist_ok=True)
        write_json(metrics, out / "metrics.json")
        write_csv(metrics, out / "metrics.csv")
        table = comparison_table(metrics)
        (out / "comparison.txt").write_text(table + "\n")
        echo(table)
        if plots:
            plot(runs, out, plot_points)
        echo(f"wrote {out / 'metrics.json'}, {out / 'metrics.csv'}"
             + (" and plots" if plots else ""))
    return metrics, errors


def run(args: argparse.Namespace) -> int:
    _, errors = analyze(args.bags, args.out, namespace=args.namespace,
                        plots=not args.no_plots, progress=not args.quiet,
                        plot_points=args.plot_points)
    for err in errors:
        print(f"arnnedvsc analyze: {err}", file=sys.stderr)
    return 1 if errors else 0
