"""zstd chunk compression and splitting by size or duration, read by rosbags and mcap."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.arrays import read_arrays
from arnnedvsc_ros.bag.reader import bag_info
from arnnedvsc_ros.bag.writer import BagWriter

T = schema.typestore().types
T0 = 1_000_000_000
STEP = 2_500_000  # 400 Hz


def record(path: Path, n: int, **options: object) -> None:
    with BagWriter(path, **options) as bag:
        bag.add_topic("wheel_states", "sensor_msgs/msg/JointState")
        bag.set_metadata("parameters", {"yaml": "a: 1\n"})
        for i in range(n):
            ns = T0 + i * STEP
            msg = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](
                    stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                    frame_id="base_link"),
                name=["l", "r"], position=np.array([i, -i], dtype=np.float64),
                velocity=np.zeros(2), effort=np.ones(2))
            bag.write_msg("wheel_states", ns, msg)


def check_all_readers(path: Path, n: int) -> list[str]:
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = info["relative_file_paths"]
    assert sorted(p.name for p in path.glob("*.mcap")) == sorted(files)
    assert [f["path"] for f in info["files"]] == files
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"] == n
    with AnyReader([path]) as reader:
        stamps = [ns for _, ns, _ in reader.messages()]
    assert stamps == [T0 + i * STEP for i in range(n)]
    total = 0
    for entry in info["files"]:
        with (path / entry["path"]).open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            decoded = [(m.log_time, d.position[0]) for _, _, m, d in
                       reader.iter_decoded_messages()]
            assert len(decoded) == entry["message_count"]
            assert decoded[0][0] == entry["starting_time"]["nanoseconds_since_epoch"]
            assert decoded[-1][0] - decoded[0][0] == entry["duration"]["nanoseconds"]
            assert all(p == (t - T0) // STEP for t, p in decoded)
            records = {r.name for r in reader.iter_metadata()}
            assert "parameters" in records  # every split file carries the run parameters
            total += len(decoded)
    assert total == n
    arrays = read_arrays(path, "/wheel_states", ["position"])
    np.testing.assert_array_equal(arrays["position"][:, 0], np.arange(n))
    return files


def test_zstd_compresses_chunks(tmp_path: Path) -> None:
    record(tmp_path / "plain", 4000)
    record(tmp_path / "zstd", 4000, compression="zstd")
    check_all_readers(tmp_path / "zstd", 4000)
    with (tmp_path / "zstd" / "zstd_0.mcap").open("rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert chunks and {c.compression for c in chunks} == {"zstd"}
    plain = (tmp_path / "plain" / "plain_0.mcap").stat().st_size
    assert (tmp_path / "zstd" / "zstd_0.mcap").stat().st_size < plain / 2
    assert bag_info(tmp_path / "zstd").compression == "chunk: zstd"


def test_split_by_size(tmp_path: Path) -> None:
    path = tmp_path / "bysize"
    record(path, 6000, split_size=100_000, compression="zstd")
    files = check_all_readers(path, 6000)
    assert len(files) >= 3
    assert files == [f"bysize_{i}.mcap" for i in range(len(files))]


def test_split_by_duration(tmp_path: Path) -> None:
    path = tmp_path / "bytime"
    record(path, 2000, split_duration=1.0)  # 2000 messages at 400 Hz = 5 s of data
    files = check_all_readers(path, 2000)
    assert len(files) == 5
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert all(f["duration"]["nanoseconds"] < 1_000_000_000 for f in info["files"])


def test_rejects_bad_options(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "x", compression="gzip")
    assert not (tmp_path / "x").exists()
