"""odometry: nav_msgs/Odometry on ``odom`` and TF odom -> base_link (REP-105) from the wheels.

Reads ``hardware.state_topic`` (JointState; ``wheel_states`` in the simulator) and integrates
the wheel angles (``hardware.feedback`` position) or rates (velocity, held over the interval
between the states' stamps) by exact arcs (core/loops/wheel_odometry.py), or with
``odometry.open_loop`` the robot controller's ``limited_cmd_vel``. Publishes at
``odometry.publish_rate``, stamped with the newest state's time, with diff_drive_controller's
frame ids, prefix and covariance diagonals; the TF on /tf (tf2_msgs/TFMessage, which needs
the tf2_msgs package: ``odometry.enable_odom_tf`` false publishes odom only).
"""

from __future__ import annotations

import time

from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from arnnedvsc_ros import params
from arnnedvsc_ros.core.loops.wheel_odometry import WheelGeometry, WheelOdometry
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    main_of,
    publisher,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.joints import WheelFeedback
from arnnedvsc_ros.nodes.robot_controller import LIMITED_CMD_VEL, STATE_IN_QOS
from arnnedvsc_ros.nodes.ros_params import declare
from arnnedvsc_ros.params import ParameterError


def frame_ids(values: dict, namespace: str) -> tuple[str, str]:
    """(odom frame, base frame) with diff_drive_controller's prefix rule."""
    odom, base = values["odometry.odom_frame_id"], values["odometry.base_frame_id"]
    if not values["odometry.tf_frame_prefix_enable"]:
        return odom, base
    prefix = values["odometry.tf_frame_prefix"] or namespace.strip("/")
    if not prefix:
        return odom, base
    prefix = prefix.rstrip("/") + "/"
    return prefix + odom, prefix + base


def odometry_message(odo: WheelOdometry, stamp, frames: tuple[str, str],
                     pose_cov: list[float], twist_cov: list[float]) -> Odometry:
    m = Odometry()
    m.header.stamp = stamp
    m.header.frame_id, m.child_frame_id = frames
    m.pose.pose.position.x, m.pose.pose.position.y = odo.x, odo.y
    q = wire.yaw_quaternion(odo.heading)
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = q[2], q[3]
    m.twist.twist.linear.x, m.twist.twist.angular.z = odo.v, odo.w
    for i in range(6):
        m.pose.covariance[7 * i] = pose_cov[i]
        m.twist.covariance[7 * i] = twist_cov[i]
    return m


def transform_of(odom: Odometry) -> TransformStamped:
    """The TF odom -> base_link that the odometry message says."""
    t = TransformStamped()
    t.header = odom.header
    t.child_frame_id = odom.child_frame_id
    p, q = odom.pose.pose.position, odom.pose.pose.orientation
    t.transform.translation.x, t.transform.translation.y = p.x, p.y
    t.transform.rotation.z, t.transform.rotation.w = q.z, q.w
    return t


class OdometryNode(Node):
    def __init__(self) -> None:
        super().__init__("odometry")
        validate_run_set(self)
        values = declare(self, params.ODOMETRY)
        self._tf_type = None
        if values["odometry.enable_odom_tf"]:
            try:
                from tf2_msgs.msg import TFMessage
            except ImportError:
                raise ParameterError("odometry.enable_odom_tf", True, "needs tf2_msgs "
                                     "(apt: ros-jazzy-tf2-msgs; not on PyPI); set it false "
                                     "to publish odom only") from None
            self._tf_type = TFMessage
        geom = WheelGeometry(values["dmr.wheel_radius"], values["dmr.wheel_separation"],
                             values["odometry.left_wheel_radius_multiplier"],
                             values["odometry.right_wheel_radius_multiplier"],
                             values["odometry.wheel_separation_multiplier"])
        self.odo = WheelOdometry(geom)
        self.feedback = WheelFeedback(values["left_wheel_names"], values["right_wheel_names"],
                                      values["hardware.feedback"])
        self._positions = values["hardware.feedback"] == "position"
        self.frames = frame_ids(values, self.get_namespace())
        self._cov = (list(values["odometry.pose_covariance_diagonal"]),
                     list(values["odometry.twist_covariance_diagonal"]))
        self._last_ns: int | None = None
        self._last_rates: tuple[float, float] | None = None
        self._stamp = None
        self.bad = 0
        self.odom_pub = publisher(self, Odometry, wire.ODOM, 10)
        self.tf_pub = publisher(self, self._tf_type, wire.TF, 100) if self._tf_type else None
        if values["odometry.open_loop"]:
            subscription(self, TwistStamped, LIMITED_CMD_VEL, self._on_command, 10)
        else:
            subscription(self, JointState, values["hardware.state_topic"], self._on_state,
                         STATE_IN_QOS)
        self.create_timer(1.0 / values["odometry.publish_rate"], self._publish,
                          clock=steady_clock())
        self.get_logger().info(f"odometry {self.frames[0]} -> {self.frames[1]} from "
                               + ("the limited command" if values["odometry.open_loop"] else
                                  f"{values['hardware.state_topic']}")
                               + f" at {values['odometry.publish_rate']:g} Hz"
                               + ("" if self.tf_pub else " (no TF)"))

    def _interval(self, stamp_ns: int) -> float | None:
        last, self._last_ns = self._last_ns, stamp_ns
        if last is None or stamp_ns <= last:
            return None
        return (stamp_ns - last) * 1e-9

    def _on_state(self, msg: JointState) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec or time.time_ns()
        if self._positions:
            ang = self.feedback.angles(msg.name, msg.position)
            if ang is None:
                self.bad += 1
                return
            dt = self._interval(ns)
            self.odo.update_angles(ang[0], ang[1], dt or 0.0)
        else:
            rates = self.feedback.rates(msg.name, msg.position, msg.velocity, ns)
            if rates is None:
                self.bad += 1
                return
            dt = self._interval(ns)
            # the newest rates held back to the last state (what the encoder's mean gives)
            if dt is not None:
                self.odo.update_rates(rates[0], rates[1], dt)
        self._stamp = msg.header.stamp

    def _on_command(self, msg: TwistStamped) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        dt = self._interval(ns)
        if self._last_rates is not None and dt is not None:
            self.odo.update_body(*self._last_rates, dt)
        self._last_rates = (msg.twist.linear.x, msg.twist.angular.z)
        self._stamp = msg.header.stamp

    def _publish(self) -> None:
        if self._stamp is None:
            return
        m = odometry_message(self.odo, self._stamp, self.frames, *self._cov)
        self.odom_pub.publish(m)
        if self.tf_pub is not None:
            self.tf_pub.publish(self._tf_type(transforms=[transform_of(m)]))


main = main_of(OdometryNode)

if __name__ == "__main__":
    main()
