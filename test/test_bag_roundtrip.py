"""Round trip through BagWriter, read back by two independent readers (rosbags and mcap)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.arrays import read_arrays
from arnnedvsc_ros.bag.reader import bag_info, open_bag
from arnnedvsc_ros.bag.writer import BagWriter

TS = schema.typestore()
T = TS.types
TYPES = {
    "/wheel_states": "sensor_msgs/msg/JointState",
    "/motor_voltages": "std_msgs/msg/Float64MultiArray",
    "/odom": "nav_msgs/msg/Odometry",
    "/reference_path": "nav_msgs/msg/Path",
    "/clock": "rosgraph_msgs/msg/Clock",
}
T0 = 1_700_000_000_000_000_000
N = 300


def stamp(ns: int) -> object:
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def header(ns: int, frame: str = "odom") -> object:
    return T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id=frame)


def pose(x: float, y: float) -> object:
    g = "geometry_msgs/msg/"
    return T[g + "Pose"](position=T[g + "Point"](x=x, y=y, z=0.0),
                         orientation=T[g + "Quaternion"](x=0.0, y=0.0, z=np.sin(x / 2),
                                                         w=np.cos(x / 2)))


def joint_state(i: int, ns: int) -> object:
    return T["sensor_msgs/msg/JointState"](
        header=header(ns, "base_link"), name=["left_wheel", "right_wheel"],
        position=np.array([0.01 * i, -0.02 * i]), velocity=np.array([1.0 + i, 2.0 - i]),
        effort=np.array([0.5 * i, 0.25]))


def voltages(i: int) -> object:
    s = "std_msgs/msg/"
    dim = T[s + "MultiArrayDimension"](label="wheel", size=2, stride=2)
    return T[s + "Float64MultiArray"](layout=T[s + "MultiArrayLayout"](dim=[dim], data_offset=0),
                                      data=np.array([12.0 * np.sin(i), -3.5 + i]))


def odometry(i: int, ns: int) -> object:
    g = "geometry_msgs/msg/"
    cov = np.arange(36, dtype=np.float64) * i
    twist = T[g + "Twist"](linear=T[g + "Vector3"](x=0.1 * i, y=0.0, z=0.0),
                           angular=T[g + "Vector3"](x=0.0, y=0.0, z=-0.2 * i))
    return T["nav_msgs/msg/Odometry"](
        header=header(ns), child_frame_id="base_link",
        pose=T[g + "PoseWithCovariance"](pose=pose(0.3 * i, 1.5), covariance=cov),
        twist=T[g + "TwistWithCovariance"](twist=twist, covariance=cov[::-1].copy()))


def path_msg(ns: int) -> object:
    g = "geometry_msgs/msg/"
    poses = [T[g + "PoseStamped"](header=header(ns), pose=pose(np.cos(k), np.sin(k)))
             for k in range(25)]
    return T["nav_msgs/msg/Path"](header=header(ns), poses=poses)


def write_bag(path: Path, **options: object) -> dict[str, list[tuple[int, object]]]:
    """Write N steps of the running system's topics; returns what was written per topic."""
    written: dict[str, list[tuple[int, object]]] = {t: [] for t in TYPES}
    with BagWriter(path, custom_data={"package_version": "0.1.0"}, **options) as bag:
        for topic, msgtype in TYPES.items():
            bag.add_topic(topic.lstrip("/"), msgtype, transient_local=topic == "/reference_path")
        bag.set_metadata("parameters", {"yaml": "controller:\n  ros__parameters:\n    h: 0.0025\n"})
        p = path_msg(T0)
        bag.write_msg("reference_path", T0, p)
        written["/reference_path"].append((T0, p))
        for i in range(N):
            ns = T0 + i * 2_500_000
            for topic, msg in (("/clock", T["rosgraph_msgs/msg/Clock"](clock=stamp(ns))),
                               ("/wheel_states", joint_state(i, ns)),
                               ("/motor_voltages", voltages(i)), ("/odom", odometry(i, ns))):
                if topic == "/motor_voltages":  # raw CDR path, as from a raw subscription
                    bag.write(topic, ns + 1, TS.serialize_cdr(msg, TYPES[topic]))
                    written[topic].append((ns + 1, msg))
                else:
                    bag.write_msg(topic, ns, msg)
                    written[topic].append((ns, msg))
    return written


