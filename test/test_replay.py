"""replay republishes a bag with its timing (over DDS); resim reproduces a recorded run."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from ros_helpers import process_env

from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.cli import main

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "dmr_circle.yaml"

SUBSCRIBER = textwrap.dedent('''
    """Count messages on /replay_test (and /clock) and their receive times until EXPECTED."""
    import json, sys, time
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header

    expected = int(sys.argv[1])
    rclpy.init()
    node = Node("replay_listener")
    got, clocks = [], []
    node.create_subscription(Header, "/replay_test",
                             lambda m: got.append((time.monotonic(), m.frame_id)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        m.clock.sec * 10**9 + m.clock.nanosec), 1000)
    print("ready", flush=True)
    deadline = time.monotonic() + 60
    while len(got) < expected and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"times": [t for t, _ in got], "ids": [i for _, i in got],
                      "clocks": clocks}), flush=True)
''')


def test_replay_republishes_with_the_recorded_spacing(tmp_path: Path, procs) -> None:
    pytest.importorskip("rclpy")
    n, spacing_ns, rate = 40, 20_000_000, 2.0
    bag = tmp_path / "spaced"
    T = schema.typestore().types
    with BagWriter(bag) as w:
        w.add_topic("/replay_test", "std_msgs/msg/Header")
        for k in range(n):
            ns = 5 * 10**9 + k * spacing_ns
            w.write_msg("/replay_test", ns, T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id=str(k)))
    env = process_env(tmp_path)
    script = tmp_path / "listener.py"
    script.write_text(SUBSCRIBER)
    sub = subprocess.Popen([sys.executable, str(script), str(n)], env=env, text=True,
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                           start_new_session=True)
    procs.append(sub)
    assert sub.stdout.readline().strip() == "ready"
    play = subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", "replay", str(bag),
                             "--rate", str(rate), "--clock", "--wait-for-subscribers", "1",
                             "--quiet"], env=env, text=True, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, start_new_session=True)
    procs.append(play)
    out, _ = play.communicate(timeout=90)
    assert play.returncode == 0, out
    assert f"published {n} messages" in out
    got = json.loads(sub.communicate(timeout=90)[0].strip().splitlines()[-1])
    assert got["ids"] == [str(k) for k in range(n)]  # all of them, in order
    gaps = np.diff(got["times"])
    want = spacing_ns / 1e9 / rate
    assert np.median(gaps) == pytest.approx(want, abs=0.002)
    assert got["times"][-1] - got["times"][0] == pytest.approx((n - 1) * want, rel=0.15)
    clocks = got["clocks"]
    assert clocks and clocks == sorted(clocks)
    assert 5 * 10**9 <= clocks[0] and clocks[-1] <= 5 * 10**9 + (n - 1) * spacing_ns


def test_replay_unknown_topic_is_a_clear_error(tmp_path: Path, capsys) -> None:
    pytest.importorskip("rclpy")
    bag = tmp_path / "b"
    with BagWriter(bag) as w:
        w.add_topic("/x", "std_msgs/msg/Header")
    assert main(["replay", str(bag), "--topics", "/nope", "--quiet"]) == 1
    assert "no topic /nope" in capsys.readouterr().err


def test_resim_without_changes_reproduces_the_recorded_offline_run(tmp_path: Path,
                                                                   capsys) -> None:
    bag = tmp_path / "rec"
    assert main(["sim", "--config", str(CONFIG), "--duration", "1.5", "--out",
                 str(tmp_path / "sim"), "--no-plots", "--quiet", "--set", "dvsc.c1=0.9",
                 "--bag", str(bag)]) == 0
    assert main(["resim", str(bag), "--out", str(tmp_path / "same"), "--quiet"]) == 0
    same = json.loads((tmp_path / "same" / "metrics.json").read_text())
    skip = {"wall_s", "controller"}
    for key, value in same["resim"].items():
        if key in skip or not isinstance(value, float):
            continue
        rec = same["recorded"][key]
        assert math.isclose(value, rec, rel_tol=1e-9, abs_tol=1e-12), (key, value, rec)
    assert same["resim"]["steps"] == same["recorded"]["steps"] == 600
    assert (tmp_path / "same" / "outputs.png").exists()
    # a what-if: another switching gain changes the run, and the table says so
    assert main(["resim", str(bag), "--set", "dvsc.c1=0.5", "--out", str(tmp_path / "what"),
                 "--quiet", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "dvsc.c1=0.5" in text
    what = json.loads((tmp_path / "what" / "metrics.json").read_text())
    assert what["resim"]["chattering"] != pytest.approx(what["recorded"]["chattering"])
    assert "c1: 0.5" in (tmp_path / "what" / "parameters.yaml").read_text()


def test_resim_of_a_bag_without_parameters_asks_for_a_preset(tmp_path: Path, capsys) -> None:
    bag = tmp_path / "plain"
    T = schema.typestore().types
    with BagWriter(bag) as w:
        w.add_topic("/wheel_states", "sensor_msgs/msg/JointState")
        w.add_topic("/reference", "nav_msgs/msg/Odometry")
        w.add_topic("/motor_voltages", "std_msgs/msg/Float64MultiArray")
        for k in range(10):
            ns = k * 2_500_000
            stamp = T["builtin_interfaces/msg/Time"](sec=0, nanosec=ns)
            w.write_msg("/wheel_states", ns, T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""), name=["l", "r"],
                position=np.zeros(2), velocity=np.ones(2), effort=np.zeros(0)))
            w.write_msg("/reference", ns, T["nav_msgs/msg/Odometry"](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id=""),
                child_frame_id="", pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0,
                                                                       w=1.0)),
                    covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.0, z=0.0),
                        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                    covariance=np.zeros(36))))
            w.write_msg("/motor_voltages", ns, T["std_msgs/msg/Float64MultiArray"](
                layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
                data=np.zeros(2)))
    assert main(["resim", str(bag), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "--config" in capsys.readouterr().err
    assert main(["resim", str(bag), "--config", str(CONFIG), "--out", str(tmp_path / "o"),
                 "--quiet", "--no-plots"]) == 0
