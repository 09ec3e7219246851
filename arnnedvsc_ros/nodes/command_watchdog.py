"""command_watchdog: 0 to the motors when the controller's commands stop.

A forward_command_controller holds the last command forever (it has no timeout), so a
controller that dies mid-motion leaves the robot running away. This small separate process
listens to ``hardware.command_topic``; when no command has come from anyone but itself for
``watchdog.timeout``, it publishes ``watchdog.joints`` zeros there and republishes them every
half timeout (held) until commands return. Its own zeros carry the layout label
``watchdog``, so it never takes them for the controller's. It has no other work: nothing
else in it can stall. docs/real-robot.md also asks the hardware interface for a command
timeout of its own (the watchdog cannot help if it dies too, or the link does).
"""

from __future__ import annotations

import time

from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from arnnedvsc_ros import params
from arnnedvsc_ros.nodes.base import (
    COMMAND_QOS,
    main_of,
    publisher,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.ros_params import LiveParameters, declare, seconds_ns

LABEL = "watchdog"


class CommandWatchdog(Node):
    def __init__(self) -> None:
        super().__init__("command_watchdog")
        validate_run_set(self)
        values = declare(self, params.WATCHDOG)
        self._timeout_ns = seconds_ns(values["watchdog.timeout"])
        self.live = LiveParameters(self, values, self._apply)
        self._last_ns: int | None = None
        self._zero_ns = 0
        self.tripped = False
        self.trips = 0
        self._zero = Float64MultiArray()
        n = values["watchdog.joints"]
        self._zero.layout.dim = [MultiArrayDimension(label=LABEL, size=n, stride=1)]
        self._zero.data = [0.0] * n
        topic = values["hardware.command_topic"]
        self.pub = publisher(self, Float64MultiArray, topic, COMMAND_QOS)
        subscription(self, Float64MultiArray, topic, self._on_command, COMMAND_QOS)
        self._timer = self.create_timer(values["watchdog.timeout"] / 4.0, self._check,
                                        clock=steady_clock())
        self.get_logger().info(f"watching {topic}: 0 after {self._timeout_ns * 1e-6:.0f} ms "
                               "without a command")

    def _apply(self, values: dict, changed: set[str]) -> None:
        self._timeout_ns = seconds_ns(values["watchdog.timeout"])

    def _on_command(self, msg: Float64MultiArray) -> None:
        if msg.layout.dim and msg.layout.dim[0].label == LABEL:
            return
        self._last_ns = time.monotonic_ns()
        if self.tripped:
            self.tripped = False
            self.get_logger().info("commands resumed")

    def _check(self) -> None:
        if self._last_ns is None:
            return  # nothing to guard before the first command
        now = time.monotonic_ns()
        if now - self._last_ns <= self._timeout_ns:
            return
        if not self.tripped:
            self.tripped = True
            self.trips += 1
            self.get_logger().warning(f"no command for {(now - self._last_ns) * 1e-6:.0f} ms "
                                      f"(timeout {self._timeout_ns * 1e-6:.0f} ms): 0 "
                                      "published and held")
        elif now - self._zero_ns < self._timeout_ns // 2:
            return
        self._zero_ns = now
        self.pub.publish(self._zero)


main = main_of(CommandWatchdog)

if __name__ == "__main__":
    main()