def same(a: object, b: object) -> bool:
    """Deep comparison of a rosbags message with a rosbags or mcap_ros2 decoded message."""
    if isinstance(a, (str, int, float, np.integer, np.floating)):
        return a == b if not isinstance(a, float) else float(a) == float(b)
    if isinstance(a, np.ndarray) or isinstance(a, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    fields = [f for f in a.__dataclass_fields__ if f != "__msgtype__"]
    return all(same(getattr(a, f), getattr(b, f)) for f in fields)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    path = tmp_path_factory.mktemp("rt") / "run"
    return path, write_bag(path)


def test_metadata_yaml_is_rosbag2_jazzy(bag: tuple[Path, dict]) -> None:
    path, written = bag
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    stamps = [ns for msgs in written.values() for ns, _ in msgs]
    assert info["message_count"] == len(stamps) == 1 + 4 * N
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(stamps)
    assert info["duration"]["nanoseconds"] == max(stamps) - min(stamps)
    assert info["files"][0]["message_count"] == len(stamps)
    assert info["custom_data"] == {"package_version": "0.1.0"}
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    by_name = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(by_name) == set(TYPES)
    for name, entry in by_name.items():
        meta = entry["topic_metadata"]
        assert entry["message_count"] == len(written[name])
        assert meta["type"] == TYPES[name] and meta["serialization_format"] == "cdr"
        qos = meta["offered_qos_profiles"]
        assert isinstance(qos, list) and qos[0]["reliability"] == "reliable"
        assert qos[0]["durability"] == ("transient_local" if name == "/reference_path"
                                        else "volatile")
        assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
        assert meta["type_description_hash"] == TS.hash_rihs01(TYPES[name])
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert len(meta["type_description_hash"]) == 7 + 64


def test_type_hash_matches_rosidl(bag: tuple[Path, dict]) -> None:
    """The hash rosidl generated for the installed Jazzy messages (an independent source)."""
    share = Path(sys.prefix) / "share"
    checked = 0
    for msgtype in TYPES.values():
        pkg, _, name = msgtype.split("/")
        description = share / pkg / "msg" / f"{name}.json"
        if description.is_file():
            hashes = json.loads(description.read_text())["type_hashes"]
            assert schema.type_hash(msgtype) == hashes[0]["hash_string"]
            checked += 1
    if not checked:
        pytest.skip("no rosidl type description JSON installed")


def test_rosbags_reader_sees_everything(bag: tuple[Path, dict]) -> None:
    path, written = bag
    got: dict[str, list[tuple[int, object]]] = {t: [] for t in TYPES}
    with AnyReader([path]) as reader:  # no default typestore: types come from the bag
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        for conn, ns, raw in reader.messages():
            got[conn.topic].append((ns, reader.deserialize(raw, conn.msgtype)))
    for topic in TYPES:
        assert [ns for ns, _ in got[topic]] == [ns for ns, _ in written[topic]]
        assert all(same(w, g) for (_, w), (_, g) in zip(written[topic], got[topic], strict=True))


def test_mcap_reader_decodes_everything(bag: tuple[Path, dict]) -> None:
    path, written = bag
    got: dict[str, list[tuple[int, object]]] = {t: [] for t in TYPES}
    with (path / "run_0.mcap").open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["depth"] >= 1
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        for _, channel, message, decoded in reader.iter_decoded_messages():
            got[channel.topic].append((message.log_time, decoded))
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert "h: 0.0025" in records["parameters"]["yaml"]
    rosbag2 = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert rosbag2["version"] == 9 and rosbag2["message_count"] == 1 + 4 * N
    for topic in TYPES:
        assert len(got[topic]) == len(written[topic])
        assert all(same(w, g) for (_, w), (_, g) in zip(written[topic], got[topic], strict=True))


def test_open_bag_and_info(bag: tuple[Path, dict]) -> None:
    path, written = bag
    with open_bag(path) as b:
        rows = list(b.messages(topics=["odom", "/clock"]))
    assert [r[0] for r in rows].count("/odom") == N and len(rows) == 2 * N
    assert all(r[1] == TYPES[r[0]] for r in rows)
    assert [r[2] for r in rows] == sorted(r[2] for r in rows)
    assert same(written["/odom"][7][1], [r[3] for r in rows if r[0] == "/odom"][7])
    info = bag_info(path)
    assert {t.name: t.count for t in info.topics} == {t: len(m) for t, m in written.items()}
    assert info.records["parameters"]["yaml"].startswith("controller:")
    assert info.custom_data == {"package_version": "0.1.0"}


@pytest.mark.parametrize(("topic", "fields"), [
    ("wheel_states", ["header.stamp", "position", "velocity", "effort"]),
    ("motor_voltages", ["data", "layout.dim[0].size"]),
    ("odom", ["header.stamp", "pose.pose.position.x", "pose.covariance", "twist.twist.angular.z"]),
    ("clock", ["clock"]),
])
def test_read_arrays_matches_rosbags(bag: tuple[Path, dict], topic: str,
                                     fields: list[str]) -> None:
    from arnnedvsc_ros.bag.arrays import extract

    path, written = bag
    arrays = read_arrays(path, topic, fields)
    msgs = written["/" + topic]
    assert arrays["log_time"].tolist() == [ns for ns, _ in msgs]
    for name in fields:
        expected = np.asarray([np.asarray(extract(m, name)) for _, m in msgs])
        np.testing.assert_array_equal(arrays[name], expected)
    assert arrays[fields[0]].shape[0] == N
