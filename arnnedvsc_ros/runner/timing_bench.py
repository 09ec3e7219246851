"""The ROS timing benchmark (``arnnedvsc bench`` calls :func:`ros_benchmark`).

Three measurements over the same transport (Fast DDS, localhost, SingleThreadedExecutor):

* ``echo_*``: a trivial echo loop at 400 Hz between this process and an echo process, every
  message counted end to end: the floor any executor/transport gives here;
* ``rt_*``: a real-time run of the DMR circle (2.5 ms steady timer): period jitter, late
  periods (> 1.5 h), state->voltage latency, CPU per node (from /proc);
* ``rt_fifo_*``: the same with SCHED_FIFO (``timing.realtime_priority`` 20), and
  ``rt_overload_*`` / ``rt_fifo_overload_*`` both beside another ROS system running flat out
  (a lock-step run in another domain): the overload of issue 12;
* ``lockstep_realtime_factor``: sim seconds per wall second of a lock-step run, and the RSS
  growth of each node over it (``lockstep_rss_growth_*_pct``); ``rss_*_mb`` per node.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO_CONFIG = Path(__file__).resolve().parents[2] / "config" / "dmr_circle.yaml"


def echo_benchmark(duration_s: float = 10.0, rate_hz: float = 400.0,
                   executor: str = "default") -> dict[str, float]:
    """Round trips of a 400 Hz echo between this process and a child echo process; the echo
    spins ``executor`` (``ARNNEDVSC_EXECUTOR``: default = rclpy's SingleThreadedExecutor)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes.base import COMMAND_QOS, publisher, steady_clock, subscription
    from arnnedvsc_ros.runner.processes import NodeSpec, Process, stop_all

    tmp = Path(tempfile.mkdtemp(prefix="arnnedvsc_echo_"))
    proc = Process(NodeSpec("echo", "arnnedvsc_ros.runner.echo",
                            env={"ARNNEDVSC_EXECUTOR": executor}), tmp)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Node("echo_bench", context=ctx, start_parameter_services=False)
        sent: dict[int, int] = {}
        rtt: list[float] = []
        ticks: list[int] = []
        pub = publisher(node, Float64MultiArray, "echo_in", COMMAND_QOS)

        def on_back(msg: Float64MultiArray) -> None:
            t0 = sent.pop(int(msg.data[0]), None)
            if t0 is not None:
                rtt.append((time.monotonic_ns() - t0) * 1e-9)

        sub = subscription(node, Float64MultiArray, "echo_out", on_back, COMMAND_QOS)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        end = time.monotonic() + 30.0
        while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) \
                and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        seq = [0]

        def tick() -> None:
            now = time.monotonic_ns()
            ticks.append(now)
            sent[seq[0]] = now
            pub.publish(Float64MultiArray(data=[float(seq[0]), 0.0]))
            seq[0] += 1

        timer = node.create_timer(1.0 / rate_hz, tick, clock=steady_clock())
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        timer.cancel()
        drain_end = time.monotonic() + 0.5
        while time.monotonic() < drain_end:
            ex.spin_once(timeout_sec=0.01)
        ex.shutdown()
        node.destroy_node()
    finally:
        stop_all([proc])
        rclpy.try_shutdown(context=ctx)
        shutil.rmtree(tmp, ignore_errors=True)  # the echo's log
    per = np.diff(np.array(ticks)) * 1e-9
    a = np.array(rtt)
    return {
        "echo_sent": float(seq[0]), "echo_received": float(len(rtt)),
        "echo_lost_fraction": 1.0 - len(rtt) / seq[0] if seq[0] else math.nan,
        "echo_latency_p50_ms": float(np.percentile(a, 50) * 1e3) if a.size else math.nan,
        "echo_latency_p99_ms": float(np.percentile(a, 99) * 1e3) if a.size else math.nan,
        "echo_latency_max_ms": float(a.max() * 1e3) if a.size else math.nan,
        "echo_late_fraction": float(np.mean(per > 1.5 / rate_hz)) if per.size else math.nan,
    }


RT_KEYS = ("late_fraction", "period_p99_ms", "latency_p50_ms", "latency_p99_ms",
           "latency_max_ms", "missed_deadlines", "realtime_factor", "clock_lag_max_s",
           "compute_p50_us", "compute_p99_us")


def _rt_figures(prefix: str, m: dict) -> dict[str, float]:
    out = {f"{prefix}_{k}": m.get(k, math.nan) for k in RT_KEYS}
    out[f"{prefix}_rms_pos"] = m.get("rms_pos", math.nan)
    out[f"{prefix}_max_pos_err"] = m.get("max_pos_err", math.nan)
    return out


def competitor_domain() -> int:
    """The ROS domain of the overload's competing system: the caller's ROS_DOMAIN_ID + 51,
    within 1-100 (stated in the benchmark's output and its ``overload_domain`` figure)."""
    return (int(os.environ.get("ROS_DOMAIN_ID", "0")) + 50) % 100 + 1


