"""A plant node with wheel encoders publishes what an encoder driver gives: angles that are
whole counts of 2 pi / N, and the rates derived from the count differences over one period."""

from __future__ import annotations

import itertools
import math

import pytest
from ros_helpers import needs_ros, nodes_and_probe

pytestmark = needs_ros


def test_plant_publishes_quantised_wheel_angles_and_their_rates(tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes.base import COMMAND_QOS

    n = 4096
    q = 2.0 * math.pi / n
    with nodes_and_probe(tmp_path) as (nodes, probe):
        nodes.start("plant_simulator", sets={
            "plant.wait_for_peers": "false", "plant.start_delay": "0.0",
            "plant.encoder_counts": str(n), "sim.duration": "60.0"})
        probe.collect(JointState, "wheel_states")
        pub = probe.node.create_publisher(Float64MultiArray, "motor_voltages", COMMAND_QOS)
        probe.spin_until(lambda: pub.get_subscription_count() > 0, 30, "the plant")
        cmd = Float64MultiArray()
        cmd.data = [20.0, 12.0]  # enough to break away: the wheels turn

        def turning() -> bool:
            pub.publish(cmd)
            return sum(abs(s.position[0]) > 50 * q for s in probe.got["wheel_states"]) > 40

        probe.spin_until(turning, 30, "turning wheels")
        states = probe.got["wheel_states"]
    moving = [s for s in states if abs(s.position[0]) > 50 * q]
    for s in moving:
        for angle in s.position:
            assert abs(angle / q - round(angle / q)) < 1e-6, angle / q
    # consecutive samples: the published rate is the count difference over one period
    h = 0.0025
    checked = 0
    for a, b in itertools.pairwise(moving):
        dt = (b.header.stamp.sec - a.header.stamp.sec) + \
            (b.header.stamp.nanosec - a.header.stamp.nanosec) * 1e-9
        if abs(dt - h) < 1e-6:
            for i in range(2):
                assert b.velocity[i] == pytest.approx((b.position[i] - a.position[i]) / h,
                                                      abs=1e-6)
            checked += 1
    assert checked > 10
