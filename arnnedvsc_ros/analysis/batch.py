"""Analyse several bags into one output directory: metrics, the comparison table, plots.

The body of ``arnnedvsc analyze``, kept below ``commands/`` so that the bag benchmark
(and any other tool) can run exactly what the command runs without importing a command.
"""

from __future__ import annotations

from pathlib import Path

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


def analyze(bags: list[str | Path], out: str | Path, *, namespace: str | None = None,
            plots: bool = True, progress: bool = False, plot_points: int = 20_000,
            echo=print) -> tuple[dict, list[str]]:
    """Analyse ``bags`` into ``out``; returns (metrics by bag name, errors).

    A bag that cannot be analysed at all is reported in ``errors`` and left out; the others
    are still analysed and written.
    """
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
