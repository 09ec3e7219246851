"""``arnnedvsc run``: the three nodes as processes, a monitor that records them, metrics.

The monitor is an rclpy node in the runner's own process. It subscribes to
``controller/state`` (Y, Y_d, U and the law's internals of every sample, stamped with the
sample's time), ``ground_truth/odom`` (the true pose), ``plant/epoch`` and ``/diagnostics``
(the plant's timing), and fills per-step arrays indexed by k = (stamp - epoch) / h.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.events import parse_spans, safety_events
from arnnedvsc_ros.core.metrics import (
    controller_counts,
    plant_counts,
    pose_where_known,
    tracking_metrics,
    truth_where_known,
)
from arnnedvsc_ros.nodes import rtsched, wire
from arnnedvsc_ros.params import ParameterError
from arnnedvsc_ros.progress import ProgressLine
from arnnedvsc_ros.runner.processes import NodeSpec, Process, node_args, stop_all
from arnnedvsc_ros.runner.procstat import ProcSampler
from arnnedvsc_ros.runner.roles import NODES, as_ros_args, node_overrides

TIMING_KEYS = ("late_fraction", "period_p99_ms", "latency_p50_ms", "latency_p99_ms",
               "realtime_factor", "clock_lag_s", "clock_lag_max_s")
# after the run: how long the nodes have to end by themselves (the wait ends as soon as they
# have: ~1 s). A node logs its end 0.3 s after plant/finished; the rest is its teardown,
# which on a loaded 2-core CI machine took over 5 s once (a trajectory node) and over 10 s
# once (a controller, with a tune's workers beside it), stuck in rclpy's destroy_node; nodes
# now cut their own teardown off after lifecycle.TEARDOWN_S, and a node still up after 20 s
# is asked for its stacks (SIGUSR1, into its log) before it is stopped
END_WAIT_S = 20.0
STACKS_WAIT_S = 1.0
# A node that ends (exit 0) when plant/finished reaches it may end before this monitor has
# heard plant/finished too: beside a CPU hog the monitor's queue runs seconds behind. Such an
# exit is only a failure if no plant/finished follows within this.
END_GRACE_S = 10.0
# after the run: the monitor takes what is still queued for it until nothing came for this
QUIET_S = 0.5


class RunError(RuntimeError):
    """A node failed (its output is in the message); ``code`` is the exit code to return."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


@dataclass
class RunResult:
    values: dict[str, Any]
    trace: dict[str, np.ndarray]
    metrics: dict[str, Any]
    plant_diag: dict[str, str]
    controller_diag: dict[str, str]
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    logs: dict[str, str] = field(default_factory=dict)


def resolve_preset(config: str | Path, overrides: dict[str, Any], mode: str | None,
                   duration: float | None, out_path: Path) -> dict[str, Any]:
    """Merge preset + overrides (+ mode, duration) into one ``/**`` YAML file the nodes load.

    Values are not validated here (every node validates the whole set and refuses to start
    with the reason); only names no node knows are refused, since a node would silently
    ignore them. ``timing.compute_delay`` auto (-1) is resolved by each node
    (``params.compute_delay_of``), as it is under ros2 launch and ros2 run.
    """
    merged = params.read_preset(config)
    merged.update(overrides)
    if mode:
        merged["timing.mode"] = mode
    if duration is not None:
        merged["sim.duration"] = float(duration)
    for name in merged:
        if name not in params.BY_NAME:
            raise ParameterError(name, merged[name], "unknown parameter (see docs/parameters.md)")
    out_path.write_text(params.to_preset(merged))
    return merged


def _values_for_runner(merged: dict[str, Any]) -> dict[str, Any]:
    """The runner needs h, steps, the reference and limits; a bad value is the nodes' to
    report, so fall back to the defaults where validation fails."""
    try:
        return params.validate(merged)
    except ParameterError:
        v = params.defaults()
        for k, x in merged.items():
            try:
                v[k] = params.BY_NAME[k].check(x)
            except ParameterError:
                pass
        return v


