"""``arnnedvsc sim``: one closed loop without ROS, metrics and plots."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.params import surface_lines
from arnnedvsc_ros.progress import ProgressLine

NAME = "sim"
HELP = "Run one closed loop offline (no ROS): metrics.json and PNG plots."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", required=True, help="ros__parameters YAML preset")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter (repeatable)")
    p.add_argument("--controller", choices=("arnnedvsc", "dvsc", "pi"),
                   help="override controller.type")
    p.add_argument("--duration", type=float, help="seconds (override sim.duration)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--bag", metavar="DIR", help="also write the run as a rosbag2 MCAP bag "
                   "(the topics of a ROS run; see docs/bags.md)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--label", help="the name of the run's curves (default: the --out folder)")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.commands import guards
    from arnnedvsc_ros.core.simulation.divergence import divergence_line
    from arnnedvsc_ros.offline import run_set
    from arnnedvsc_ros.plots import remove_plots
    from arnnedvsc_ros.safe_json import write_json

    # every check before the loop runs: a bad value or path never costs a simulation
    overrides = guards.with_duration(params.parse_set(args.overrides), args.duration)
    if args.controller:
        overrides["controller.type"] = args.controller
    values = params.load(args.config, overrides)
    guards.check_steps(values, "--duration" if args.duration is not None else "sim.duration")
    guards.check_out_dir(args.out)
    guards.check_new_bag(args.bag)
    line = None if args.quiet else ProgressLine()

    def progress(k: int, steps: int) -> None:
        line.show(f"  step {k}/{steps} ({100 * k // max(steps, 1)} %)")

    done = run_set(values, None, None if line is None else progress)  # divergence: below
    trace, m, div = done.trace, done.metrics, done.divergence
    if line is not None:
        progress(len(trace.t), len(trace.t))  # off a terminal the last line says it all ran
        line.end()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    m["controller"] = values["controller.type"]
    m.update(diverged_fields(div))
    written = [out / "metrics.json", out / "parameters.yaml"]
    write_json(m, written[0])  # NaN as null, like run's and analyze's metrics.json
    written[1].write_text(params.to_preset(values))
    if div is not None:
        remove_plots(out)  # no stale figures of an earlier run beside this one's metrics
        print(f"arnnedvsc sim: {divergence_line(div)} (no plots; {written[0]} says where)",
              file=sys.stderr)
        return 1
    if args.no_plots:
        removed = remove_plots(out)  # a rerun into the same folder: no stale figures
        if removed:
            print(f"removed {len(removed)} PNGs of an earlier run from {out}")
    else:
        from arnnedvsc_ros.plots import plot_runs

        channels = ("v [m/s]", "omega [rad/s]") if not factory.is_narma(values) else ("y1", "y2")
        written += plot_runs({args.label or run_label(out): trace}, out,
                             s_lines=surface_lines(values), channel_names=channels,
                             supply=values.get("plant.supply_voltage"))
    if args.bag:
        from arnnedvsc_ros.bag.simbag import sim_bag

        if sim_bag(args.bag, trace, values):
            return 1
    from arnnedvsc_ros.analysis.report import story

    print(format_metrics(m))
    print("\n".join(story(m, values)))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def diverged_fields(div) -> dict:
    """metrics.json's record of a divergence (core/simulation/divergence.py): ``diverged`` (bool)
    and,
    when it did, ``diverged_at_s`` and ``diverged_what``."""
    if div is None:
        return {"diverged": False}
    return {"diverged": True, "diverged_at_s": div.t, "diverged_what": div.what}


def run_label(out: str | Path) -> str:
    """The name a run's curves carry: its output folder's name (what the user chose)."""
    return Path(out).resolve().name or "run"


def format_metrics(m: dict) -> str:
    keys = ("rms_v_true", "rms_omega_true", "rms_v", "rms_omega", "rms_pos", "max_pos_err",
            "chattering", "peak_voltage", "saturation_fraction", "learning_fraction", "steps",
            "wall_s")
    width = max(len(k) for k in keys)
    rows = [f"{'metric':<{width}}  value", f"{'-' * width}  ----------"]
    for k in keys:
        v = m.get(k)
        if isinstance(v, float):
            v = f"{v:.6g}" if math.isfinite(v) else "n/a (too short a run, or no pose)"
        rows.append(f"{k:<{width}}  {v}")
    return "\n".join(rows)
