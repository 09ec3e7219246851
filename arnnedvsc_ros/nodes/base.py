"""rclpy plumbing shared by the nodes: QoS profiles, diagnostics helpers and ``run_node``
(the executor it spins: :mod:`.executor`; ``hot`` and ``LeanExecutor`` re-exported)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header

from arnnedvsc_ros import params
from arnnedvsc_ros.nodes import lifecycle, rtsched
from arnnedvsc_ros.nodes.executor import LeanExecutor as LeanExecutor  # re-exported
from arnnedvsc_ros.nodes.executor import hot as hot  # re-exported: the nodes import it here
from arnnedvsc_ros.nodes.executor import make_executor
from arnnedvsc_ros.nodes.plant_guard import PlantGuard
from arnnedvsc_ros.params import ParameterError

# Commands and states: reliable (a lost sample is a lost control period), shallow (only the
# newest matters; a deep queue would only replay stale data after a stall).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
STATE_QOS = COMMAND_QOS
# What recorders take every sample of (controller/state, odom): reliable and deep, so a
# recorder that falls behind for a moment loses nothing (a reliable KEEP_LAST writer drops
# samples its reader has not acknowledged once its history is full).
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Latched: published once (the path, the epoch), delivered to late joiners.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# the readers of the plant's epoch and end: latched too, but deep, so that a stranger's
# announcements cannot push the plant's one out of the queue before the node takes it (a
# reader of depth 1 lost the plant's only epoch behind a stranger's 10 Hz ones beside a CPU
# hog: the run monitor kept every sample pending and recorded none)
GUARD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


REFUSED = "refused to start: "  # the one line of a node that refuses (the runner reads it)


def reference_qos(depth: int) -> QoSProfile:
    """The reference window: reliable, transient-local, so a controller that joins late still
    gets the samples published ahead of time."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def steady_clock() -> Clock:
    """Wall timers that must not follow /clock (watchdogs, diagnostics, the real-time loop)."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def status(node: Node, message: str, values: dict, level: bytes = DiagnosticStatus.OK,
           name: str | None = None) -> DiagnosticStatus:
    """A DiagnosticStatus named after the node's full name; values stringified (%.6g)."""
    kv = [KeyValue(key=k, value=(f"{v:.6g}" if isinstance(v, float) else str(v)))
          for k, v in values.items()]
    return DiagnosticStatus(level=level, name=name or node.get_fully_qualified_name(),
                            message=message, hardware_id="arnnedvsc_sim", values=kv)


class RefusedError(Exception):
    """This node must not start: the reason is one line; ``run_node`` logs it, exit 2."""


def another_system_message(topic: str, domain: int, namespace: str) -> str:
    """One line, the same from ``arnnedvsc run`` and from a node."""
    return (f"another system already publishes on {topic} in ROS domain {domain}, namespace "
            f"{namespace or '/'}: two systems there would answer each other's samples; give "
            "this one its own namespace (arnnedvsc run --namespace NAME; ros2: -r __ns:=/NAME) "
            "or its own ROS_DOMAIN_ID")


def refuse_if_shared(node: Node, pub, also: str | None = None) -> None:
    """Before this node's first output (call it there; it checks once): raise RefusedError if a
    publisher other than ``pub`` is on ``pub``'s topic (a second plant, controller or
    trajectory: another system in this domain and namespace) and, with ``also``, a second
    one on that topic too (a plant restarted after a crash still sees its old self in the
    graph for a while, but not a second controller)."""
    if getattr(node, "_arnnedvsc_alone", False):
        return
    node._arnnedvsc_alone = True
    if node.count_publishers(pub.topic_name) > 1 \
            and (also is None or node.count_publishers(also) > 1):
        raise RefusedError(another_system_message(pub.topic_name, node.context.get_domain_id(),
                                             node.get_namespace()))


def realtime_priority(node: Node, priority: int, mode: str = "realtime") -> None:
    """SCHED_FIFO at ``priority`` for every thread of the process (the executor's and the DDS
    threads), so the 2.5 ms loop is not queued behind ordinary work. Real time only: a
    lock-step run is not timed, and a FIFO process running flat out would starve the machine.
    Without the permission it says once how to get it (the plant warns; the others, which
    share the same cause, note it) and runs on with ordinary scheduling."""
    if priority <= 0 or mode != "realtime":
        return
    try:
        n = rtsched.apply_fifo(priority)
        node.get_logger().info(f"SCHED_FIFO priority {priority} on {n} threads")
    except OSError as exc:
        text = rtsched.not_permitted_message(priority, exc)
        if node.get_name() == "plant_simulator":
            node.get_logger().warning(text)
        else:
            node.get_logger().info(text)