class _Recorder:
    """Per-step arrays filled from the topics (index k from the stamp)."""

    def __init__(self, steps: int, h: float) -> None:
        self.steps, self.h = steps, h
        self.h_ns = round(h * 1e9)
        n = steps
        self.state = np.full((n, len(wire.STATE_LABELS)), math.nan)
        self.pose = np.full((n, 3), math.nan)
        self.true_y = np.full((n, 2), math.nan)  # the plant's true [v, w] (odom's twist)
        # the plant's wheel rates of every sample (wheel_states): Y for the metrics even where
        # the controller's answer was lost, as the analysis of a bag takes it
        self.wheels = np.full((n, 2), math.nan)
        self.pending_wheels: list[tuple[int, tuple[float, float]]] = []
        self.have = np.zeros(n, bool)
        self.epoch_ns: int | None = None
        self.pending_state: list[tuple[int, list[float]]] = []
        self.pending_odom: list[tuple[int, tuple[float, ...]]] = []
        self.plant_diag: dict[str, str] = {}
        self.ctrl_diag: dict[str, str] = {}
        self.count = 0
        self.last_k = -1
        self.finished = False  # plant/finished was received
        self.heard = 0  # messages handled (the end waits until they stop coming)

    def index(self, ns: int) -> int | None:
        if self.epoch_ns is None:
            return None
        k = round((ns - self.epoch_ns) / self.h_ns)
        return k if 0 <= k < self.steps else None

    def set_epoch(self, ns: int) -> None:
        self.epoch_ns = ns
        for ns_, vals in self.pending_state:
            self.add_state(ns_, vals)
        for ns_, pose in self.pending_odom:
            self.add_odom(ns_, pose)
        for ns_, rates in self.pending_wheels:
            self.add_wheels(ns_, rates)
        self.pending_state, self.pending_odom, self.pending_wheels = [], [], []

    def add_state(self, ns: int, vals: list[float]) -> None:
        if self.epoch_ns is None:
            self.pending_state.append((ns, vals))
            return
        k = self.index(ns)
        if k is None or len(vals) != len(wire.STATE_LABELS):
            return
        self.state[k] = vals
        self.have[k] = True
        self.count += 1
        self.last_k = max(self.last_k, k)

    def _put(self, rows: np.ndarray, pending: list, ns: int, value: tuple) -> None:
        """Row k of ``rows`` (k from the stamp), or wait in ``pending`` for the epoch."""
        if self.epoch_ns is None:
            pending.append((ns, value))
            return
        k = self.index(ns)
        if k is not None:
            rows[k] = value

    def add_wheels(self, ns: int, rates: tuple[float, float]) -> None:
        self._put(self.wheels, self.pending_wheels, ns, rates)

    def add_odom(self, ns: int, odom: tuple[float, ...]) -> None:
        """odom: the true pose (x, y, theta) and its twist, the true (v, w)."""
        if self.epoch_ns is None:
            self.pending_odom.append((ns, odom))
            return
        self._put(self.pose, self.pending_odom, ns, odom[:3])
        self._put(self.true_y, self.pending_odom, ns, odom[3:5])

    def trace(self, reference) -> dict[str, np.ndarray]:
        col = self.state
        ix = wire.STATE_INDEX

        def pair(a: str, b: str) -> np.ndarray:
            return np.stack([col[:, ix[a]], col[:, ix[b]]], axis=1)

        t = np.arange(self.steps) * self.h
        pose_d = np.array([reference.pose(k * self.h) for k in range(self.steps)]) \
            if self.steps else np.zeros((0, 3))
        return {
            "t": t, "y": pair("y_v", "y_omega"), "yd": pair("yd_v", "yd_omega"),
            # the wheel pairs back in core's order (controller/state has REP-103's), as the
            # offline trace has them
            "u": wire.paper_order(pair("u_l", "u_r")),
            "u_eq": wire.paper_order(pair("u_eq_l", "u_eq_r")),
            "u_sw": wire.paper_order(pair("u_sw_l", "u_sw_r")), "s": pair("s1", "s2"),
            "s_norm": col[:, ix["s_norm"]], "xi": col[:, ix["xi"]],
            "sigma": col[:, ix["sigma"]], "learning": col[:, ix["learning"]] > 0.5,
            "w_norms": col[:, [ix["w1"], ix["w2"], ix["w3"], ix["w4"]]],
            "saturated": col[:, ix["saturated"]] > 0.5, "pose": self.pose, "pose_d": pose_d,
            "compute_us": col[:, ix["compute_us"]], "held": col[:, ix["held"]] > 0.5,
            "received": self.have.copy(), "wheel_rates": self.wheels, "y_true": self.true_y,
        }


