"""trajectory: publishes the reference samples Y_d(k h) ahead of time, and the path once.

Each ``reference`` message (nav_msgs/Odometry) is one sample on the plant's grid: stamp =
epoch + k h, pose = the desired pose, twist = [v_d, w_d] = ``reference.output(k h)`` as
float64 (the same expression ``core/simulation/simulate.py`` evaluates). Samples go out
``wire.REFERENCE_LEAD`` samples ahead of the plant; the topic is transient-local, so a
controller that joins late still gets the window ahead.

* realtime: the time base is the plant's epoch (``plant/epoch``) and its sample clock
  (``plant/sample_clock``, the stamp of its newest sample every ``wire.REFERENCE_BURST``
  samples): samples go out up to lead + burst ahead of that, not of wall time, so a plant
  whose ticks lag wall time (a loaded machine) never finds the reference run away from it.
* lockstep: driven by /clock (every ``wire.REFERENCE_BURST`` samples); at clock k h the
  samples up to k + lead are published.
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    LATCHED_QOS,
    end_with_plant,
    guard_of,
    hot,
    main_of,
    publisher,
    realtime_priority,
    reference_qos,
    refuse_if_shared,
    status,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.cdr import OdometryBytes
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare

MAX_BURST = 400  # samples per callback when catching up (bounds one callback's run time)


def _stamp(ns: int):
    from builtin_interfaces.msg import Time

    sec, nsec = wire.split_ns(ns)
    return Time(sec=sec, nanosec=nsec)


class Trajectory(Node):
    def __init__(self) -> None:
        super().__init__("trajectory")
        validate_run_set(self)
        values = declare(self, params.TRAJ)
        # shape and time base are read-only; the rates/radius change the path only for new
        # samples, so a live change is applied by rebuilding the reference
        self.live = LiveParameters(self, values, self._apply_params)
        self.h = values["sample_time"]
        self.lockstep = values["timing.mode"] == "lockstep"
        self.reference = factory.build_reference(values)
        warmup.prime(self.reference, self.get_logger().info, "trajectory")
        self.shape = values["reference.shape"]
        self.next_k = 0  # next sample index to publish
        self.epoch_ns: int | None = 0 if self.lockstep else None
        self.published = 0
        self._odom = OdometryBytes(wire.ODOM_FRAME, wire.BASE_FRAME)
        self.ref_pub = publisher(self, Odometry, wire.REFERENCE,
                                             reference_qos(wire.REFERENCE_DEPTH))
        self.path_pub = publisher(self, Path, wire.REFERENCE_PATH, LATCHED_QOS)
        self.diag_pub = publisher(self, DiagnosticArray, wire.DIAGNOSTICS, 10)
        steady = steady_clock()
        if self.lockstep:
            hot(subscription(self, Clock, wire.CLOCK, self._on_clock, 10))
            self._publish_up_to(wire.REFERENCE_LEAD)
        else:
            guard_of(self).on_epoch(self._on_epoch)  # the plant's epochs only (plant_guard)
            # one message per BURST samples: one wake-up per burst, not per sample
            hot(subscription(self, Clock, wire.SAMPLE_CLOCK, self._on_sample_clock, 10))
        self.create_timer(1.0, self._diagnostics, clock=steady)
        end_with_plant(self)
        self._publish_path(values)
        realtime_priority(self, values["timing.realtime_priority"], values["timing.mode"])
        self.get_logger().info(f"{self.shape} reference, {values['timing.mode']}, "
                               f"{wire.REFERENCE_LEAD} samples ahead")

    def _apply_params(self, values: dict, changed: set[str]) -> None:
        self.reference = factory.build_reference(values)
        self._publish_path(values)

    def _publish_path(self, values: dict) -> None:
        ramp = values["reference.ramp_time"]
        if self.shape in ("circle", "figure_eight"):
            duration = ramp + 2.0 * math.pi / values["reference.omega"]
        else:
            duration = ramp + 10.0
        path = Path()
        path.header.frame_id = wire.ODOM_FRAME
        path.header.stamp = _stamp(self.epoch_ns or 0)
        for x, y, th in self.reference.path(duration, 400):
            ps = PoseStamped()
            ps.header.frame_id = wire.ODOM_FRAME
            ps.pose.position.x, ps.pose.position.y = float(x), float(y)
            q = wire.yaw_quaternion(float(th))
            ps.pose.orientation.z, ps.pose.orientation.w = q[2], q[3]
            path.poses.append(ps)
        self.path_pub.publish(path)

    def _on_epoch(self, msg: Header) -> None:
        refuse_if_shared(self, self.ref_pub)  # before the first sample: a second trajectory?
        epoch = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        if epoch != self.epoch_ns:
            # a new run of the plant: restart the time base from sample 0 (a plant that is
            # further on says so with its sample clock; the samples before are skipped then)
            self.epoch_ns = epoch
            self.next_k = 0
            self._publish_up_to(wire.REFERENCE_LEAD + wire.REFERENCE_BURST)

    def _on_sample_clock(self, msg: Clock) -> None:
        if self.epoch_ns is None:
            return
        t_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        k = round((t_ns - self.epoch_ns) / (self.h * 1e9))
        if k < 0:
            return  # a sample of another run (the epoch comes first)
        self.next_k = max(self.next_k, k)  # never publish into the past
        self._publish_up_to(k + wire.REFERENCE_LEAD + wire.REFERENCE_BURST)

    def _on_clock(self, msg: Clock) -> None:
        # the plant publishes /clock every REFERENCE_BURST samples: top up to LEAD ahead, so
        # at least LEAD - BURST samples lie ahead of any state until the next /clock
        t_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        k = round(t_ns / (self.h * 1e9))
        if self.next_k - k < wire.REFERENCE_LEAD:
            self._publish_up_to(k + wire.REFERENCE_LEAD)

    def _publish_up_to(self, last: int) -> None:
        last = min(last, self.next_k + MAX_BURST - 1)
        if last < self.next_k:
            return
        publish = self.ref_pub.publish
        for msg in self.samples(self.next_k, last + 1 - self.next_k):
            publish(msg)
        self.published += last + 1 - self.next_k
        self.next_k = last + 1

    def samples(self, k0: int, n: int) -> list[bytes]:
        """Samples k0..k0+n-1 as serialized Odometry (nodes/cdr.py: building the message
        object was half this node's CPU), evaluated in one call of the compiled path (one
        call per sample and per output was a third of what remained)."""
        rows = self.reference.window(k0, n, self.h)  # t = k h: core/simulation's table
        epoch, pack, h = self.epoch_ns or 0, self._odom.pack, self.h
        out = []
        for j, (v, w, x, y, th) in enumerate(rows.tolist()):
            _, _, qz, qw = wire.yaw_quaternion(th)
            out.append(pack(wire.sample_stamp_ns(epoch, k0 + j, h), x, y, qz, qw, v, w))
        return out

    def _diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status(self, "waiting for the plant's epoch" if self.epoch_ns is None
                             else "publishing",
                             {"samples_published": self.published, "next_sample": self.next_k,
                              "lead_samples": wire.REFERENCE_LEAD, **guard_of(self).counts()})]
        self.diag_pub.publish(arr)


main = main_of(Trajectory)

if __name__ == "__main__":
    main()
