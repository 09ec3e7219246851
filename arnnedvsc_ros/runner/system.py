"""``arnnedvsc run``: the system's nodes as processes, supervised until the run is over.

The monitor that records the run is :mod:`.monitor`; its metrics are :mod:`.run_metrics`.
This module starts the processes (the plant last, once the monitor hears the controller),
watches them (a failed node, a stall, the wall-time budget, a signal), lets them end with the
run and stops any that do not; it never leaves a process behind.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.nodes import rtsched
from arnnedvsc_ros.nodes.base import REFUSED
from arnnedvsc_ros.params import ParameterError
from arnnedvsc_ros.progress import ProgressLine
from arnnedvsc_ros.runner.monitor import (
    STALL_S,
    Quiet,
    RunRecorder,
    monitor_node,
    progress_text,
    stall_message,
)
from arnnedvsc_ros.runner.preflight import graph_probe, prime_kernels, refuse_if_taken
from arnnedvsc_ros.runner.processes import NodeSpec, Process, node_args, stop_all
from arnnedvsc_ros.runner.procstat import ProcSampler
from arnnedvsc_ros.runner.result import RunError, RunResult
from arnnedvsc_ros.runner.roles import NODES, as_ros_args, node_overrides
from arnnedvsc_ros.runner.run_metrics import TIMING_KEYS, metrics_of, write_outputs

__all__ = ["TIMING_KEYS", "RunError", "RunResult", "default_env", "ended_badly",
           "resolve_preset", "run_system"]

# after the run: how long the nodes have to end by themselves (the wait ends as soon as they
# have). Generous, because rclpy's teardown of a node can take seconds on a loaded machine;
# a node still up then is asked for its stacks (SIGUSR1, into its log) and stopped
END_WAIT_S = 20.0
STACKS_WAIT_S = 1.0
# A node that ends (exit 0) when plant/finished reaches it may end before this monitor has
# heard plant/finished too: beside a CPU hog the monitor's queue runs seconds behind. Such an
# exit is only a failure if no plant/finished follows within this.
END_GRACE_S = 10.0
# after the run: the monitor takes what is still queued for it until nothing came for this
QUIET_S = 0.5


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
    prio = values["timing.realtime_priority"]
    if values["timing.mode"] != "lockstep" and not rtsched.permitted(prio):
        print(f"arnnedvsc run: warning: {rtsched.not_permitted_message(prio)}", file=sys.stderr)
    rec = RunRecorder(factory.steps_of(values), values["sample_time"])
    specs = _node_specs(tmp, preset, values, namespace, extra_nodes, env, one_process)
    sampler = ProcSampler()
    codes, logs = _run_nodes(_Run(tmp, specs, rec, values, namespace, progress, start_timeout,
                                  one_process, sampler))
    trace = rec.trace(factory.build_reference(values))
    metrics = metrics_of(trace, values, rec.plant_diag, rec.ctrl_diag)
    metrics.update(sampler.metrics(values["sim.duration"]))
    metrics["label"] = label or (Path(out).resolve().name if out is not None else "run")
    result = RunResult(values, trace, metrics, rec.plant_diag, rec.ctrl_diag, codes, logs)
    if out is not None:
        write_outputs(result, Path(out), preset)
    return result


def _node_specs(tmp: Path, preset: Path, values: dict[str, Any], namespace: str | None,
                extra_nodes: list[NodeSpec] | None, env: dict[str, str] | None,
                one_process: bool) -> list[NodeSpec]:
    """The processes of the run: the system's nodes (the controller inside the plant's
    process if ``one_process``), then ``extra_nodes`` (a recorder)."""
    specs = []
    for name in NODES:
        if one_process and name == "controller":
            continue  # runs inside the plant's process (plant_and_controller)
        # the monitor (and a recorder) must get everything from sample 0
        readers = 1 + sum(s.name == "recorder" for s in extra_nodes or [])
        sets = as_ros_args(node_overrides(name, values["timing.mode"], readers))
        module = "plant_and_controller" if one_process and name == "plant_simulator" else name
        ros_args = node_args(preset, namespace, sets)
        if one_process and name == "plant_simulator" and values["timing.mode"] == "lockstep":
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
    return specs


@dataclass
class _Run:
    """What the supervision of one run needs, and what it finds (``stop``, ``procs``)."""

    tmp: Path
    specs: list[NodeSpec]
    rec: RunRecorder
    values: dict[str, Any]
    namespace: str | None
    progress: bool
    start_timeout: float
    one_process: bool
    sampler: ProcSampler
    stop: dict = field(default_factory=lambda: {"signal": None})
    procs: list[Process] = field(default_factory=list)

    def on_signal(self, signum, _frame) -> None:
        self.stop["signal"] = signum


def _run_nodes(run: _Run) -> tuple[dict[str, int | None], dict[str, str]]:
    """Start the monitor and the nodes, supervise the run, let the nodes end; return their
    exit codes and logs. Raises RunError for a failed run or a node that had to be stopped;
    every process is gone when it returns or raises."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    old = {s: signal.signal(s, run.on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    ctx = rclpy.Context()
    error: RunError | None = None
    try:
        rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
        probe = graph_probe(run.namespace, ctx)  # discovers the graph while the kernels load
        # before any node starts: the start-up clock is not the compile's
        prime_kernels(run.values, run.on_signal)
        refuse_if_taken(probe, ctx, run.stop)
        node = monitor_node(run.rec, run.namespace, ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        _start_nodes(run, node, executor)
        error = _supervise(run, executor)
        if error is None:
            _let_them_end(run, executor)
        executor.shutdown()
        node.destroy_node()
    finally:
        procs = run.procs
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
    _check_ends(procs, ended_alone, codes, logs)
    return codes, logs


def _start_nodes(run: _Run, node, executor) -> None:
    """The plant last, once the monitor hears the controller: no sample goes unrecorded."""
    for spec in run.specs:
        if spec.name != "plant_simulator":
            run.procs.append(Process(spec, run.tmp))
    t_wait = time.monotonic() + run.start_timeout
    while not run.one_process and node.state_sub.get_publisher_count() == 0 \
            and time.monotonic() < t_wait and run.stop["signal"] is None \
            and all(p.poll() is None for p in run.procs):
        executor.spin_once(timeout_sec=0.05)
    run.procs.append(Process(next(s for s in run.specs if s.name == "plant_simulator"),
                             run.tmp))


def _supervise(run: _Run, executor) -> RunError | None:
    """Spin the monitor and watch the processes until the run is over; the error that ended
    it, or None."""
    rec, procs, steps, h = run.rec, run.procs, run.rec.steps, run.rec.h
    lockstep = run.values["timing.mode"] == "lockstep"
    wall0 = time.monotonic()  # the plant's own start-up clock (the others' came first)
    # generous wall limits: start-up (discovery, imports), then the run itself
    # (real time: a loaded machine runs the plant slow; it still tracks)
    rt_budget = steps * h * (3.0 if not lockstep else 20.0) + run.start_timeout + 10.0
    line = ProgressLine() if run.progress else None
    seen_k, seen_at = -2, time.monotonic()  # stall watch: the newest sample, and when
    early: dict[str, float] = {}  # exit 0 seen before plant/finished was: when
    run.quiet = quiet = Quiet(rec)
    try:
        while True:
            # handle callbacks for ~50 ms, then look after the processes
            t_spin = time.monotonic() + 0.05
            while time.monotonic() < t_spin:
                executor.spin_once(timeout_sec=0.05)
            if run.stop["signal"] is not None:
                return RunError(f"interrupted by signal {run.stop['signal']}", 130)
            run.sampler.sample(procs, progress=max(rec.last_k + 1, 0) / steps
                               if rec.epoch_ns is not None and not rec.finished else None)
            now = time.monotonic()
            over = rec.finished or rec.plant_diag.get("finished") == "1"
            bad = ended_badly({p.spec.name: p.poll() for p in procs}, over, early, now)
            if bad:
                return _failed(procs, next(p for p in procs if p.spec.name in bad))
            if over and (rec.last_k >= steps - 1 or quiet.for_s() > QUIET_S):
                return None  # every sample is in, or what is still on its way stopped coming
            if now - wall0 > rt_budget:
                return RunError(f"the run did not finish within {rt_budget:.0f} s "
                                f"(sim time {max(rec.last_k, 0) * h:.2f} s)")
            if now - wall0 > run.start_timeout and rec.epoch_ns is None:
                return RunError(f"the plant did not start within {run.start_timeout:.0f} s:\n"
                                + "\n".join(f"--- {q.spec.name} ---\n" + _tail(q.output())
                                            for q in procs))
            if rec.epoch_ns is None or rec.last_k != seen_k:
                seen_k, seen_at = rec.last_k, now
            elif lockstep and now - seen_at > STALL_S and rec.plant_diag.get("finished") != "1":
                return RunError(stall_message(rec, h, now - seen_at))
            if line is not None:
                line.show(progress_text(rec, steps, h))
    finally:
        if line is not None:
            line.end()


def _failed(procs: list[Process], p: Process) -> RunError:
    """The error of a node that failed, with the output of every node that has ended; a node
    that refused to start (another system in its domain and namespace, seen by the node when
    the runner's own look found none yet: discovery beside a CPU hog took over its 2 s) gives
    its one line."""
    refused = [ln[len(REFUSED):] for ln in p.output().splitlines() if ln.startswith(REFUSED)]
    if p.poll() == 2 and refused:
        return RunError(refused[-1], 2)
    time.sleep(0.3)  # let the others that fail the same way say so too
    msgs = "\n".join(f"--- {q.spec.name} (exit {q.poll()}) ---\n"
                     + _tail(q.output()) for q in procs if q.poll() is not None)
    code = p.poll()
    what = (f"exited with code {code}" if code else "ended (exit 0) before the run "
            f"was over (no plant/finished within {END_GRACE_S:g} s)")
    return RunError(f"node {p.spec.name} {what}:\n{msgs}", 2 if code == 2 else 1)


def _let_them_end(run: _Run, executor) -> None:
    """Final diagnostics of the plant arrive after 'finished'; then the nodes end by
    themselves (the plant a second after its last sample, the others after it), and the
    monitor takes what is still queued for it."""
    end = time.monotonic() + END_WAIT_S
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        run.sampler.sample(run.procs)
        if time.monotonic() > end - END_WAIT_S + 0.3 and run.quiet.for_s() > QUIET_S \
                and all(p.poll() is not None for p in run.procs):
            break


def _check_ends(procs: list[Process], ended_alone: dict[str, int | None],
                codes: dict[str, int | None], logs: dict[str, str]) -> None:
    """RunError if a node had to be stopped (every node must end with the run: one that did
    not is a defect) or ended with an error after the run."""
    late = [n for n, c in ended_alone.items() if c is None]
    if late:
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


def default_env() -> dict[str, str]:
    """Nothing forced: the caller's ROS_DOMAIN_ID etc. apply (tests set their own)."""
    return {k: v for k, v in os.environ.items() if k.startswith("ROS_")}
