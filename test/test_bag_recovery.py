"""SIGKILL mid-recording, then reindex; and clear errors for damaged or missing bags."""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from arnnedvsc_ros.bag.arrays import read_arrays
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.reader import bag_info, open_bag
from arnnedvsc_ros.bag.reindex import reindex
from arnnedvsc_ros.bag.writer import BagWriter
from arnnedvsc_ros.commands import bag_cmd

pytest_plugins = ["disk_helpers"]  # the small_disk fixture
FLUSH_INTERVAL = 0.25
REPO = Path(__file__).resolve().parents[1]

RECORDER = textwrap.dedent("""
    import sys, time
    import numpy as np
    from arnnedvsc_ros.bag import schema
    from arnnedvsc_ros.bag.writer import BagWriter
    T = schema.typestore().types
    bag = BagWriter(sys.argv[1], compression="zstd", split_size=20_000,
                    custom_data={"package_version": "0.1.0"}, flush_interval=%(flush)r)
    bag.add_topic("wheel_states", "sensor_msgs/msg/JointState")
    bag.set_metadata("parameters", {"yaml": "plant:\\n  ros__parameters:\\n    h: 0.0025\\n"})
    side = open(sys.argv[2], "w", buffering=1)
    period, start, i = 1 / 2000, time.monotonic(), 0
    while True:
        ns = 10**9 + i * 2_500_000
        msg = T["sensor_msgs/msg/JointState"](
            header=T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns %% 10**9),
                frame_id="base_link"),
            name=["l", "r"], position=np.array([i, 0.5 * i]), velocity=np.zeros(2),
            effort=np.zeros(2))
        bag.write_msg("wheel_states", ns, msg)
        i += 1
        if i %% 20 == 0:
            side.write(f"{i} {time.time()}\\n")  # i messages handed to the writer by then
        time.sleep(max(0.0, start + i * period - time.monotonic()))
""") % {"flush": FLUSH_INTERVAL}


def test_sigkill_then_reindex_recovers_flushed_messages(tmp_path: Path) -> None:
    script, side, path = tmp_path / "recorder.py", tmp_path / "written.txt", tmp_path / "crashed"
    script.write_text(RECORDER)
    env = {**os.environ, "PYTHONPATH": f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.Popen([sys.executable, str(script), str(path), str(side)], env=env)
    try:
        deadline = time.monotonic() + 30
        while not (side.exists() and side.read_text().strip()):
            assert proc.poll() is None and time.monotonic() < deadline, "recorder did not start"
            time.sleep(0.05)
        time.sleep(1.5)  # ~3000 messages over several split files
    finally:
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (path / "metadata.yaml").exists()
    with pytest.raises(BagError, match="reindex"):
        open_bag(path)

    reports = [line.split() for line in side.read_text().splitlines() if line.strip()]
    last = max(int(n) for n, _ in reports)
    # Everything handed over before the last flush interval (plus scheduling slack) is on disk.
    flushed = max((int(n) for n, t in reports
                   if float(t) <= killed_at - FLUSH_INTERVAL - 0.1), default=0)
    assert flushed > 1000

    report = reindex(path)
    recovered = report.topics["/wheel_states"]
    assert flushed <= recovered <= last + 20
    assert len(report.files) >= 2
    assert "parameters" in report.records
    torn = report.files[-1]
    if torn.status == "complete":
        # the kill fell between a split file's end and the next file's first write (a ~135
        # message file every ~70 ms): nothing was torn, and nothing needs an .orig
        assert not (path / f"{torn.name}.orig").exists()
        assert all(f.status == "complete" for f in report.files)
    else:
        assert torn.status == "recovered"
        assert (path / f"{torn.name}.orig").exists()  # the damaged original is kept

    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == recovered and info["version"] == 9
    assert info["custom_data"] == {"package_version": "0.1.0"}
    assert len(info["relative_file_paths"]) == len(report.files)
    expected = [10**9 + i * 2_500_000 for i in range(recovered)]  # a gap-free prefix, in order
    with AnyReader([path]) as reader:
        rows = [(ns, reader.deserialize(raw, c.msgtype)) for c, ns, raw in reader.messages()]
    assert [ns for ns, _ in rows] == expected
    assert [m.position[0] for _, m in rows] == list(range(recovered))
    mcap_count = 0
    for rel in info["relative_file_paths"]:
        with (path / rel).open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for _, _, message, decoded in reader.iter_decoded_messages():
                assert decoded.position[0] == (message.log_time - 10**9) // 2_500_000
                mcap_count += 1
            assert "parameters" in {r.name for r in reader.iter_metadata()}
    assert mcap_count == recovered
    arrays = read_arrays(path, "wheel_states", ["position"])
    np.testing.assert_array_equal(arrays["position"][:, 0], np.arange(recovered))
    assert bag_info(path).records["parameters"]["yaml"].startswith("plant:")
    again = reindex(path)  # idempotent: now every file is complete
    assert {f.status for f in again.files} == {"complete"} and again.message_count == recovered


@pytest.fixture
def small_bag(tmp_path: Path) -> Path:
    from arnnedvsc_ros.bag.writer import BagWriter

    path = tmp_path / "small"
    with BagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for i in range(5000):
            bag.write("/clock", i, bytes([0, 1, 0, 0]) + i.to_bytes(4, "little") + bytes(4))
    return path


def run_cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="arnnedvsc bag")
    bag_cmd.add_arguments(parser)
    return bag_cmd.run(parser.parse_args(list(argv)))


