"""Faults on real node processes: command timeout, malformed/non-finite/stale messages,
a killed and restarted controller."""

from __future__ import annotations

import math
import time

from ros_helpers import Nodes, Probe, needs_ros, ros_domain

pytestmark = needs_ros


def _cmd(data, label=None):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    m = Float64MultiArray()
    if label:
        m.layout.dim = [MultiArrayDimension(label=label, size=2, stride=2)]
    m.data = [float(x) for x in data]
    return m


def test_plant_timeout_clipping_and_bad_commands(tmp_path):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes.base import COMMAND_QOS

    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            plant = nodes.start("plant_simulator", sets={
                "plant.wait_for_peers": "false", "plant.start_delay": "0.0",
                "plant.command_timeout": "0.05", "sim.duration": "60.0"})
            probe = Probe()
            probe.watch_diagnostics()
            probe.collect(JointState, "wheel_states")
            pub = probe.node.create_publisher(Float64MultiArray, "motor_voltages", COMMAND_QOS)
            probe.spin_until(lambda: pub.get_subscription_count() > 0, 30, "the plant")
            name = "/plant_simulator"
            # commands beyond the supply are clipped; keep them coming until the plant's
            # 1 Hz diagnostics show it
            end = time.monotonic() + 5.0
            while time.monotonic() < end and probe.diag_value(name, "u_l") != 24.0:
                pub.publish(_cmd([100.0, 100.0]))
                probe.spin(0.01)
            assert probe.diag_value(name, "u_l") == 24.0, probe.diag.get(name)
            # the link is up both ways now (a sample sent before the reader matched the
            # writer could be lost in discovery): the bad ones, each dropped and counted
            for bad in ([math.nan, 1.0], [math.inf, 0.0], [1.0, 2.0, 3.0], [1.0]):
                pub.publish(_cmd(bad))
            probe.spin_until(lambda: probe.diag_value(name, "dropped_commands") == 4, 5,
                             "4 dropped commands")
            assert probe.diag_value(name, "clipped_commands") > 0
            # silence: after the timeout the driver applies 0 V and says so
            probe.spin_until(lambda: probe.diag_value(name, "timed_out") == 1
                             and probe.diag_value(name, "u_l") == 0.0, 5, "0 V after timeout")
            assert "applying 0 V" in plant.output()
            states = probe.got["wheel_states"]
            assert states and all(math.isfinite(x) for s in states[-50:] for x in s.velocity)
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()


def test_controller_drops_bad_messages_and_zeroes_without_reference(tmp_path):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes import wire
    from arnnedvsc_ros.nodes.base import COMMAND_QOS, reference_qos

    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            nodes.start("controller", sets={"controller.input_timeout": "0.05"})
            probe = Probe()
            probe.watch_diagnostics()
            probe.collect(Float64MultiArray, "motor_voltages", COMMAND_QOS)
            spub = probe.node.create_publisher(JointState, "wheel_states", COMMAND_QOS)
            rpub = probe.node.create_publisher(Odometry, "reference",
                                               reference_qos(wire.REFERENCE_DEPTH))
            probe.spin_until(lambda: spub.get_subscription_count() > 0
                             and rpub.get_subscription_count() > 0, 30, "the controller")
            now = probe.node.get_clock().now().nanoseconds

            def state(k, vel, names=wire.JOINTS):
                m = JointState()
                m.header.stamp.sec, m.header.stamp.nanosec = wire.split_ns(now + k * 2_500_000)
                m.name = list(names)
                m.velocity = [float(v) for v in vel]
                return m

            # valid states first, until the controller answers (the link is up both ways)
            k = 0
            end = time.monotonic() + 10.0
            while not probe.got["motor_voltages"] and time.monotonic() < end:
                spub.publish(state(k, [0.1, 0.1]))
                k += 1
                probe.spin(0.0025)
            assert probe.got["motor_voltages"], "the controller never answered"
            bad_ref = Odometry()
            bad_ref.header.stamp.sec, bad_ref.header.stamp.nanosec = wire.split_ns(now)
            bad_ref.twist.twist.linear.x = math.nan
            rpub.publish(bad_ref)
            for vel in ([math.nan, 0.0], [0.0, math.inf], [1.0]):
                spub.publish(state(k, vel))
                k += 1
            spub.publish(state(k, [1.0, 1.0, 1.0], names=("a", "b", "c")))
            # valid states but no reference: hold, then 0 V (never an exception)
            for _ in range(60):
                k += 1
                spub.publish(state(k, [0.1, 0.1]))
                probe.spin(0.0025)
            name = "/controller"
            probe.spin_until(lambda: probe.diag_value(name, "dropped_states") == 4
                             and probe.diag_value(name, "dropped_references") == 1, 5,
                             "counted drops")
            cmds = probe.got["motor_voltages"]
            assert cmds, "the controller answered nothing"
            assert all(len(c.data) == 2 and all(math.isfinite(x) for x in c.data) for c in cmds)
            assert list(cmds[-1].data) == [0.0, 0.0]
            assert probe.diag_value(name, "zeroed") > 0
            assert probe.diag_value(name, "errors") == 0
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()


def test_killed_controller_leads_to_0V_and_a_restarted_one_takes_over(tmp_path):
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            rt = {"timing.mode": "realtime", "sim.duration": "60.0"}
            nodes.start("trajectory", sets=rt)
            nodes.start("controller", sets=rt)
            nodes.start("plant_simulator", sets=rt)
            probe = Probe()
            probe.watch_diagnostics()
            p = "/plant_simulator"
            probe.spin_until(lambda: probe.diag_value(p, "commands") > 200, 40, "commands")
            assert probe.diag_value(p, "timed_out") == 0
            nodes.kill("controller")
            probe.spin_until(lambda: probe.diag_value(p, "timed_out") == 1
                             and probe.diag_value(p, "u_l") == 0.0
                             and probe.diag_value(p, "u_r") == 0.0, 5, "0 V after the kill")
            before = probe.diag_value(p, "commands")
            nodes.start("controller", sets=rt)
            probe.spin_until(lambda: probe.diag_value(p, "timed_out") == 0
                             and probe.diag_value(p, "commands") > before + 200, 40,
                             "the restarted controller")
            assert "resumed" in nodes.procs["plant_simulator"].output()
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()