class _Competitor:
    """The overload of issue 12 item 6: another ROS system (a lock-step run, flat out) in
    another domain (:func:`competitor_domain`), beside the measured real-time run."""

    def __init__(self, config: Path) -> None:
        import signal
        import subprocess
        import sys

        self._signal = signal
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(competitor_domain())
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config", str(config),
             "--mode", "lockstep", "--duration", "9000", "--quiet"], env=env,  # well inside
            # the runner's 4e6 samples a run (86400 s and 100000 s were refused: no overload)
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        time.sleep(8.0)  # its nodes up and stepping
        if self.proc.poll() is not None:  # an overload figure beside nothing would pass silently
            why = (self.proc.stderr.read() or "").strip().splitlines()[-1:] or [""]
            raise RuntimeError(f"the overload's lock-step system exited "
                               f"({self.proc.returncode}): {why[0]}")

    def stop(self) -> None:
        self.proc.send_signal(self._signal.SIGINT)  # the runner stops its own nodes
        try:
            self.proc.wait(timeout=20)
        except Exception:
            self.proc.kill()
            self.proc.wait()


def ros_benchmark(duration_s: float = 60.0, config: str | Path | None = None,
                  one_process: bool = False, lockstep_s: float = 30.0,
                  priority: int | None = None, overload: bool = True,
                  progress: bool = False) -> dict[str, float]:
    """The ROS figures, flat: ``echo_*``; ``rt_*`` (ordinary scheduling) and ``rt_fifo_*``
    (``timing.realtime_priority`` 20, if this process may use SCHED_FIFO); with ``overload``
    the same two beside a competing lock-step system (``rt_overload_*``,
    ``rt_fifo_overload_*``); ``lockstep_*``; per node ``cpu_*_pct``, ``rss_*_mb`` (real time)
    and ``lockstep_rss_growth_*_pct`` (steady-state RSS growth over the lock-step run, from
    20 % of it: ``procstat.steady_growth_pct``; a leak shows here). ``priority`` given: only
    that one real-time run, no overload.
    Uses the caller's ROS_DOMAIN_ID, and for the overload's competitor
    :func:`competitor_domain` (``overload_domain``); starts and stops its own processes and
    removes its temporary folders. ``progress``: a line per run on stderr and the runs' own
    progress lines."""
    from arnnedvsc_ros.nodes import rtsched
    from arnnedvsc_ros.runner.system import run_system

    config = Path(config or REPO_CONFIG)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    out: dict[str, float] = {}
    out.update(echo_benchmark(min(10.0, duration_s)))
    lean = echo_benchmark(min(10.0, duration_s), executor="lean")
    out.update({k.replace("echo_", "echo_lean_"): v for k, v in lean.items()})
    if priority is not None:
        variants = [("rt", priority, False)]
    else:
        prios = [("rt", 0)] + ([("rt_fifo", 20)] if rtsched.permitted(20) else [])
        variants = [(p, q, False) for p, q in prios]
        if overload:
            variants += [(f"{p}_overload", q, True) for p, q in prios]

    def realtime(prio: int) -> dict:
        return run_system(config, {"timing.realtime_priority": prio}, mode="realtime",
                          duration=duration_s, progress=progress,
                          one_process=one_process).metrics

    for prefix, prio, loaded in variants:
        if progress:
            beside = (f", beside a lock-step system in ROS domain {competitor_domain()}"
                      if loaded else "")
            print(f"  ROS: a {duration_s:g} s real-time run ({prefix}{beside}) ...",
                  file=sys.stderr, flush=True)
        competitor = _Competitor(config) if loaded else None
        try:
            rt = realtime(prio)
        finally:
            if competitor is not None:
                competitor.stop()
        out.update(_rt_figures(prefix, rt))
        if prefix == "rt":
            out["rt_duration_s"] = duration_s
            out["rt_compute_delay"] = rt.get("compute_delay", math.nan)
            out["rt_load_avg_1min"] = os.getloadavg()[0]
            for key, value in rt.items():
                if key.startswith(("cpu_", "rss_")) and "growth" not in key:
                    out[key.replace("_plant_simulator", "_plant")] = value
    if progress:
        print(f"  ROS: a {lockstep_s:g} s lock-step run ...", file=sys.stderr, flush=True)
    ls = run_system(config, {}, mode="lockstep", duration=lockstep_s, progress=progress,
                    one_process=one_process).metrics
    out["lockstep_realtime_factor"] = ls["realtime_factor"]
    out["lockstep_latency_p50_ms"] = ls["latency_p50_ms"]
    out["lockstep_s"] = lockstep_s
    for key, value in ls.items():
        if key.startswith("rss_growth_"):
            out["lockstep_" + key.replace("_plant_simulator", "_plant")] = value
    out["one_process"] = float(one_process)
    if overload and priority is None:
        out["overload_domain"] = float(competitor_domain())
    return out


if __name__ == "__main__":
    import json

    # python -m arnnedvsc_ros.runner.timing_bench [SECONDS] [--one-process] [--priority N]
    argv = sys.argv[1:]
    prio = int(argv[argv.index("--priority") + 1]) if "--priority" in argv else None
    d = float(argv[0]) if argv and not argv[0].startswith("--") else 60.0
    print(json.dumps(ros_benchmark(d, one_process="--one-process" in argv, priority=prio,
                                   overload="--no-overload" not in argv), indent=2))