def _monitor(rec: _Recorder, namespace: str | None, context):
    """The runner's rclpy node (imported here: the offline commands must not need rclpy)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from arnnedvsc_ros.nodes.base import LATCHED_QOS, RECORD_QOS, drain, subscription

    ns = "/" + namespace.strip("/") if namespace else "/"
    node = Node("arnnedvsc_run_monitor", namespace=ns, context=context,
                start_parameter_services=False)
    plant_name = (ns.rstrip("/") + "/plant_simulator")
    ctrl_name = (ns.rstrip("/") + "/controller")

    def on_state(msg: JointState) -> None:
        rec.add_state(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                      list(msg.position))

    def on_wheels(msg: JointState) -> None:
        if len(msg.velocity) >= 2:
            rec.add_wheels(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                           (msg.velocity[0], msg.velocity[1]))

    def on_odom(msg: Odometry) -> None:
        p, tw = msg.pose.pose, msg.twist.twist
        rec.add_odom(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                     (p.position.x, p.position.y,
                      wire.quaternion_yaw(p.orientation.z, p.orientation.w),
                      tw.linear.x, tw.angular.z))

    def on_epoch(msg: Header) -> None:
        rec.set_epoch(msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec)

    def on_finished(_msg: Header) -> None:
        rec.finished = True

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == plant_name:
                rec.plant_diag = {kv.key: kv.value for kv in st.values}
            elif st.name == ctrl_name:
                rec.ctrl_diag = {kv.key: kv.value for kv in st.values}

    subs = {}

    def draining(name, handle):
        def cb(msg) -> None:
            handle(msg)
            rec.heard += 1 + drain(subs[name], handle)
        return cb

    subs["state"] = subscription(node, JointState, wire.CONTROLLER_STATE,
                                 draining("state", on_state), RECORD_QOS)
    subs["odom"] = subscription(node, Odometry, wire.GROUND_TRUTH, draining("odom", on_odom),
                                RECORD_QOS)
    # deep like a recorder's queue: a monitor that falls behind for a moment loses no sample
    subs["wheels"] = subscription(node, JointState, wire.WHEEL_STATES,
                                  draining("wheels", on_wheels), RECORD_QOS)
    node.state_sub = subs["state"]
    subscription(node, Header, wire.EPOCH, on_epoch, LATCHED_QOS)
    subscription(node, Header, wire.PLANT_FINISHED, on_finished, LATCHED_QOS)
    subscription(node, DiagnosticArray, wire.DIAGNOSTICS, on_diag, 50)
    return node


def _f(d: dict[str, str], key: str) -> float:
    try:
        return float(d[key])
    except (KeyError, ValueError):
        return math.nan


def run_system(config: str | Path, overrides: dict[str, Any] | None = None,
               mode: str | None = None, duration: float | None = None,
               namespace: str | None = None, out: str | Path | None = None,
               extra_nodes: list[NodeSpec] | None = None, progress: bool = True,
               env: dict[str, str] | None = None, start_timeout: float = 30.0,
               one_process: bool = False, keep_temp: bool = False,
               label: str | None = None) -> RunResult:
    """Run the system once; raise RunError if a node fails. Never leaves a process behind:
    the nodes end by themselves with the run (``plant/finished``), are stopped if they do
    not, and die with this process if it is killed (``nodes/lifecycle.py``); nor (unless
    ``keep_temp``) its temporary folder. ``label``: the run's name in its metrics (default:
    the ``out`` folder's name)."""
    tmp = Path(tempfile.mkdtemp(prefix="arnnedvsc_run_"))
    try:
        return _run_in(tmp, config, overrides, mode, duration, namespace, out, extra_nodes,
                       progress, env, start_timeout, one_process, label)
    finally:
        if keep_temp:
            print(f"arnnedvsc run: kept the temporary folder {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def _run_in(tmp: Path, config, overrides, mode, duration, namespace, out, extra_nodes,
            progress, env, start_timeout, one_process, label) -> RunResult:
    """:func:`run_system` with its temporary folder ``tmp`` (logs, the merged preset)."""
    preset = tmp / "parameters.yaml"
    merged = resolve_preset(config, overrides or {}, mode, duration, preset)
    values = _values_for_runner(merged)
    if not values["sim.duration"]:
        raise RunError("parameter 'sim.duration' = 0: 'run until stopped' is for ros2 launch "
                       "and ros2 run; arnnedvsc run needs a duration > 0", 2)
    lockstep = values["timing.mode"] == "lockstep"
    prio = values["timing.realtime_priority"]
    if not lockstep and not rtsched.permitted(prio):
        print(f"arnnedvsc run: warning: {rtsched.not_permitted_message(prio)}", file=sys.stderr)
    h = values["sample_time"]
    steps = factory.steps_of(values)
    rec = _Recorder(steps, h)
    specs = []
    for name in NODES:
        if one_process and name == "controller":
            continue  # runs inside the plant's process (plant_and_controller)
        # the monitor (and a recorder) must get everything from sample 0
        readers = 1 + sum(s.name == "recorder" for s in extra_nodes or [])
        sets = as_ros_args(node_overrides(name, values["timing.mode"], readers))
        module = "plant_and_controller" if one_process and name == "plant_simulator" else name
        ros_args = node_args(preset, namespace, sets)
        if one_process and name == "plant_simulator" and lockstep:
            # only the controller of the pair follows /clock: a node-specific section
            extra = tmp / "controller_sim_time.yaml"
            extra.write_text("controller:\n  ros__parameters:\n    use_sim_time: true\n"
                             + (f"/{namespace.strip('/')}/controller:\n  ros__parameters:\n"
                                "    use_sim_time: true\n" if namespace else ""))
            ros_args += ["--params-file", str(extra)]
        specs.append(NodeSpec(name, f"arnnedvsc_ros.nodes.{module}", ros_args,
                              dict(env or {})))
    for spec in extra_nodes or []:
        # the run's parameters first (a recorder stores them, and takes its recorder.*
        # settings from them); the spec's own -p values win over the file
        specs.append(NodeSpec(spec.name, spec.module,
                              ["--params-file", str(preset), *spec.ros_args], dict(spec.env)))

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    stop = {"signal": None}

    def on_signal(signum, _frame) -> None:
        stop["signal"] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    procs: list[Process] = []
    ctx = rclpy.Context()
    codes: dict[str, int | None] = {}
    error: RunError | None = None
    sampler = ProcSampler()
    try:
        rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
        probe = _graph_probe(namespace, ctx)  # discovers the graph while the kernels load
        # before any node starts: the start-up clock is not the compile's
        _prime_kernels(values, on_signal)
        _refuse_if_taken(probe, ctx, stop)
        node = _monitor(rec, namespace, ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        # the plant last, once the monitor hears the controller: no sample goes unrecorded
        for spec in specs:
            if spec.name != "plant_simulator":
                procs.append(Process(spec, tmp))
        t_wait = time.monotonic() + start_timeout
        while not one_process and node.state_sub.get_publisher_count() == 0 \
                and time.monotonic() < t_wait and stop["signal"] is None \
                and all(p.poll() is None for p in procs):
            executor.spin_once(timeout_sec=0.05)
        procs.append(Process(next(s for s in specs if s.name == "plant_simulator"), tmp))
        wall0 = time.monotonic()  # the plant's own start-up clock (the others' came first)
        # generous wall limits: start-up (discovery, imports), then the run itself
        # (real time: a loaded machine runs the plant slow, 0.7x was seen; it still tracks)
        rt_budget = steps * h * (3.0 if not lockstep else 20.0) + start_timeout + 10.0
        line = ProgressLine() if progress else None
        seen_k, seen_at = -2, time.monotonic()  # stall watch: the newest sample, and when
        early: dict[str, float] = {}  # exit 0 seen before plant/finished was: when
        quiet = _Quiet(rec)
        while True:
            # handle callbacks for ~50 ms, then look after the processes
            t_spin = time.monotonic() + 0.05
            while time.monotonic() < t_spin:
                executor.spin_once(timeout_sec=0.05)
            if stop["signal"] is not None:
                error = RunError(f"interrupted by signal {stop['signal']}", 130)
                break
            sampler.sample(procs, progress=max(rec.last_k + 1, 0) / steps
                           if rec.epoch_ns is not None and not rec.finished else None)
            now = time.monotonic()
            over = rec.finished or rec.plant_diag.get("finished") == "1"
            bad = ended_badly({p.spec.name: p.poll() for p in procs}, over, early, now)
            dead = [p for p in procs if p.spec.name in bad]
            if dead:
                p = dead[0]
                time.sleep(0.3)  # let the others that fail the same way say so too
                msgs = "\n".join(f"--- {q.spec.name} (exit {q.poll()}) ---\n"
                                 + _tail(q.output()) for q in procs if q.poll() is not None)
                code = p.poll()
                what = (f"exited with code {code}" if code else "ended (exit 0) before the run "
                        f"was over (no plant/finished within {END_GRACE_S:g} s)")
                error = RunError(f"node {p.spec.name} {what}:\n{msgs}", 2 if code == 2 else 1)
                break
            if over and (rec.last_k >= steps - 1 or quiet.for_s() > QUIET_S):
                break  # every sample is in, or what is still on its way stopped coming
            if now - wall0 > rt_budget:
                error = RunError(f"the run did not finish within {rt_budget:.0f} s "
                                 f"(sim time {max(rec.last_k, 0) * h:.2f} s)")
                break
            if now - wall0 > start_timeout and rec.epoch_ns is None:
                error = RunError(f"the plant did not start within {start_timeout:.0f} s:\n"
                                 + "\n".join(f"--- {q.spec.name} ---\n" + _tail(q.output())
                                             for q in procs))
                break
            if rec.epoch_ns is None or rec.last_k != seen_k:
                seen_k, seen_at = rec.last_k, now
            elif lockstep and now - seen_at > STALL_S and rec.plant_diag.get("finished") != "1":
                error = RunError(_stall_message(rec, h, now - seen_at))
                break
            if line is not None:
                line.show(_progress_text(rec, steps, h))
        # final diagnostics of the plant arrive after 'finished'; then the nodes end by
        # themselves (the plant a second after its last sample, the others after it)
        # (and the monitor takes what is still queued for it)
        end = time.monotonic() + END_WAIT_S
        while error is None and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
            sampler.sample(procs)
            if time.monotonic() > end - END_WAIT_S + 0.3 and quiet.for_s() > QUIET_S \
                    and all(p.poll() is not None for p in procs):
                break
        if line is not None:
            line.end()
        executor.shutdown()
        node.destroy_node()
    finally:
        ended_alone = {p.spec.name: p.poll() for p in procs}
        if error is None and any(c is None for c in ended_alone.values()):
            _ask_for_stacks([p for p in procs if ended_alone[p.spec.name] is None])
        codes = stop_all(procs)
        logs = {p.spec.name: p.output() for p in procs}
        rclpy.try_shutdown(context=ctx)
        for s, h_old in old.items():
            signal.signal(s, h_old)
    if error is not None:
        raise error
    late = [n for n, c in ended_alone.items() if c is None]
    if late:
        # every node must end with the run; one that had to be stopped is a defect
        raise RunError("the run finished, but these nodes did not end by themselves within "
                       f"{END_WAIT_S:g} s (stopped): {', '.join(late)}\n"
                       + "\n".join(f"--- {n}, where it was ---\n" + _tail(logs[n], 40)
                                    for n in late))
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        raise RunError("nodes ended with an error after the run: "
                       + ", ".join(f"{n} (exit {c})" for n, c in bad.items())
                       + "\n" + "\n".join(f"--- {p.spec.name} ---\n" + _tail(p.output())
                                           for p in procs if p.spec.name in bad))
    reference = factory.build_reference(values)
    trace = rec.trace(reference)
    metrics = metrics_of(trace, values, rec.plant_diag, rec.ctrl_diag)
    metrics.update(sampler.metrics())
    metrics["label"] = label or (Path(out).resolve().name if out is not None else "run")
    result = RunResult(values, trace, metrics, rec.plant_diag, rec.ctrl_diag, codes, logs)
    if out is not None:
        write_outputs(result, Path(out), preset)
    return result


def _prime_kernels(values: dict[str, Any], on_signal) -> None:
    """Compile (cold cache) or load the kernels the nodes will prime, in this process and
    before the nodes and their start timeout start: a cold compile (~40 s, more beside other
    work) is longer than the timeout, and three nodes compiling at once are slower still.
    The nodes then load them from the cache. A compile says so in one line."""
    def say(text: str) -> None:
        print(f"arnnedvsc run: {text}", file=sys.stderr, flush=True)

    def interrupt(_signum, _frame) -> None:
        raise KeyboardInterrupt

    t0 = time.monotonic()
    for s in (signal.SIGINT, signal.SIGTERM):  # a compile takes minutes: a signal ends it
        signal.signal(s, interrupt)
    try:
        factory.prime_run(values, say)
        if time.monotonic() - t0 > factory.COMPILE_NOTICE_S:
            say(f"kernels ready after {time.monotonic() - t0:.0f} s; starting the nodes")
    except KeyboardInterrupt:
        raise RunError("interrupted while compiling the kernels (no node was started)",
                       130) from None
    except Exception:  # a set the nodes refuse: theirs to report
        pass
    finally:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, on_signal)


