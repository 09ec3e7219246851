"""Sweeps: scenarios x controllers x parameter sets x seeds, offline, parallel, resumable.

``spec`` expands a YAML spec into runs, ``execute`` runs them (process pool or Dask) into
an append-only JSON-lines store, ``table`` writes the results table and box plots.
"""

from arnnedvsc_ros.sweep.execute import execute, load_results, run_one
from arnnedvsc_ros.sweep.spec import RunSpec, expand, load_spec, run_key
from arnnedvsc_ros.sweep.table import box_plots, rows_of, write_table


def run_sweep(spec_path, out, workers=None, scheduler=None, progress=True) -> dict:
    """Expand, execute (resuming), and write the table and plots; return the summary."""
    from pathlib import Path

    runs = expand(load_spec(spec_path))
    summary = execute([r.task() for r in runs], out, workers, scheduler, progress)
    done = load_results(out)
    keys = [r.key for r in runs]
    rows = rows_of([done[k] for k in keys if k in done], order=keys)
    summary["table"] = [str(p) for p in write_table(rows, Path(out))]
    summary["plots"] = [str(p) for p in box_plots(rows, Path(out))]
    return summary


__all__ = ["RunSpec", "box_plots", "execute", "expand", "load_results", "load_spec",
           "rows_of", "run_key", "run_one", "run_sweep", "write_table"]
