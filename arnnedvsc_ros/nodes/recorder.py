"""recorder: every topic of the system into a rosbag2 MCAP bag (rosbag2 is not needed).

Subscribes with ``raw=True`` (no deserialisation: the CDR bytes go to disk as received) to
``recorder.topics`` (relative names, so a namespace moves them; ``/clock``,
``/diagnostics`` ... stay global) and, with ``recorder.all_topics``, to every topic that
appears. Each wake-up drains everything queued on the subscription, so the executor is
not the bottleneck at 400 Hz x every topic. Latched topics (``reference_path``,
``plant/epoch``, ``reference``) are subscribed transient-local so a late recorder still
gets them; discovered topics take their publishers' reliability and durability.

The bag: log time = receive time (system clock, as rosbag2 records), publish time = the
publisher's source timestamp; a topic enters the bag with its first message and its
publishers' offered QoS. Chunks are flushed every ``recorder.flush_interval``, so a
SIGKILL loses at most that much (``arnnedvsc bag reindex`` repairs the files);
SIGINT/SIGTERM finish the bag (summary, footer, metadata.yaml).

The run's parameters: the recorder declares every schema parameter given to it (the
runner passes it the run's parameters file) and asks ``plant_simulator``, ``trajectory``
and ``controller`` for theirs (``get_parameters`` services, in its namespace); the merged
set goes into the bag as a ``ros__parameters`` preset (custom_data ``arnnedvsc.parameters``
and the MCAP metadata record ``arnnedvsc``) with the package version, so
``arnnedvsc resim BAG`` can re-run it. Live changes are in the recorded
``/parameter_events``.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from typing import Any

from rcl_interfaces.srv import GetParameters
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from arnnedvsc_ros import params
from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import end_with_plant, run_node, steady_clock, validate_run_set
from arnnedvsc_ros.nodes.ros_params import declare
from arnnedvsc_ros.nodes.run_parameters import PEERS, RunParameters, plain
from arnnedvsc_ros.params import ParameterError

# types of the default topics: subscribed at once, before any publisher exists
KNOWN_TYPES = {
    wire.WHEEL_STATES: "sensor_msgs/msg/JointState",
    wire.MOTOR_VOLTAGES: "std_msgs/msg/Float64MultiArray",
    wire.REFERENCE: "nav_msgs/msg/Odometry",
    wire.REFERENCE_PATH: "nav_msgs/msg/Path",
    wire.ODOM: "nav_msgs/msg/Odometry",
    wire.GROUND_TRUTH: "nav_msgs/msg/Odometry",
    wire.CONTROLLER_STATE: "sensor_msgs/msg/JointState",
    wire.EPOCH: "std_msgs/msg/Header",
    wire.DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
    wire.CLOCK: "rosgraph_msgs/msg/Clock",
    "/parameter_events": "rcl_interfaces/msg/ParameterEvent",
    "/rosout": "rcl_interfaces/msg/Log",
}
LATCHED = {wire.REFERENCE_PATH, wire.EPOCH, wire.REFERENCE}

_REL = {ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort"}
_DUR = {DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.TRANSIENT_LOCAL:
        "transient_local"}
_HIST = {HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all"}


def message_class(msgtype: str):
    """``pkg/msg/Type`` -> the rclpy message class (ImportError if not installed)."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _offered(qos) -> dict[str, Any]:
    def dur(d) -> dict[str, int]:
        ns = d.nanoseconds
        if ns >= 2**63 - 1 or ns == 0x7FFFFFFFFFFFFFFF:
            return {"sec": 9223372036, "nsec": 854775807}
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    return {"history": _HIST.get(qos.history, "unknown"), "depth": int(qos.depth),
            "reliability": _REL.get(qos.reliability, "unknown"),
            "durability": _DUR.get(qos.durability, "unknown"),
            "deadline": dur(qos.deadline), "lifespan": dur(qos.lifespan),
            "liveliness": "automatic",
            "liveliness_lease_duration": dur(qos.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions)}