# how long the runner looks for another system before any node starts (while the kernels load)
DISCOVERY_S = 2.0


def _graph_probe(namespace: str | None, ctx):
    """A node with no endpoints in the run's namespace: its participant discovers the graph
    (the middleware's own threads do, no spin needed) for :func:`_refuse_if_taken`."""
    from rclpy.node import Node

    ns = "/" + namespace.strip("/") if namespace else "/"
    probe = Node("arnnedvsc_run_probe", namespace=ns, context=ctx,
                 start_parameter_services=False)
    probe.discovering_since = time.monotonic()
    return probe


def _refuse_if_taken(probe, ctx, stop: dict) -> None:
    """RunError (exit 2, one line) if another system publishes on this run's topics in this
    domain and namespace, seen within DISCOVERY_S of the probe's start (and at least 0.5 s
    from now), before any node of this run starts and before the monitor subscribes to
    anything: the other system is undisturbed."""
    from arnnedvsc_ros.nodes.base import another_system_message

    try:
        topics = [probe.resolve_topic_name(t) for t in (
            wire.WHEEL_STATES, wire.MOTOR_VOLTAGES, wire.REFERENCE, wire.CONTROLLER_STATE)]
        end = max(probe.discovering_since + DISCOVERY_S, time.monotonic() + 0.5)
        while stop["signal"] is None:
            for t in topics:
                if probe.count_publishers(t) > 0:
                    raise RunError(another_system_message(t, ctx.get_domain_id(),
                                                          probe.get_namespace()), 2)
            if time.monotonic() > end:
                return
            time.sleep(0.05)  # the graph is updated by the middleware's own threads
    finally:
        probe.destroy_node()