def test_truncated_mcap_is_a_bag_error(small_bag: Path, capsys: pytest.CaptureFixture) -> None:
    file = small_bag / "small_0.mcap"
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match=r"truncated.*arnnedvsc bag reindex"):
        open_bag(small_bag)
    assert run_cli("info", str(small_bag)) == 1
    err = capsys.readouterr().err
    assert "truncated" in err and "reindex" in err and "Traceback" not in err


def test_garbage_mcap_is_a_bag_error(small_bag: Path, capsys: pytest.CaptureFixture) -> None:
    (small_bag / "small_0.mcap").write_bytes(os.urandom(4096))
    with pytest.raises(BagError, match="not an MCAP file"):
        open_bag(small_bag)
    with pytest.raises(BagError):
        read_arrays(small_bag, "clock", ["clock"])
    assert run_cli("info", str(small_bag)) == 1
    assert "not an MCAP file" in capsys.readouterr().err
    with pytest.raises(BagError, match=r"none of the \.mcap files"):
        reindex(small_bag)


def test_missing_bag_and_missing_metadata(small_bag: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(BagError, match="no such bag directory"):
        open_bag(tmp_path / "nope")
    assert run_cli("info", str(tmp_path / "nope")) == 1
    assert "no such bag directory" in capsys.readouterr().err
    (small_bag / "metadata.yaml").unlink()
    with pytest.raises(BagError, match=r"no metadata\.yaml.*reindex"):
        bag_info(small_bag)
    assert run_cli("reindex", str(small_bag)) == 0
    assert bag_info(small_bag).message_count == 5000
    assert run_cli("info", str(small_bag)) == 0
    out = capsys.readouterr().out
    assert "Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 5000" in out
    assert "Duration:          0.000004999s" in out


def test_unknown_topic_and_field(small_bag: Path) -> None:
    with pytest.raises(BagError, match="no topic"):
        read_arrays(small_bag, "odom", ["pose"])
    with pytest.raises(BagError, match="no numeric field 'bogus'"):
        read_arrays(small_bag, "clock", ["bogus"])
    assert read_arrays(small_bag, "clock", ["clock"])["clock"].tolist() == [
        i * 10**9 for i in range(5000)]


def _fill(directory: Path) -> Path:
    """Write one file until the filesystem holding ``directory`` is full."""
    filler = directory / "filler"
    with filler.open("wb") as fh:
        try:
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
        except OSError:
            pass
    try:
        filler.open("ab").close()
    except OSError:
        pass
    return filler


def test_reindex_on_a_full_disk_leaves_the_bag_untouched(tmp_path: Path, small_disk) -> None:
    where = small_disk if small_disk is not None else tmp_path
    path = where / "cut"
    with BagWriter(path) as bag:
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for i in range(30_000):  # ~0.9 MB of uncompressed chunks
            bag.write("/clock", i, bytes([0, 1, 0, 0]) + i.to_bytes(4, "little") + bytes(4))
    mcap = path / "cut_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) * 2 // 3])  # a crash: no summary, needs a rewrite
    (path / "metadata.yaml").unlink()
    before = sorted(p.name for p in path.iterdir())
    cut = mcap.read_bytes()
    cmd = [sys.executable, "-m", "arnnedvsc_ros.cli", "bag", "reindex", str(path)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if small_disk is not None:
        filler = _fill(where)
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    else:  # no filesystem of our own: a file size limit gives EFBIG instead of ENOSPC
        import resource

        def limit() -> None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

        filler = None
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120,
                              preexec_fn=limit)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("arnnedvsc bag reindex: ") and "untouched" in lines[0]
    assert ("no space left on device" if filler else "file too large") in lines[0]
    assert sorted(p.name for p in path.iterdir()) == before  # no .reindex.tmp, no .orig
    assert mcap.read_bytes() == cut
    if filler is not None:  # once there is space, the same bag reindexes
        filler.unlink()
        assert reindex(path).message_count > 0


def test_reindex_writes_the_rosbag2_record_into_rewritten_files(small_bag: Path) -> None:
    """A Jazzy `ros2 bag reindex` reads metadata back from this record: keep it complete."""
    mcap = small_bag / "small_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    (small_bag / "metadata.yaml").unlink()
    report = reindex(small_bag)
    assert [f.status for f in report.files] == ["recovered"]
    with mcap.open("rb") as fh:
        records = {r.name: r.metadata for r in make_reader(fh).iter_metadata()}
    stored = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    on_disk = yaml.safe_load((small_bag / "metadata.yaml").read_text())
    assert stored == on_disk["rosbag2_bagfile_information"]
    assert stored["ros_distro"] == "jazzy" and stored["version"] == 9
    assert stored["message_count"] == report.message_count > 0
    assert stored["relative_file_paths"] == ["small_0.mcap"]


def test_a_bag_directory_named_dot_bag_opens(small_bag: Path, tmp_path: Path) -> None:
    """AnyReader takes a path ending in .bag for a ROS 1 file; the directory must still open."""
    dotbag = tmp_path / "run.bag"
    small_bag.rename(dotbag)
    with open_bag(dotbag) as bag:
        assert sum(1 for _ in bag.messages()) == 5000
    assert len(read_arrays(dotbag, "/clock", ["clock.sec"])["log_time"]) == 5000
    assert bag_info(dotbag).message_count == 5000
    assert run_cli("info", str(dotbag)) == 0


def test_a_disk_that_fills_at_a_chunks_first_byte_still_gets_a_complete_bag(
        tmp_path: Path, small_disk) -> None:
    """The worst moment for the disk to fill: nothing free when a whole chunk (chunk_size,
    1 MiB) is handed to the disk. The reserve holds the summary's room plus one chunk, so the
    chunk, the summary and metadata.yaml all land in it and the bag is complete; with the
    summary's room only (256 KiB) the chunk's write failed and the bag needed a reindex (1 of
    a few fresh-clone CI runs met it in the recorder's full-disk test)."""
    if small_disk is None:
        pytest.skip("needs a filesystem of its own to fill (tmpfs or a loop mount)")
    path = small_disk / "edge"
    bag = BagWriter(path, reserve=True, flush_interval=1e9, flush_messages=10**9)
    bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    fd = os.open(small_disk / "filler", os.O_WRONLY | os.O_CREAT)
    for block in (1 << 16, 1 << 12, 1):  # to the last byte the filesystem gives
        try:
            while True:
                os.write(fd, b"\0" * block)
        except OSError:
            pass
    os.close(fd)  # the disk is full now, but for the reserve
    i = 0
    while bag.disk_full is None:  # chunks close at chunk_size only: ~24 000 messages
        bag.write("/clock", i, bytes([0, 1, 0, 0]) + i.to_bytes(4, "little") + bytes(4))
        i += 1
        assert i < 200_000, "the disk never filled"
    bag.close()
    info = bag_info(path)  # metadata.yaml is there
    assert not (path / ".reserve").exists()
    with info.files[0].open("rb") as fh:
        stamps = [m.log_time for _, _, m in make_reader(fh).iter_messages()]
    assert len(stamps) == info.message_count > 20_000  # the chunk the disk filled at is in
    assert stamps == list(range(len(stamps)))
