"""``arnnedvsc sweep``: a grid / Monte-Carlo of offline runs, parallel and resumable."""

from __future__ import annotations

import argparse
import math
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
    for line in summary_lines(summary, args.spec, args.out):
        print(line)
    return 0 if summary["failed"] == 0 else 3


# the medians printed per scenario and controller (the first the results have)
TABLE_METRICS = ("rms_pos", "rms_v_true", "rms_v")


def summary_lines(summary: dict, spec: str, out: str) -> list[str]:
    """What ran, then a scenario x controller table of the median of one metric, then the
    files (results.csv has every run and metric)."""
    from arnnedvsc_ros.sweep import expand, load_results, load_spec, rows_of

    keys = [r.key for r in expand(load_spec(spec))]
    done = load_results(out)
    rows = rows_of([done[k] for k in keys if k in done], order=keys)
    wall = summary.get("wall_s") or 0.0
    lines = [f"runs: {summary['total']} ({summary['ran']} ran, {summary['skipped']} from an "
             f"earlier sweep, {summary['failed']} failed) in {wall:.1f} s"
             + (f", {summary['runs_per_s']:.2f} runs/s" if summary.get("runs_per_s") else "")]
    metric = next((m for m in TABLE_METRICS if any(isinstance(r.get(m), float) for r in rows)),
                  None)
    if metric is not None:
        scen = list(dict.fromkeys(str(r["scenario"]) for r in rows))
        ctrl = list(dict.fromkeys(str(r["controller"]) for r in rows))
        cells = [["scenario", *ctrl]]
        for sc in scen:
            row = [sc]
            for c in ctrl:
                vals = [r[metric] for r in rows if str(r["scenario"]) == sc
                        and str(r["controller"]) == c and isinstance(r.get(metric), float)
                        and math.isfinite(r[metric])]
                row.append(f"{sorted(vals)[len(vals) // 2]:.4g}" if vals else "-")
            cells.append(row)
        widths = [max(len(r[i]) for r in cells) for i in range(len(cells[0]))]
        lines.append(f"median {metric} over the seeds and parameter sets:")
        for i, r in enumerate(cells):
            lines.append("  " + "  ".join(x.ljust(w) if j == 0 else x.rjust(w)
                                          for j, (x, w) in enumerate(zip(r, widths,
                                                                         strict=True))))
            if i == 0:
                lines.append("  " + "  ".join("-" * w for w in widths))
    lines.append("wrote " + ", ".join(summary.get("table", []) + summary.get("plots", [])))
    return lines