def ended_badly(codes: dict[str, int | None], over: bool, early: dict[str, float],
                now: float) -> list[str]:
    """The nodes whose end is a failure. Exit 0 is a node ending with the run (after
    plant/finished, which may reach this monitor later than it reached the node: ``over`` is
    what the monitor knows); any other exit, or an exit 0 that no plant/finished follows
    within END_GRACE_S, is a failure. ``early`` (updated): when each exit 0 was first seen
    while the run was not over."""
    for name, code in codes.items():
        if code == 0 and not over:
            early.setdefault(name, now)
    return [n for n, c in codes.items() if c not in (None, 0)
            or (not over and n in early and now - early[n] > END_GRACE_S)]


class _Quiet:
    """How long the monitor has heard nothing new (``_Recorder.heard`` unchanged)."""

    def __init__(self, rec: _Recorder) -> None:
        self.rec, self.n, self.at = rec, -1, time.monotonic()

    def for_s(self) -> float:
        now = time.monotonic()
        if self.rec.heard != self.n:
            self.n, self.at = self.rec.heard, now
        return now - self.at


STALL_S = 5.0  # no new sample for this long (wall time) once running: report the stall


def _stall_message(rec: _Recorder, h: float, waited: float) -> str:
    """What a stalled clock waits for, from the newest diagnostics of plant and controller."""
    k = int(float(rec.plant_diag.get("steps", rec.last_k + 1)))
    c = rec.ctrl_diag
    if c.get("waiting_for_reference") == "1":
        what = "the controller waits for the reference samples of it (trajectory on /clock?)"
    else:
        what = "the plant waits for the controller's motor_voltages answer to it"
    seen = ", ".join(f"{n} {c[n]}" for n in ("computed", "misstamped_states", "old_states",
                                             "dropped_states") if n in c)
    return (f"the simulated clock stalled at t = {k * h:.4f} s (sample {k}) for {waited:.0f} "
            f"s: {what}" + (f" (controller: {seen})" if seen else ""))


