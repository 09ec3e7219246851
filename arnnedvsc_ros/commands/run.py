"""``arnnedvsc run``: the three ROS nodes as processes over DDS, live progress, metrics."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from arnnedvsc_ros import params

NAME = "run"
HELP = ("Start plant_simulator, trajectory and controller as ROS 2 processes (no ros2 launch "
        "needed), show progress, print a summary; --out writes metrics.json and trace.npz.")

# what a lock-step run has no figure for: its plant steps when answered, not on a clock
WALL_CLOCK_KEYS = ("late_fraction", "period_p99_ms", "clock_lag_s", "clock_lag_max_s")


def summary_value(m: dict, key: str) -> str:
    """A summary figure as text; where it is NaN, why there is none."""
    v = m.get(key)
    if isinstance(v, float) and math.isfinite(v):
        return f"{v:.6g}"
    if v is None or isinstance(v, float):
        if m.get("mode") == "lockstep" and key in WALL_CLOCK_KEYS:
            return "n/a (lock-step: no wall-clock period)"
        return "n/a (not reported by the plant)"
    return str(v)


DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "config" / "dmr_robot.yaml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", default=str(DEFAULT_CONFIG),
                   help="ros__parameters YAML preset (default: config/dmr_robot.yaml, the "
                   "robot-ready controller; config/dmr_circle.yaml is the paper's)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE",
                   help="override a parameter (repeatable)")
    p.add_argument("--mode", choices=("realtime", "lockstep"), help="override timing.mode")
    p.add_argument("--duration", type=float, help="seconds of sim time (sim.duration)")
    p.add_argument("--namespace", help="ROS namespace of the three nodes, e.g. robot1")
    p.add_argument("--out", help="output directory: metrics.json, trace.npz, logs")
    p.add_argument("--one-process", action="store_true",
                   help="run plant_simulator and controller in one process (one executor)")
    p.add_argument("--bag", metavar="DIR",
                   help="record every topic to this new rosbag2 MCAP bag directory")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--label", help="the run's name in metrics.json (default: the --out folder)")
    p.add_argument("--keep-temp", action="store_true",
                   help="keep the temporary folder of the run (node logs, merged preset)")


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.commands import guards
    from arnnedvsc_ros.commands.sim import format_metrics
    from arnnedvsc_ros.runner.system import TIMING_KEYS, RunError, run_system

    # everything the nodes would refuse, and every output path, before a node starts: the
    # same validator as the nodes' (params), so a refusal comes at once and once
    overrides = params.parse_set(args.overrides)
    checked = guards.with_duration(overrides, args.duration)
    if args.mode:
        checked["timing.mode"] = args.mode
    try:
        guards.check_steps(params.load(args.config, checked),
                           "--duration" if args.duration is not None else "sim.duration")
    except params.ParameterError as exc:
        p = params.BY_NAME.get(exc.name)
        if p is None:
            raise
        nodes = " and ".join(sorted(p.nodes))  # who would refuse it: no node is started
        raise params.ParameterError(exc.name, exc.value,
                                    f"{exc.rule} (the {nodes} would refuse it; no node was "
                                    "started)") from None
    guards.check_namespace(args.namespace)
    guards.check_out_dir(args.out)
    guards.check_new_bag(args.bag)
    extra = []
    if args.bag:
        # the recorder as a 4th process (docs/bags.md); it asks the nodes for their parameters
        from pathlib import Path

        from arnnedvsc_ros.runner.processes import NodeSpec, node_args

        bag = Path(args.bag).resolve()
        extra.append(NodeSpec("recorder", "arnnedvsc_ros.nodes.recorder",
                              node_args(None, args.namespace, {"recorder.output": str(bag)})))
    try:
        result = run_system(args.config, overrides, mode=args.mode, duration=args.duration,
                            namespace=args.namespace, out=args.out, progress=not args.quiet,
                            extra_nodes=extra, one_process=args.one_process,
                            keep_temp=args.keep_temp, label=args.label)
    except RunError as exc:
        print(f"arnnedvsc run: {exc}", file=sys.stderr)
        return exc.code
    from arnnedvsc_ros.analysis.report import events_lines, story

    m = result.metrics
    print(format_metrics(m))
    for key in ("late_periods", *TIMING_KEYS, "latency_max_ms", "missed_deadlines",
                "unanswered_states", "command_timeouts", "dropped_commands", "compute_p50_us",
                "compute_delay"):
        print(f"{key:<19}  {summary_value(m, key)}")
    for line in events_lines(m["label"], m) + story(m, result.values):
        print(line)
    if args.out:
        print(f"wrote {args.out}/metrics.json and trace.npz")
    if args.bag:
        print(f"wrote bag {args.bag} (arnnedvsc analyze {args.bag} --out DIR)")
    return 0
