"""Analyse several bags into one output directory: metrics, the comparison table, plots.

The body of ``arnnedvsc analyze``, kept below ``commands/`` so that the bag benchmark
(and any other tool) can run exactly what the command runs without importing a command.
"""

from __future__ import annotations

from pathlib import Path

from arnnedvsc_ros.analysis.load import load_run
from arnnedvsc_ros.analysis.report import (
    comparison_table,
    events_lines,
    plot,
    run_metrics,
    story,
    unique_names,
    write_csv,
)
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.safe_json import write_json


def analyze(bags: list[str | Path], out: str | Path, *, namespace: str | None = None,
            plots: bool = True, progress: bool = False, plot_points: int = 20_000,
            echo=print, labels: list[str] | None = None) -> tuple[dict, list[str]]:
    """Analyse ``bags`` into ``out``; returns (metrics by bag name, errors).

    A bag that cannot be analysed at all is reported in ``errors`` and left out; the others
    are still analysed and written. ``labels``: the runs' names (in bag order; default: each
    bag's folder, or its parent's for a folder called ``bag``).
    """
    paths = [Path(b) for b in bags]
    names = unique_names(paths, labels)
    runs, metrics, errors = {}, {}, []
    for path, name in zip(paths, names, strict=True):
        try:
            check_bag_dir(path)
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
        if run.incomplete:  # a cut-short bag: what it holds, topic by topic
            for what in run.incomplete:
                echo(f"{name}: incomplete: {what}")
            for topic, (first, last, n) in sorted(run.extents.items()):
                echo(f"{name}:   {topic}: t = {first:.3f} .. {last:.3f} s, {n} messages")
    out = Path(out)
    if metrics:
        out.mkdir(parents=True, exist_ok=True)
        write_json(metrics, out / "metrics.json")
        write_csv(metrics, out / "metrics.csv")
        table = comparison_table(metrics)
        (out / "comparison.txt").write_text(table + "\n")
        echo(table)
        for name, m in metrics.items():
            for line in events_lines(name, m):
                echo(line)
        if len(metrics) == 1:
            only = next(iter(runs))
            for line in story(metrics[only], runs[only].values):
                echo(line)
        if plots:
            plot(runs, out, plot_points, metrics)
        echo(f"wrote {out / 'metrics.json'}, {out / 'metrics.csv'}"
             + (" and plots" if plots else ""))
    return metrics, errors


def check_bag_dir(path: str | Path) -> None:
    """``path`` looks like a bag directory; else a BagError saying what it is missing, before
    any reading (the reader's own errors are about damaged bags, and suggest reindex)."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{path}: no such bag directory")
    if p.is_file():
        if p.suffix == ".mcap":
            return  # the reader says whether a lone file will do
        raise BagError(f"{path}: is a file; give a bag directory (metadata.yaml and .mcap "
                       "files)")

    def bagged(q: Path) -> bool:
        return (q / "metadata.yaml").exists() or any(q.glob("*.mcap")) \
            or any(q.glob("*.mcap.reindex.tmp"))

    if bagged(p):
        return
    hint = ""
    inner = sorted(q for q in p.iterdir() if q.is_dir() and bagged(q))
    if inner:
        hint = f"; the bag directory in it: {', '.join(str(q) for q in inner)}"
    elif (p / "metrics.json").exists():
        hint = "; it holds metrics.json (the output folder of sim/run/analyze)"
        if (p / "parameters.yaml").exists():
            hint += (f"; to record its run as a bag: `arnnedvsc sim --config "
                     f"{p / 'parameters.yaml'} --out {p} --bag {p / 'bag'}`")
    raise BagError(f"{path}: not a bag: it has no metadata.yaml and no .mcap file" + hint)