class Recorder(RunParameters, Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        validate_run_set(self)
        values = declare(self, params.REC)
        split = values["recorder.split_size"]
        if 0 < split < 1024:
            raise ParameterError("recorder.split_size", split, "0 (no split) or >= 1024 bytes")
        self.values = values
        out = values["recorder.output"] or datetime.now().strftime(
            "arnnedvsc_%Y_%m_%d-%H_%M_%S")
        self.depth = values["recorder.queue_depth"]
        comp = values["recorder.compression"]
        try:
            self.bag = BagWriter(out, compression=None if comp == "none" else comp,
                                 split_size=split or None,
                                 split_duration=values["recorder.split_duration"] or None,
                                 flush_interval=values["recorder.flush_interval"],
                                 reserve=True)
        except BagError:  # run_node turns a ParameterError into one line and exit 2
            raise ParameterError("recorder.output", out, "the bag directory exists already; "
                                 "a bag is never overwritten, choose a new one") from None
        except OSError as exc:
            raise ParameterError("recorder.output", out, f"cannot create the bag there "
                                 f"({exc.strerror or exc})") from None
        self.closed = False
        self.stopped: str | None = None  # why recording stopped before the end (disk full)
        self._busy = False  # writing to the bag: a signal waits until the write is done
        self._interrupted = False
        self.received: dict[str, int] = {}
        self._subs: dict[str, Any] = {}
        self._added: set[str] = set()
        self._pending: dict[str, str | None] = {}  # full name -> known type or None
        # the run's parameters: schema names given to this node (the run's params file) ...
        overrides = getattr(self, "_parameter_overrides", {}) or {}
        self.run_values: dict[str, Any] = {
            n: plain(p.value) for n, p in overrides.items() if n in params.BY_NAME}
        self.run_values.update({k: v for k, v in values.items() if k.startswith("recorder.")})
        self._answered: dict[str, bool] = {}
        self._param_record_written = False
        self._t0 = time.monotonic()
        self._save_parameters()
        # ... and what the nodes say they have
        self._peer_clients = {}
        self._asked: set[str] = set()
        if values["recorder.params_from_nodes"]:
            for peer in PEERS:
                self._peer_clients[peer] = self.create_client(GetParameters,
                                                         f"{peer}/get_parameters")
                self._answered[peer] = False
        steady = steady_clock()
        self._param_timer = self.create_timer(0.2, self._ask_parameters, clock=steady)

        for name in [t.strip() for t in values["recorder.topics"].split(",") if t.strip()]:
            full = self.resolve_topic_name(name)
            self._pending[full] = KNOWN_TYPES.get(name) or KNOWN_TYPES.get(full)
        for full, msgtype in list(self._pending.items()):
            if msgtype is not None:
                self._subscribe(full, msgtype)
        self.create_timer(values["recorder.flush_interval"], self._flush, clock=steady)
        self.create_timer(values["recorder.discovery_period"], self._discover, clock=steady)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        # the last messages are still on their way: end once they stopped coming
        end_with_plant(self, linger_s=1.0, activity=lambda: sum(self.received.values()))
        self.get_logger().info(f"recording to {self.bag.path} "
                               f"({'all topics' if values['recorder.all_topics'] else ''}"
                               f"{', '.join(self._pending)})")

    # --- subscriptions ----------------------------------------------------------------------
    def _qos_for(self, full: str, base: str | None) -> QoSProfile:
        reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
        infos = self.get_publishers_info_by_topic(full)
        if base in LATCHED:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        elif infos:
            if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos):
                durability = DurabilityPolicy.TRANSIENT_LOCAL
        if infos and any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                         for i in infos):
            reliability = ReliabilityPolicy.BEST_EFFORT
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                          reliability=reliability, durability=durability)

    def _base(self, full: str) -> str | None:
        for base in KNOWN_TYPES:
            if full == self.resolve_topic_name(base):
                return base
        return None

    def _subscribe(self, full: str, msgtype: str) -> None:
        if full in self._subs:
            return
        if not schema.is_known(msgtype):
            self.get_logger().warning(f"{full}: {msgtype} is not in the Jazzy typestore; "
                                      "not recorded")
            self._subs[full] = None
            return
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f"{full}: no Python package for {msgtype}; not recorded")
            self._subs[full] = None
            return
        self.received[full] = 0
        holder: dict[str, Any] = {}

        def callback(data: bytes, info) -> None:
            self._write(full, msgtype, data, info)
            sub = holder["sub"]
            for _ in range(10_000):  # drain: one wake-up takes everything queued
                try:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, True)
                except Exception:
                    return
                if got is None:
                    return
                self._write(full, msgtype, got[0], got[1])

        holder["sub"] = self.create_subscription(cls, full, callback,
                                                 self._qos_for(full, self._base(full)),
                                                 raw=True)
        self._subs[full] = holder["sub"]

    def _write(self, full: str, msgtype: str, data: bytes, info) -> None:
        if self.closed or self.stopped:
            return
        with self._guard():
            if full not in self._added:
                infos = self.get_publishers_info_by_topic(full)
                offered = [_offered(i.qos_profile) for i in infos] or None
                self.bag.add_topic(full, msgtype, offered,
                                   transient_local=self._base(full) in LATCHED and not offered)
                self._added.add(full)
            stamp = info.get("received_timestamp") if isinstance(info, dict) else None
            src = info.get("source_timestamp") if isinstance(info, dict) else None
            self.bag.write(full, stamp or time.time_ns(), data, src or None)
            self.received[full] += 1

    def _discover(self) -> None:
        if self.closed:
            return
        names = dict(self.get_topic_names_and_types())
        for full, known in list(self._pending.items()):
            if full not in self._subs and known is None and full in names:
                self._subscribe(full, names[full][0])
        if self.values["recorder.all_topics"]:
            for full, types in names.items():
                if full not in self._subs and types:
                    self._subscribe(full, types[0])

    def _flush(self) -> None:
        if not self.closed and not self.stopped:
            with self._guard():
                self.bag.flush()

    # --- disk full and signals ----------------------------------------------------------------
    @contextmanager
    def _guard(self) -> Iterator[None]:
        """Around every bag write: a full disk stops the recording (the run goes on), and a
        signal that came meanwhile takes effect only once the write is complete."""
        self._busy = True
        try:
            yield
        except OSError as exc:  # even the reserve did not help (or EFBIG, EIO, ...)
            self._stop_recording(exc.strerror or str(exc), finished=False)
        finally:
            self._busy = False
        if self.bag.disk_full and not self.stopped:
            self._stop_recording(self.bag.disk_full, finished=True)
        if self._interrupted:
            raise KeyboardInterrupt  # run_node ends the spin and closes the bag

    def _stop_recording(self, why: str, finished: bool) -> None:
        """Keep what is written: finish the bag in the reserved space (or leave it to
        reindex), say so in one line, and stay up until the run ends."""
        self.stopped = why
        total = sum(self.received.values())
        try:
            if finished:
                self._close_bag()
        except OSError:
            finished = False
        if not finished:
            self.bag.abandon()
        self.closed = True
        end = (f"the bag is complete with the {total} messages recorded so far" if finished
               else f"run `arnnedvsc bag reindex {self.bag.path}` once there is space")
        self.get_logger().error(f"recording stopped: {why.lower()} writing {self.bag.path}; "
                                f"{end}")

    def _on_signal(self, signum: int, _frame) -> None:
        """SIGINT/SIGTERM: the first one ends the spin; any later one is ignored, so the bag
        is always finished (a user pressing Ctrl-C twice, ``timeout -s INT``, ...)."""
        _ignore_signals()
        if self._busy:
            self._interrupted = True  # raised by _guard once the write is complete
            return
        raise KeyboardInterrupt

    # --- end ------------------------------------------------------------------------------------
    def close(self) -> None:
        """Finish the bag (called by run_node on SIGINT/SIGTERM/shutdown)."""
        _ignore_signals()  # nothing may interrupt the ending now
        if not self.closed:
            self.closed = True
            try:
                self._close_bag()
            except OSError as exc:  # the disk filled beyond the reserve, or failed
                self.bag.abandon()
                self.stopped = exc.strerror or str(exc)
                print(f"[recorder] could not finish {self.bag.path} ({self.stopped}); run "
                      f"`arnnedvsc bag reindex {self.bag.path}` once there is space",
                      file=sys.stderr, flush=True)
        counts = ", ".join(f"{t}: {n}" for t, n in self.received.items() if n)
        stopped = f" (recording stopped early: {self.stopped})" if self.stopped else ""
        # rclpy may be shut down already (SIGINT): plain stderr, not the ROS logger
        print(f"[recorder] closed {self.bag.path}: {counts or 'no messages'}{stopped}",
              file=sys.stderr, flush=True)

    def _close_bag(self) -> None:
        if not self._param_record_written:
            self._store_parameters(final=True)
        self.bag.close()


def _ignore_signals() -> None:
    # a Python handler that does nothing rather than SIG_IGN: a signal that arrived just
    # before is still dispatched to a Python handler, and with SIG_IGN in place CPython
    # would print "Signal 2 ignored due to race condition"
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _no_op)


def _no_op(_signum: int, _frame) -> None:
    """Heed no more signals: the bag is being finished."""


def main(args: list[str] | None = None) -> None:
    """The ``recorder`` executable: run_node, then exit without heeding further signals."""
    code = run_node(Recorder, args)
    _ignore_signals()  # rclpy's shutdown restored the handlers it had replaced
    # and the interpreter's own finalisation would restore SIGINT's default action, which
    # kills: the bag is finished and rclpy shut down, so leave without finalising
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
