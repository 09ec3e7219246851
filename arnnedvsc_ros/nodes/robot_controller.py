"""robot_controller: the law on a real robot (hardware mode, docs/real-robot.md).

Reads ``hardware.state_topic`` (sensor_msgs/JointState, joint_state_broadcaster's; wheel
rates from velocities or positions, ``hardware.feedback``), takes its reference from
``cmd_vel`` (TwistStamped, or Twist with ``cmd_vel.stamped`` false; ``reference.source``
cmd_vel) or the paper's path (``reference.source`` trajectory, from the first state on), and
publishes std_msgs/Float64MultiArray on ``hardware.command_topic`` for a
forward_command_controller (one value per ``hardware.command_joints``, volts times
``hardware.command_scale``). It runs until stopped and waits for no epoch.

Timing: the law steps on a steady timer every ``sample_time`` (set it to the hardware's
period, 1-10 ms) from the newest joint state (its rates held between states), not once per
message: a joint_state_broadcaster publishes at 50-100 Hz with jitter, and a late or lost
state is then one more held sample, not a lost step. A late tick takes the steps it missed
(``caught_up``), so the law's sample grid stays on wall time.

Watchdog: no fresh joint state for ``controller.input_timeout`` -> 0 is published and held
(every step) and the law restarts from the measured state when states return: the forward
controller would hold the last command forever. The step itself, without ROS, is
core/loops/hardware_loop.py: at rest with a zero cmd_vel (the limited rates 0 and the robot
below ``cmd_vel.stop_speed``) it also commands 0 and the law restarts at the next command, so
the pose loop tracks the pose integrated from the limited command from the robot's pose when
that command began. A restart keeps the network's weights, puts the law's histories and
model at the newest measured rates and blends its reference from them into the command (a
restart from rest with the robot moving made the first commands step).
``hardware.friction_feedforward`` adds the voltage of the friction its model lacks at the
reference (the breakaway through the stick band), and ``hardware.max_voltage_step`` slews
every published command but a stop.

Also publishes ``limited_cmd_vel`` (TwistStamped: the reference the law tracks, its stamp
the step's time) and /diagnostics once a second.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    COMMAND_QOS,
    hot,
    main_of,
    publisher,
    realtime_priority,
    status,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.joints import CommandMap, WheelFeedback
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare, require_dmr, seconds_ns

# best effort reads both a reliable and a best-effort joint_state_broadcaster
STATE_IN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                          reliability=ReliabilityPolicy.BEST_EFFORT)
LIMITED_CMD_VEL = "limited_cmd_vel"
MAX_CATCH_UP = 8  # steps one tick takes at most after a stall (then the grid moves on)
WATCHDOG_LABEL = "robot_controller"  # the layout label of its commands (the watchdog's differ)


class RobotController(Node):
    def __init__(self) -> None:
        super().__init__("robot_controller")
        validate_run_set(self)
        values = declare(self, params.ROBOT)
        require_dmr(values, "robot controller")
        self.h = values["sample_time"]
        delay = params.compute_delay_of({**values, "timing.mode": "realtime"}, ros=True)
        self.loop = factory.build_hardware_loop({**values, "timing.compute_delay": delay})
        warmup.prime(self.loop.law)
        self.ref = self.loop.ref
        self.source = values["reference.source"]
        self.feedback = WheelFeedback(values["left_wheel_names"], values["right_wheel_names"],
                                      values["hardware.feedback"])
        self.cmd_map = CommandMap(values)
        self._geom = (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
        self._wheel_max = params.plausible_wheel_rate(values)
        self._timeout_ns = seconds_ns(values["controller.input_timeout"])
        self.live = LiveParameters(self, values, self._apply_params)
        self.y: np.ndarray | None = None
        self._state_rx: int | None = None  # steady ns of the newest usable state
        self._t0: int | None = None  # steady ns of the first tick: sample k is due at t0 + k h
        self._k = 0
        self._h_ns = round(self.h * 1e9)
        self.caught_up = 0
        self.zeroed = self.bad_states = 0
        self.states = self.late_ticks = self.stale_stops = 0
        self.stale_logged = False
        self._cmd = Float64MultiArray()
        self._cmd.layout.dim = [MultiArrayDimension(label=WATCHDOG_LABEL,
                                                    size=len(self.cmd_map.joints), stride=1)]
        self.cmd_pub = publisher(self, Float64MultiArray, values["hardware.command_topic"],
                                 COMMAND_QOS)
        self.limited_pub = publisher(self, TwistStamped, LIMITED_CMD_VEL, 10)
        self.diag_pub = publisher(self, DiagnosticArray, wire.DIAGNOSTICS, 10)
        hot(subscription(self, JointState, values["hardware.state_topic"], self._on_state,
                         STATE_IN_QOS))
        if self.source == "cmd_vel":
            stamped = values["cmd_vel.stamped"]
            subscription(self, TwistStamped if stamped else Twist, wire.CMD_VEL,
                         self._on_stamped if stamped else self._on_twist, 10)
        steady = steady_clock()
        hot(self.create_timer(self.h, self._tick, clock=steady))
        self.create_timer(1.0, self._diagnostics, clock=steady)
        realtime_priority(self, values["timing.realtime_priority"])
        self.get_logger().info(
            f"{values['controller.type']} on {values['hardware.state_topic']} "
            f"({values['hardware.feedback']}) -> {values['hardware.command_topic']} "
            f"{self.cmd_map.joints}, reference {self.source}, h = {self.h * 1e3:g} ms")

    def _apply_params(self, values: dict, changed: set[str]) -> None:
        self.ref.limiter.limits = (factory.axis_limits(values, "linear.x"),
                                   factory.axis_limits(values, "angular.z"))
        self.ref.timeout_ns = int(values["cmd_vel_timeout"] * 1e9)
        self._timeout_ns = seconds_ns(values["controller.input_timeout"])
        loop = self.loop
        loop.stop_speed = values["cmd_vel.stop_speed"]
        loop.max_step = values["hardware.max_voltage_step"]
        gain = values["hardware.friction_feedforward"]
        if loop.ff is not None:
            loop.ff.gain = gain
        elif gain > 0.0:
            loop.ff = factory.friction_feedforward(values)

    # --- inputs ---------------------------------------------------------------------------------
    def _on_state(self, msg: JointState) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if stamp == 0:
            stamp = time.time_ns()
        lr = self.feedback.rates(msg.name, msg.position, msg.velocity, stamp)
        if lr is None or not (abs(lr[0]) <= self._wheel_max and abs(lr[1]) <= self._wheel_max):
            self.bad_states += 1
            return
        self.y = wire.body_rates(lr[0], lr[1], *self._geom)
        self._state_rx = time.monotonic_ns()
        self.states += 1

    def _on_stamped(self, msg: TwistStamped) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.ref.command(msg.twist.linear.x, msg.twist.angular.z, stamp,
                         self.get_clock().now().nanoseconds)

    def _on_twist(self, msg: Twist) -> None:
        self.ref.command(msg.linear.x, msg.angular.z, 0, self.get_clock().now().nanoseconds)

    # --- the step -------------------------------------------------------------------------------
    def _publish(self, u: np.ndarray) -> None:
        self._cmd.data = self.cmd_map.values(u)
        self.cmd_pub.publish(self._cmd)

    def _stop(self) -> None:
        """0 out, held; the law restarts from the measured state at the next step it takes."""
        self._publish(self.loop.stop(restart=True))

    def _tick(self) -> None:
        """The steps due on the sample grid (wall time / h since the first): one, or after a
        late tick the missed ones too, each from the newest state, each command published.
        So the law's sample grid stays on wall time under jitter."""
        now = time.monotonic_ns()
        if self._t0 is None:
            self._t0 = now
        due = (now - self._t0) // self._h_ns
        n = min(due - self._k, MAX_CATCH_UP) if due > self._k else 0
        self._k = max(self._k, due)
        if n == 0:
            return
        if n > 1:
            self.late_ticks += 1
            self.caught_up += n - 1
        if self._state_rx is None or now - self._state_rx > self._timeout_ns:
            if self._state_rx is not None and not self.stale_logged:
                self.stale_logged = True
                self.stale_stops += 1
                self.get_logger().warning(f"no joint state for {self._timeout_ns * 1e-6:.0f} "
                                          "ms: 0 commanded and held")
            self.zeroed += 1
            self._stop()
            return
        self.stale_logged = False
        for i in range(n):
            u = self.loop.step(self._k - n + 1 + i, self.y, self.get_clock().now().nanoseconds)
            if self.source == "cmd_vel":
                self._publish_limited(self.loop.yd0)
            if self.loop.error:
                self.get_logger().error(f"control law failed ({self.loop.error}): 0, the law "
                                        "from rest", throttle_duration_sec=1.0)
            # every step's command (the caught-up ones too), a stop's 0 included: the forward
            # controller takes the newest, and a reader sees the command change step by step
            self._publish(self.loop.u)
            if u is None:
                return

    def _publish_limited(self, row: np.ndarray) -> None:
        m = TwistStamped()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = "base_link"
        m.twist.linear.x, m.twist.angular.z = float(row[0]), float(row[1])
        self.limited_pub.publish(m)

    def _diagnostics(self) -> None:
        u = self.loop.u  # the last command published
        ul, ur = wire.wire_order((float(u[0]), float(u[1])))
        loop = self.loop
        vals = {"steps": loop.steps, "states": self.states, "bad_states": self.bad_states,
                "zeroed": self.zeroed, "stale_stops": self.stale_stops, "idle": loop.idle,
                "restarts": loop.restarts,
                "late_ticks": self.late_ticks, "caught_up": self.caught_up, "errors": loop.errors,
                "cmd_vel_accepted": self.ref.accepted,
                "cmd_vel_ignored_stale": self.ref.ignored_stale,
                "cmd_vel_ignored_bad": self.ref.ignored_bad, "cmd_vel_timeouts": self.ref.timeouts,
                "u_l": ul, "u_r": ur}
        level = DiagnosticStatus.WARN if self.stale_logged or loop.errors else DiagnosticStatus.OK
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [status(self, "running", vals, level)]
        self.diag_pub.publish(arr)


main = main_of(RobotController)

if __name__ == "__main__":
    main()
