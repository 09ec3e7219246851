"""The runner's monitor: an rclpy node in the runner's own process that records the run.

It subscribes to ``controller/state`` (Y, Y_d, U and the law's internals of every sample,
stamped with the sample's time), ``wheel_states``, ``ground_truth/odom`` (the true pose),
``plant/epoch`` and ``/diagnostics`` (the plant's timing), and fills per-step arrays indexed
by k = (stamp - epoch) / h (:class:`RunRecorder`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.runner.run_metrics import diag_float


class RunRecorder:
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


def monitor_node(rec: RunRecorder, namespace: str | None, context):
    """The runner's rclpy node (imported here: the offline commands must not need rclpy)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from arnnedvsc_ros.nodes.base import RECORD_QOS, drain, guard_of, subscription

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
    guard = guard_of(node)  # the plant's own epoch and end, not a stranger's
    guard.on_epoch(on_epoch)
    guard.on_finished(on_finished)
    subscription(node, DiagnosticArray, wire.DIAGNOSTICS, on_diag, 50)
    return node


class Quiet:
    """How long the monitor has heard nothing new (``RunRecorder.heard`` unchanged)."""

    def __init__(self, rec: RunRecorder) -> None:
        self.rec, self.n, self.at = rec, -1, time.monotonic()

    def for_s(self) -> float:
        now = time.monotonic()
        if self.rec.heard != self.n:
            self.n, self.at = self.rec.heard, now
        return now - self.at


STALL_S = 5.0  # no new sample for this long (wall time) once running: report the stall


def stall_message(rec: RunRecorder, h: float, waited: float) -> str:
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


def progress_text(rec: RunRecorder, steps: int, h: float) -> str:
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
        lag = diag_float(rec.plant_diag, "clock_lag_s")
        behind = f"  FALLING BEHIND (sim clock {lag:.2f} s late)"
    return (f"  t = {k * h:6.2f} / {steps * h:.2f} s   e_v = {ev:+.4f} m/s   "
            f"e_w = {ew:+.4f} rad/s   late periods {late}{behind}")
