"""``arnnedvsc resim BAG [--set NAME=VALUE ...] --out DIR``: what-if from a recorded run.

The bag's recorded parameter set (``arnnedvsc.parameters``), with the changes given, is run
offline (``arnnedvsc sim``'s loop) for as long as the recorded run lasted. An offline run
is not timed like the recorded one (no late periods, no compute delay jitter), so with
changes a *baseline* resim of the same bag without them runs too, and B/A is the what-if
against that baseline: the change alone. metrics.json (``recorded``, ``baseline`` and
``resim`` entries, the keys of ``arnnedvsc sim``), comparison.txt (side by side, with the
ratio) and overlaid plots.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "resim"
HELP = ("Re-run a bag's scenario offline from its recorded parameters with changes (--set) "
        "and compare with the recorded run.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="BAG", help="bag directory with recorded parameters")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="change a parameter (repeatable)")
    p.add_argument("--config", help="a preset to use when the bag has no recorded parameters "
                   "(e.g. a `ros2 bag record` bag)")
    p.add_argument("--duration", type=float, help="seconds (default: the recorded run's)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--bag-out", metavar="DIR", help="also write the new run as a bag")
    p.add_argument("--namespace", help="the robot's namespace when the bag holds several")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--allow-outside", action="store_true",
                   help="read storage files that metadata.yaml places outside the bag folder "
                   "(absolute paths, .., symlinks out); refused by default")


def resim(bag: str | Path, overrides: dict, out: str | Path, *, config: str | None = None,
          duration: float | None = None, namespace: str | None = None, plots: bool = True,
          progress: bool = False, bag_out: str | None = None, echo=print) -> dict:
    """Run the what-if and write the comparison; returns {"recorded": m, "resim": m}."""
    from arnnedvsc_ros import params
    from arnnedvsc_ros.analysis.load import load_run
    from arnnedvsc_ros.analysis.report import (
        comparison_table,
        decimate,
        run_metrics,
        surface_lines_of,
        write_csv,
    )
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.commands.guards import check_steps
    from arnnedvsc_ros.safe_json import write_json

    recorded = load_run(bag, namespace=namespace, progress=progress)  # a bad bag: said first
    from arnnedvsc_ros.offline import run_set  # the loop (numba) after

    if recorded.values is None:
        if config is None:
            raise BagError(f"{bag}: no recorded parameters (a bag of `ros2 bag record`?); "
                           "pass --config PRESET to say which scenario it was")
        base = params.read_preset(config)
    else:
        base = dict(recorded.values)
    changed = {k: v for k, v in overrides.items() if base.get(k) != v}
    values = params.validate({**base, **overrides})
    h = values["sample_time"]
    if duration is None:
        duration = len(recorded.t) * h if len(recorded.t) else values["sim.duration"]
    values["sim.duration"] = float(duration)
    check_steps(values)
    done = run_set(values, duration)
    trace, m_new = done.trace, done.metrics
    m_new["controller"] = values["controller.type"]
    m_rec = run_metrics(recorded)
    metrics = {"recorded": m_rec}
    baseline = None
    if changed:
        # the same offline loop without the changes: what the timing alone does to the run
        base_values = params.validate({**base, "sim.duration": float(duration)})
        base_run = run_set(base_values, duration)
        baseline = base_run.trace
        metrics["baseline"] = base_run.metrics
        metrics["baseline"]["controller"] = base_values["controller.type"]
    metrics["resim"] = m_new
    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    write_json(metrics, outp / "metrics.json")
    write_csv(metrics, outp / "metrics.csv")
    (outp / "parameters.yaml").write_text(params.to_preset(values))
    ratio = ("baseline", "resim") if changed else ("recorded", "resim")
    table = comparison_table(metrics, ratio)
    (outp / "comparison.txt").write_text(table + "\n")
    what = ", ".join(f"{k}={v!r}" for k, v in changed.items()) or "no changes"
    echo(f"resim of {recorded.name} with {what}:")
    echo(table)
    echo(ratio_note(changed, m_rec))
    if plots:
        from arnnedvsc_ros import factory
        from arnnedvsc_ros.plots import plot_runs

        channels = ("y1", "y2") if factory.is_narma(values) else ("v [m/s]", "omega [rad/s]")
        curves = {f"recorded ({recorded.name})": decimate(recorded)}
        if baseline is not None:
            curves["baseline resim (no changes)"] = decimate(baseline)
        curves[f"resim ({what})"] = decimate(trace)
        plot_runs(curves, outp, s_lines=surface_lines_of(recorded), channel_names=channels,
                  supply=values["plant.supply_voltage"])
    if bag_out:
        from arnnedvsc_ros.bag.simbag import write_trace

        write_trace(trace, values, bag_out)
        echo(f"wrote bag {bag_out}")
    echo(f"wrote {outp / 'metrics.json'}")
    return metrics


def ratio_note(changed: dict, recorded: dict) -> str:
    """What B/A measures, in one line (a real-time recording is timed unlike an offline run)."""
    if changed:
        return ("B/A = resim / baseline: both offline, the baseline without the changes, so "
                "B/A is the effect of the changes alone (recorded vs baseline: the timing)")
    mode = recorded.get("mode", "unknown")
    return (f"note: B/A = resim / recorded; the recording ran in {mode} mode and the resim "
            "offline, so B/A shows the timing difference, not the effect of any change")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.bag.folder import allow_outside

    allow_outside(args.allow_outside)
    from arnnedvsc_ros import params
    from arnnedvsc_ros.analysis.batch import check_bag_dir
    from arnnedvsc_ros.bag.errors import BagError
    from arnnedvsc_ros.commands import guards

    overrides = params.parse_set(args.overrides)
    guards.check_out_dir(args.out)
    guards.check_new_bag(args.bag_out, "--bag-out")
    guards.with_duration({}, args.duration)  # its range, before the bag is read
    try:
        check_bag_dir(args.bag)
        resim(args.bag, overrides, args.out, config=args.config,
              duration=args.duration, namespace=args.namespace, plots=not args.no_plots,
              progress=not args.quiet, bag_out=args.bag_out)
    except BagError as exc:
        print(f"arnnedvsc resim: {exc}", file=sys.stderr)
        return 1
    return 0
