"""Before any node of a run starts: the kernels are ready, and no other system is running in
this domain and namespace."""

from __future__ import annotations

import signal
import sys
import time
from typing import Any

from arnnedvsc_ros import warmup
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.runner.result import RunError


def prime_kernels(values: dict[str, Any], on_signal) -> None:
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
        warmup.prime_run(values, say)
        if time.monotonic() - t0 > warmup.COMPILE_NOTICE_S:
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


def graph_probe(namespace: str | None, ctx):
    """A node with no endpoints in the run's namespace: its participant discovers the graph
    (the middleware's own threads do, no spin needed) for :func:`refuse_if_taken`."""
    from rclpy.node import Node

    ns = "/" + namespace.strip("/") if namespace else "/"
    probe = Node("arnnedvsc_run_probe", namespace=ns, context=ctx,
                 start_parameter_services=False)
    probe.discovering_since = time.monotonic()
    return probe


def refuse_if_taken(probe, ctx, stop: dict) -> None:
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