def _ask_for_stacks(procs: list[Process]) -> None:
    """SIGUSR1 to each node itself (not its group): it writes its threads' stacks to its
    log (``lifecycle.stacks_on_request``)."""
    for p in procs:
        try:
            os.kill(p.popen.pid, signal.SIGUSR1)
        except ProcessLookupError:
            pass
    time.sleep(STACKS_WAIT_S)


def _tail(text: str, lines: int = 15) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def _progress_text(rec: _Recorder, steps: int, h: float) -> str:
    k = rec.last_k
    if k < 0:
        return "  waiting for the plant to start ..."
    row = rec.state[k]
    ix = wire.STATE_INDEX
    ev = row[ix["yd_v"]] - row[ix["y_v"]]
    ew = row[ix["yd_omega"]] - row[ix["y_omega"]]
    late = rec.plant_diag.get("late_periods", "0")
    behind = ""
    if rec.plant_diag.get("falling_behind") == "1":
        behind = f"  FALLING BEHIND (sim clock {_f(rec.plant_diag, 'clock_lag_s'):.2f} s late)"
    return (f"  t = {k * h:6.2f} / {steps * h:.2f} s   e_v = {ev:+.4f} m/s   "
            f"e_w = {ew:+.4f} rad/s   late periods {late}{behind}")


