"""``arnnedvsc bench``: speed figures (controller step, offline run, ROS timing, bag analysis).

Every figure is measured in this run; ratios compare figures of the same run.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from arnnedvsc_ros import factory, params

NAME = "bench"
HELP = "Measure controller step time, offline run time and (optionally) ROS timing."

CONFIG = Path(__file__).resolve().parents[2] / "config" / "dmr_circle.yaml"
SECTIONS = ("core", "ros", "bag", "sweep", "identify")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument("--steps", type=int, default=100_000, help="controller steps to time")
    p.add_argument("--only", choices=SECTIONS, action="append",
                   help="run only these sections (repeatable); default: all")
    p.add_argument("--ros-duration", type=float, default=60.0,
                   help="seconds of the real-time ROS run")
    p.add_argument("--baseline", metavar="DIR",
                   help="sweep section: time the step-by-step path of the arnnedvsc_ros in this "
                        "source tree (e.g. main's, from git archive) instead of this one")


def step_times(controller: str, steps: int, pace_s: float = 0.0) -> np.ndarray:
    """Microseconds of each controller step in a closed loop on the DMR (plant not timed).
    ``pace_s`` > 0: sleep that long before each step, as a node does between samples (its
    caches go cold: the same step then takes ~3x as long here)."""
    values = params.load(CONFIG, {"controller.type": controller})
    ctrl = factory.build_controller(values)
    plant = factory.build_plant(values)
    ref = factory.build_reference(values)
    h, offs = values["sample_time"], ctrl.sample_offsets()
    yd = np.array([ref.output(k * h) for k in range(steps + offs + 1)])
    out = np.empty(steps)
    y = plant.reset()
    clock = time.perf_counter_ns
    for k in range(steps):
        if pace_s > 0.0:
            time.sleep(pace_s)
        t0 = clock()
        u = ctrl.step(y, yd[k:k + offs + 1]).u
        out[k] = (clock() - t0) / 1000.0
        y = plant.step(u)
    return out


def sim_wall(duration: float = 60.0) -> float:
    from arnnedvsc_ros.offline import run_set

    values = params.load(CONFIG)
    t0 = time.perf_counter()
    run_set(values, duration)
    return time.perf_counter() - t0


def core_figures(steps: int) -> dict[str, float]:
    fig: dict[str, float] = {}
    for ctrl in ("dvsc", "arnnedvsc"):
        print(f"  timing {steps} {ctrl} steps ...", file=sys.stderr, flush=True)
        t = step_times(ctrl, steps)
        fig[f"{ctrl}_step_us_median"] = float(np.median(t))
        fig[f"{ctrl}_step_us_p99"] = float(np.percentile(t, 99))
    print("  a 60 s offline DMR run ...", file=sys.stderr, flush=True)
    fig["sim60_wall_s"] = sim_wall(60.0)
    fig["sim60_realtime_factor"] = 60.0 / fig["sim60_wall_s"]
    fig["arnnedvsc_over_dvsc_step_ratio"] = (fig["arnnedvsc_step_us_median"]
                                             / fig["dvsc_step_us_median"])
    h = params.load(CONFIG)["sample_time"]
    print(f"  timing {PACED_STEPS} arnnedvsc steps, one per {h * 1e3:g} ms ...", file=sys.stderr,
          flush=True)
    fig["arnnedvsc_step_us_paced_median"] = float(np.median(
        step_times("arnnedvsc", PACED_STEPS, pace_s=h)[PACED_STEPS // 10:]))
    return fig


PACED_STEPS = 2000  # 5 s at 400 Hz


def node_ratios(fig: dict[str, float]) -> dict[str, float]:
    """The controller node's compute p50 (real time, ordinary scheduling) over the law's step
    in this run: back to back (``arnnedvsc_step_us_median``) and paced like the node
    (``arnnedvsc_step_us_paced_median``); only when both sections ran."""
    out: dict[str, float] = {}
    node = fig.get("rt_compute_p50_us")
    for key, name in (("arnnedvsc_step_us_median", "rt_compute_over_law_step_ratio"),
                      ("arnnedvsc_step_us_paced_median", "rt_compute_over_paced_law_step_ratio")):
        if node is not None and fig.get(key):
            out[name] = node / fig[key]
    return out


TARGETS = {
    "arnnedvsc_step_us_median": ("<=", 50.0),
    "arnnedvsc_step_us_p99": ("<=", 150.0),
    "sim60_wall_s": ("<=", 2.0),
    # CPU seconds per simulated second, while the loop runs (issue 20 item 5)
    "cpu_controller_per_sim_s": ("<=", 0.20),
    "cpu_plant_per_sim_s": ("<=", 0.20),
    "cpu_trajectory_per_sim_s": ("<=", 0.05),
    "rt_compute_over_law_step_ratio": ("<=", 2.0),
    "rt_late_fraction": ("<=", 0.001),
    "rt_latency_p99_ms": ("<=", 1.0),
    "lockstep_realtime_factor": (">=", 10.0),
    "analyze_1h_wall_s": ("<=", 60.0),
    "analyze_1h_peak_rss_mb": ("<=", 2048.0),
    "sweep_speedup": (">=", 10.0),
    "identify60_wall_s": ("<=", 60.0),
    "identify_worst_error_pct": ("<=", 5.0),
    "identify_validation_nrmse_pct": ("<=", 5.0),
}


def table(fig: dict[str, float]) -> str:
    width = max(len(k) for k in fig)
    rows = [f"{'figure':<{width}}  {'value':>12}  target", f"{'-' * width}  {'-' * 12}  ------"]
    for k, v in fig.items():
        target = ""
        if k in TARGETS:
            op, lim = TARGETS[k]
            ok = v <= lim if op == "<=" else v >= lim
            target = f"{op} {lim:g} {'ok' if ok else 'MISSED'}"
        rows.append(f"{k:<{width}}  {v:>12.4g}  {target}")
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    from arnnedvsc_ros.commands.guards import check_out_file

    check_out_file(args.json, "--json")  # before minutes of measuring
    sections = args.only or list(SECTIONS)
    fig: dict[str, float] = {}
    if "core" in sections:
        fig.update(core_figures(args.steps))
    # The ROS and bag sections live with their code; each is optional.
    for section, module, func in (
            ("ros", "arnnedvsc_ros.runner.timing_bench", "ros_benchmark"),
            ("bag", "arnnedvsc_ros.bag.long_bag_bench", "bag_benchmark"),
            ("sweep", "arnnedvsc_ros.sweep.throughput_bench", "sweep_benchmark"),
            ("identify", "arnnedvsc_ros.identify.accuracy_bench", "identify_benchmark")):
        if section not in sections:
            continue
        try:
            bench = getattr(importlib.import_module(module), func)
        except ImportError as exc:
            print(f"  {section} section skipped: {exc}", file=sys.stderr)
            continue
        if section == "ros":
            fig.update(bench(args.ros_duration, progress=True))
        elif section == "sweep":
            fig.update(bench(baseline=args.baseline))
        else:
            fig.update(bench())
    fig.update(node_ratios(fig))
    print(table(fig))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(fig, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
