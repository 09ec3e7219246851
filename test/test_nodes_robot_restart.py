"""The hardware mode's restart after a joint-state timeout, over real DDS against the fake
ros2_control robot (nodes/fake_robot.py): the issue's "no step above 8 % of the supply"
across repeated restarts. The truth is the fake robot's ground_truth/odom and the commands
it receives, a second computation."""

from __future__ import annotations

import time

import numpy as np
from ros_helpers import needs_ros, nodes_and_probe
from test_nodes_robot import (
    BAND,
    BASE,
    CMD,
    FAKE,
    HARDWARE,
    LIMITS,
    ROBOT,
    SUPPLY_STEP,
    Timed,
    limited,
    max_step,
    own,
    settle_time,
    truth_twist,
)

pytestmark = needs_ros


def drive(probe, pub, v: float, w: float, seconds: float) -> None:
    """A teleop's 10 Hz TwistStamped stream of (v, w)."""
    from geometry_msgs.msg import TwistStamped

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        m = TwistStamped()
        m.header.stamp = probe.node.get_clock().now().to_msg()
        m.twist.linear.x, m.twist.angular.z = v, w
        pub.publish(m)
        probe.spin(0.1)


def test_repeated_restarts_after_joint_state_pauses_step_within_8_percent(tmp_path):
    """The fake robot's joint states pause for 0.8 s every 3 s while the robot drives (the
    plant runs on): 0 after input_timeout (0.3 s), the robot brakes at 0 V for ~0.5 s, and
    the law restarts when the states return. Every command step, the restarts' included
    (only the steps down to the stop's 0 left out: a stop is never delayed), stays within
    8 % of the supply, and after each restart the robot is back on the command."""
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import Float64MultiArray

    with nodes_and_probe(tmp_path) as (nodes, probe):
        cmds = Timed(probe, Float64MultiArray, CMD)
        truth = Timed(probe, Odometry, "ground_truth/odom")
        lim = Timed(probe, TwistStamped, "limited_cmd_vel")
        pub = probe.node.create_publisher(TwistStamped, "cmd_vel", 10)
        nodes.start("fake_robot", params_file=ROBOT,
                    sets={**FAKE, "fake_robot.pause_period": "3.0",
                          "fake_robot.pause_duration": "0.8"})
        nodes.start("robot_controller", params_file=ROBOT,
                    sets={**BASE, **LIMITS, **HARDWARE, "reference.source": "cmd_vel",
                          "controller.input_timeout": "0.3"})
        probe.watch_diagnostics()
        probe.spin_until(lambda: pub.get_subscription_count() > 0 and len(truth.rows) > 5, 90,
                         "the robot controller and the fake robot")
        probe.spin(1.0)
        t0 = time.monotonic()
        drive(probe, pub, 0.4, 0.6, 11.5)  # three or four pauses (w outside the stick band)
        d = probe.fresh_diag("/robot_controller", ["stale_stops", "restarts"])
        run = own(cmds.since(t0))
        # the stops happened, and the law restarted from them (not only at rest)
        assert d["stale_stops"] >= 2, d
        data = np.array([list(m.data) for _, m in run])
        zero = np.all(data == 0.0, axis=1)
        starts = np.nonzero(zero[:-1] & ~zero[1:])[0]
        print("restart: first commands", [data[i + 1].round(2).tolist() for i in starts])
        worst = max_step(run, from_zero=True, to_zero=False)
        print(f"restart: worst step {worst:.2f} V over {starts.size} restarts")
        assert starts.size >= 2
        # a bound the published commands either keep or not (+1 mV for the wire's rounding)
        assert worst <= SUPPLY_STEP + 1e-3
        # back on the command after each restart: the robot coasted ~0.5 s at 0 V (braked
        # from 0.4 m/s), the law's reference blends back over 0.25 s; measured offline
        # 1.15-1.3 s from the states' return to within BAND; 2.5 s leaves room for the load
        tl, yl = limited(lim.since(t0))
        tt, yt = truth_twist(truth.since(t0))
        t_wall = time.time() - (time.monotonic() - np.array([r[0] for r in run]))
        for i in starts[:-1]:
            back = t_wall[i + 1]
            s = settle_time((tl, yl), (tt, yt), back, back + 2.2, BAND)
            print(f"restart: within the band {s:.2f} s after the states returned")
            assert s <= 2.0, s