def _as_analysed(trace: dict[str, np.ndarray], values: dict[str, Any], reference
                 ) -> tuple[np.ndarray, ...]:
    """(Y, Y_d, U, pose) per sample as docs/bags.md's analysis takes them from a bag."""
    r, sep = values["dmr.wheel_radius"], values["dmr.wheel_separation"]
    y = wire.body_rates(trace["wheel_rates"][:, 0], trace["wheel_rates"][:, 1], r, sep).T
    y = np.where(np.isfinite(y), y, trace["y"])  # no wheel_states heard: the controller's Y
    yd = trace["yd"].copy()
    gap = ~np.isfinite(yd).all(axis=1)
    if gap.any():  # the reference topic carries exactly reference.output(k h)
        yd[gap] = [reference.output(tk) for tk in trace["t"][gap]]
    u = trace["u"].copy()
    bad = ~np.isfinite(u).all(axis=1)
    if bad.any():  # the driver holds the last command (0 V before the first)
        last = np.maximum.accumulate(np.where(~bad, np.arange(len(u)), -1))
        u = np.where(last[:, None] >= 0, u[np.maximum(last, 0)], 0.0)
    pose = trace["pose"].copy()
    have = np.isfinite(pose).all(axis=1)
    if have.sum() > 1:  # linear between odom samples, none outside them
        t, th = trace["t"], trace["t"][have]
        inside = (t >= th[0]) & (t <= th[-1])
        cols = [pose[have, 0], pose[have, 1], np.unwrap(pose[have, 2])]
        pose[inside] = np.column_stack([np.interp(t[inside], th, c) for c in cols])
    return y, yd, u, pose


