"""fake_robot: the plant simulator behind a ros2_control-like interface, for the tests and
for trying the hardware mode without a robot (docs/real-robot.md).

As ros2_control does: ``hardware.state_topic`` (/joint_states: wheel angles, rates and
torques under ``left_wheel_names``/``right_wheel_names``, REP-103) at
``fake_robot.state_rate`` (with ``plant.encoder_counts``, the rates are the count
difference over the interval between two states, as a hardware interface reading the
encoders at that rate gives them) with each period jittered by +-``fake_robot.jitter`` and a state
lost with probability ``fake_robot.loss``; commands (Float64MultiArray on
``hardware.command_topic``, one value per ``hardware.command_joints``, divided by
``hardware.command_scale``) are applied at once and held without any timeout, as a
forward_command_controller holds them. With ``fake_robot.pause_period`` the states stop for
``fake_robot.pause_duration`` every period after the first non-zero command (the plant runs
on): the controller's input timeout and restart under test. The true pose goes to
``ground_truth/odom``.

The plant steps on wall time: every tick it takes the steps of ``sample_time`` that are due
(so a late tick is caught up, not lost). Runs until stopped.
"""

from __future__ import annotations

import random
import time

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arnnedvsc_ros import factory, params, warmup
from arnnedvsc_ros.nodes import wire
from arnnedvsc_ros.nodes.base import (
    COMMAND_QOS,
    RECORD_QOS,
    hot,
    main_of,
    publisher,
    steady_clock,
    subscription,
    validate_run_set,
)
from arnnedvsc_ros.nodes.joints import CommandMap
from arnnedvsc_ros.nodes.ros_params import declare, require_dmr
from arnnedvsc_ros.nodes.truth import truth_odometry

TRUTH_EVERY_S = 0.02  # ground_truth/odom at 50 Hz
MAX_CATCH_UP = 200  # plant steps per tick at most (a stall longer than 0.5 s is not replayed)


class FakeRobot(Node):
    def __init__(self) -> None:
        super().__init__("fake_robot")
        validate_run_set(self)
        values = declare(self, params.FAKE)
        require_dmr(values, "fake robot")
        self.h = values["sample_time"]
        self.plant = factory.build_plant(values)
        warmup.prime(self.plant)
        self.y = self.plant.reset()
        self.u = np.zeros(2)  # core order, held forever
        self.cmd_map = CommandMap(values)
        self._geom = (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
        self._supply = values["plant.supply_voltage"]
        self._period = 1.0 / values["fake_robot.state_rate"]
        self._jitter, self._loss = values["fake_robot.jitter"], values["fake_robot.loss"]
        self._rng = random.Random(values["seed"] + 1)
        self._pause_ns = (int(values["fake_robot.pause_period"] * 1e9),
                          int(values["fake_robot.pause_duration"] * 1e9))
        self._moving_since: int | None = None  # steady ns of the first non-zero command
        self.paused_states = 0
        self.k = 0
        self._encoders = values["plant.encoder_counts"] > 0
        self._last_pos: tuple[float, list[float]] | None = None
        self.commands = self.dropped = self.published = self.lost = 0
        self._start = time.monotonic_ns()
        self._next_pub = self._start
        self._next_truth = self._start
        self._msg = JointState()
        self._msg.name = [values["left_wheel_names"][0], values["right_wheel_names"][0]]
        self.state_pub = publisher(self, JointState, values["hardware.state_topic"], RECORD_QOS)
        self.truth_pub = publisher(self, Odometry, wire.GROUND_TRUTH, RECORD_QOS)
        hot(subscription(self, Float64MultiArray, values["hardware.command_topic"],
                         self._on_command, COMMAND_QOS))
        hot(self.create_timer(self.h, self._tick, clock=steady_clock()))
        self.get_logger().info(f"fake robot: states at {1 / self._period:g} Hz "
                               f"(+-{100 * self._jitter:g} %), commands on "
                               f"{values['hardware.command_topic']} held without timeout")

    def _on_command(self, msg: Float64MultiArray) -> None:
        u = self.cmd_map.volts(msg.data)
        if u is None:
            self.dropped += 1
            return
        self.u = np.clip(np.array(u), -self._supply, self._supply)
        self.commands += 1
        if self._moving_since is None and np.any(self.u != 0.0):
            self._moving_since = time.monotonic_ns()

    def _paused(self, now: int) -> bool:
        """Inside one of fake_robot.pause_period's pauses (none before the first one)."""
        period, duration = self._pause_ns
        if period == 0 or self._moving_since is None or now - self._moving_since < period:
            return False
        return (now - self._moving_since) % period < duration

    def _tick(self) -> None:
        now = time.monotonic_ns()
        due = int((now - self._start) / (self.h * 1e9))
        for _ in range(min(due - self.k, MAX_CATCH_UP)):
            self.y = self.plant.step(self.u)
            self.k += 1
            history = getattr(self.plant, "true_y", None)
            if history is not None and len(history) > 1:
                del history[:-1]
        self.k = max(self.k, due)
        if now >= self._next_pub:
            # on its own schedule (a tick's lateness does not add up), back on time after a stall
            self._next_pub = max(self._next_pub, now - int(self._period * 1e9)) + int(
                self._period * 1e9 * (1.0 + self._rng.uniform(-self._jitter, self._jitter)))
            if self._paused(now):
                self.paused_states += 1
                self._publish_state(publish=False)  # the interface reads its encoders on
            elif self._loss and self._rng.random() < self._loss:
                self.lost += 1
            else:
                self._publish_state()
        if now >= self._next_truth:
            self._next_truth = now + int(TRUTH_EVERY_S * 1e9)
            self._publish_truth()

    def _publish_state(self, publish: bool = True) -> None:
        p, msg = self.plant, self._msg
        msg.header.stamp = self.get_clock().now().to_msg()
        pos = wire.wire_order([float(a) for a in p.wheel_angles])
        # the rates a hardware interface gives: the (encoder) angles' change over the interval
        # between two states (with exact angles, the rates of the newest sample)
        t = self.k * self.h
        if self._encoders and self._last_pos is not None and t > self._last_pos[0]:
            dt = t - self._last_pos[0]
            msg.velocity = [(pos[i] - self._last_pos[1][i]) / dt for i in range(2)]
        else:
            msg.velocity = list(wire.wheel_rates(self.y, *self._geom))
        self._last_pos = (t, pos)
        msg.position = pos
        msg.effort = wire.wire_order([p.torque_l, p.torque_r])
        if not publish:
            return
        self.state_pub.publish(msg)
        self.published += 1

    def _publish_truth(self) -> None:
        self.truth_pub.publish(truth_odometry(self.plant, self.get_clock().now().to_msg()))

main = main_of(FakeRobot)

if __name__ == "__main__":
    main()