def run_node(make: Callable[[], Node] | Sequence[Callable[[], Node]],
             args: Sequence[str] | None = None) -> int:
    """Init rclpy, build the node(s), spin until the run ends or SIGINT/SIGTERM; exit 2 on a
    bad parameter, 0 otherwise.

    Each node constructor validates the run's whole parameter set (:func:`validate_run_set`)
    and then declares its own before it creates any publisher, and raises ParameterError if
    they are invalid: then nothing was advertised. Several nodes (plant and controller in one
    process) share one executor. Signals: the first SIGINT/SIGTERM ends the spin (rclpy's
    handler shuts the context down); every later one is ignored, so closing (the recorder's
    bag, destroy_node) is never interrupted by a KeyboardInterrupt. After a run, once every
    node is closed, the teardown is bounded (``lifecycle.bound_teardown``).
    """
    makers = [make] if callable(make) else list(make)
    lifecycle.quiet_signals()
    if lifecycle.die_with_parent():
        return 0  # the runner that started this process is gone already
    rclpy.init(args=args)
    if lifecycle.signalled():  # between the imports and rclpy's own handler
        rclpy.try_shutdown()
        lifecycle.ignore_signals()
        return 0
    nodes: list[Node] = []
    ran = False
    try:
        try:
            for m in makers:
                nodes.append(m())
        except ParameterError as exc:
            rclpy.logging.get_logger("arnnedvsc").fatal(f"invalid parameters: {exc}")
            print(f"invalid parameters: {exc}", file=sys.stderr, flush=True)
            return 2
        except Exception:
            if rclpy.ok():
                raise
            return 0  # a signal during start-up: the context is gone, nothing to run
        try:
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
        except Exception:
            if rclpy.ok():
                raise
            return 0  # a signal while the executor was built: as above
        try:
            executor.spin()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RefusedError as exc:
            rclpy.logging.get_logger("arnnedvsc").fatal(str(exc))
            print(f"{REFUSED}{exc}", file=sys.stderr, flush=True)
            return 2
        ran = True
    finally:
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as exc:
                    print(f"error while closing: {exc}", file=sys.stderr)
        if ran:  # the node's work is closed: what is left is rclpy's and DDS's teardown
            lifecycle.bound_teardown()
        for node in nodes:
            try:
                node.destroy_node()
            except Exception:  # a handle the shut-down context already took
                pass
        rclpy.try_shutdown()
        lifecycle.ignore_signals()
    return 0


def validate_run_set(node: Node) -> None:
    """Validate the run's whole parameter set, as given to this node (the ``/**`` preset, the
    command line), not only what it declares: every node of a run then refuses a bad set at
    the same moment with the same message (a launch ends at once, not with half the nodes
    running). Call it first in the constructor; raises ParameterError."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    given = {n: _plain(p.value) for n, p in overrides.items() if n in params.BY_NAME}
    params.validate(given)


def _plain(value):
    # rclpy hands arrays back as array.array; the schema wants lists
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return value.tolist()
    return value


def end_with_plant(node: Node, linger_s: float = 0.3,
                   activity: Callable[[], int] | None = None, max_s: float = 10.0) -> None:
    """End this process ``linger_s`` after the plant announces that its run is over
    (``plant/finished``, latched), so messages still in flight are handled first. With
    ``activity`` (a count of the messages handled), only once it stopped changing for
    ``linger_s``, at most ``max_s`` after the announcement: a reader that runs behind
    (beside a CPU hog, seconds) takes what is still queued for it first."""
    state: dict = {"timer": None, "n": None, "t0": 0.0}
    node.run_over = False

    def stop() -> None:
        if activity is not None:
            n = activity()
            if n != state["n"] and time.monotonic() - state["t0"] < max_s:
                state["n"] = n
                return  # still taking messages: look again in linger_s
        state["timer"].cancel()
        node.get_logger().info("the plant finished its run: ending")
        rclpy.try_shutdown(context=node.context)

    def on_finished(_msg: Header) -> None:
        node.run_over = True
        if state["timer"] is None:
            state["n"] = activity() if activity is not None else None
            state["t0"] = time.monotonic()
            state["timer"] = node.create_timer(linger_s, stop, clock=steady_clock())

    guard_of(node).on_finished(on_finished)  # its own plant's only (plant_guard)


def guard_of(node: Node) -> PlantGuard:
    """The node's one :class:`~arnnedvsc_ros.nodes.plant_guard.PlantGuard`, the only reader
    of its plant's epoch and end (made on first use)."""
    guard = getattr(node, "_plant_guard", None)
    if guard is None:
        guard = PlantGuard(node, lambda topic, cb: subscription(node, Header, topic, cb,
                                                                GUARD_QOS))
        node._plant_guard = guard
    return guard


def main_of(make: Callable[[], Node]) -> Callable[[], None]:
    def main(args: Sequence[str] | None = None) -> None:
        sys.exit(run_node(make, args))
    return main


# --- cheaper entities -----------------------------------------------------------------------
# rclpy adds an incompatible-QoS event handler to every publisher and subscription by
# default; each is one more waitable the executor rebuilds its wait set from on every wake-up,
# which at 400 Hz dominates the executor's Python time. The nodes do without them.

def publisher(node: Node, msg_type, topic: str, qos):
    from rclpy.event_handler import PublisherEventCallbacks

    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(
                                     use_default_callbacks=False))


def subscription(node: Node, msg_type, topic: str, callback, qos,
                 message_lost: Callable[[int], None] | None = None, raw: bool = False):
    """``message_lost(n)``: the middleware reports n more messages of this topic lost (one
    more waitable: only for the inputs whose counters must add up). ``raw``: the callback
    gets the serialized bytes."""
    from rclpy.event_handler import SubscriptionEventCallbacks

    lost = None if message_lost is None else (lambda info: message_lost(info.total_count_change))
    return node.create_subscription(msg_type, topic, callback, qos, raw=raw,
                                    event_callbacks=SubscriptionEventCallbacks(
                                        message_lost=lost, use_default_callbacks=False))


def deserialized(raw: bytes, msg_type):
    """``raw`` decoded by rclpy (what nodes/cdr.py does not read: big-endian CDR); None if it
    cannot be."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(raw, msg_type)
    except Exception:
        return None


def drain(sub, callback, limit: int = 1000) -> int:
    """Take and handle every message already queued on ``sub`` (the executor takes one per
    wake-up; a burst of reference samples would cost one wake-up each)."""
    n = 0
    while n < limit:
        try:
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, sub.raw)
        except Exception:
            return n
        if got is None:
            return n
        callback(got[0])
        n += 1
    return n