def metrics_of(trace: dict[str, np.ndarray], values: dict[str, Any],
               plant_diag: dict[str, str], ctrl_diag: dict[str, str] | None = None
               ) -> dict[str, Any]:
    """``arnnedvsc sim``'s metrics on the recorded samples, plus the timing of the run."""
    ok = trace["received"]
    if not ok.any():
        raise RunError("no controller/state sample was received")
    # the samples and sources `arnnedvsc analyze` takes from the run's bag, so both give one
    # number: every sample the plant ran, Y from wheel_states, Y_d of the reference, U the
    # answer the driver held (also over a lost or held answer), the pose between odom samples
    y, yd, u, pose = _as_analysed(trace, values, factory.build_reference(values))
    sel = np.isfinite(y).all(axis=1) & np.isfinite(yd).all(axis=1)
    if not sel.any():
        raise RunError("no sample with a state and a reference was recorded")
    m: dict[str, Any] = tracking_metrics(trace["t"][sel], y[sel], yd[sel], u[sel], None, None,
                                         trace["saturated"][sel], trace["sigma"][sel],
                                         steady_from=values["reference.ramp_time"])
    m.update(pose_where_known(trace["t"][sel], y[sel], yd[sel], u[sel], pose[sel],
                              trace["pose_d"][sel], steady_from=values["reference.ramp_time"]))
    # the error on the true motion: the plant's ground truth (its twist) where it was sent
    m.update(truth_where_known(trace["t"][sel], y[sel], yd[sel], u[sel], trace["y_true"][sel],
                               steady_from=values["reference.ramp_time"]))
    rtf = _f(plant_diag, "realtime_factor")  # 0 (or nan) from a plant that never ran
    m["wall_s"] = _f(plant_diag, "sim_time") / rtf if rtf > 0 else math.nan
    for key in TIMING_KEYS:
        m[key] = _f(plant_diag, key)
    m["latency_max_ms"] = _f(plant_diag, "latency_max_ms")
    m["plant_commands"] = _f(plant_diag, "commands")
    # the counts of the run: the plant's (core/metrics.PLANT_COUNTS), as the analysis of its
    # bag reports them; "steps" is the run's samples, not only those with a reference
    m.update(plant_counts(plant_diag))
    m.update(controller_counts(ctrl_diag or {}))
    if not isinstance(m["steps"], int):
        m["steps"] = len(ok)
    m["samples_used"] = int(sel.sum())
    m["samples_without_wheel_state"] = int((~np.isfinite(trace["wheel_rates"]).all(axis=1)).sum())
    events = safety_events(trace["t"], values["sample_time"], ok, trace["held"], trace["u"],
                           values["plant.command_timeout"],
                           parse_spans(plant_diag.get("command_timeout_spans")))
    m["safety_events"] = [e.as_dict() for e in events]
    m["unanswered_states"] = int((~ok).sum())
    m["samples_received"] = int(ok.sum())
    m["samples_held"] = int((ok & trace["held"]).sum())
    m["samples_expected"] = len(ok)
    m["mode"] = values["timing.mode"]
    m["compute_delay"] = params.compute_delay_of(values, ros=True)
    m["controller"] = values["controller.type"]
    cu = trace["compute_us"][ok]
    cu = cu[np.isfinite(cu)]
    m["compute_p50_us"] = float(np.percentile(cu, 50)) if cu.size else math.nan
    m["compute_p99_us"] = float(np.percentile(cu, 99)) if cu.size else math.nan
    return m


def write_outputs(result: RunResult, out: Path, preset: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
             for k, v in result.metrics.items()}
    (out / "metrics.json").write_text(json.dumps(clean, indent=2, sort_keys=True) + "\n")
    np.savez_compressed(out / "trace.npz", **result.trace)
    (out / "parameters.yaml").write_text(preset.read_text())
    for name, text in result.logs.items():
        (out / f"{name}.log").write_text(text)


def default_env() -> dict[str, str]:
    """Nothing forced: the caller's ROS_DOMAIN_ID etc. apply (tests set their own)."""
    return {k: v for k, v in os.environ.items() if k.startswith("ROS_")}
