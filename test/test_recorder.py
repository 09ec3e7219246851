"""The recorder process over DDS: nothing lost at 400 Hz, parameters stored, SIGKILL recovery."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from ros_helpers import process_env

from arnnedvsc_ros.analysis.load import provenance
from arnnedvsc_ros.bag.reader import bag_info
from arnnedvsc_ros.cli import main

pytest_plugins = ["disk_helpers"]  # the small_disk fixture
pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[1]
TOPICS = ("wheel_states", "controller/state", "motor_voltages", "odom", "reference")

PUBLISHER = textwrap.dedent('''
    """Publish N messages at RATE Hz on several topics once each has a subscriber; print N."""
    import json, sys, time
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    n, rate = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = Node("test_publisher")
    def qos(durability):
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                          reliability=ReliabilityPolicy.RELIABLE, durability=durability)
    vol, lat = qos(DurabilityPolicy.VOLATILE), qos(DurabilityPolicy.TRANSIENT_LOCAL)
    pubs = {"wheel_states": node.create_publisher(JointState, "wheel_states", vol),
            "controller/state": node.create_publisher(JointState, "controller/state", vol),
            "motor_voltages": node.create_publisher(Float64MultiArray, "motor_voltages", vol),
            "odom": node.create_publisher(Odometry, "odom", vol),
            "reference": node.create_publisher(Odometry, "reference", lat)}
    deadline = time.monotonic() + 40
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        time.sleep(0.02)
        if time.monotonic() > deadline:
            sys.exit("no subscriber")
    time.sleep(0.3)
    js = JointState(name=["a", "b"], position=[0.0, 0.0], velocity=[0.0, 0.0])
    od, fa = Odometry(), Float64MultiArray(data=[0.0, 0.0])
    msgs = {"wheel_states": js, "controller/state": js, "motor_voltages": fa, "odom": od,
            "reference": od}
    counts = dict.fromkeys(pubs, 0)
    print("started", flush=True)
    t0 = time.monotonic()
    for k in range(n):
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(k * 2_500_000, 10**9)
        od.header.stamp = js.header.stamp
        for name, p in pubs.items():
            p.publish(msgs[name])
            counts[name] += 1
        time.sleep(max(0.0, t0 + (k + 1) / rate - time.monotonic()))
    print(json.dumps({"counts": counts, "wall": time.monotonic() - t0}), flush=True)
    time.sleep(1.0)  # the reliable writer's last samples
''')


def _start(procs, cmd: list[str], env, log: Path, **kw) -> subprocess.Popen:
    p = subprocess.Popen(cmd, env=env, stdout=kw.pop("stdout", log.open("wb")),
                         stderr=subprocess.STDOUT, start_new_session=True, **kw)
    procs.append(p)
    return p


def _recorder(procs, tmp_path: Path, env, bag: Path, params_file: Path | None = None,
              *sets: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "arnnedvsc_ros.nodes.recorder", "--ros-args"]
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    args += ["-p", f"recorder.output:={bag}"]
    for s in sets:
        args += ["-p", s]
    return _start(procs, args, env, tmp_path / "recorder.log")


def _publisher(procs, tmp_path: Path, env, n: int, rate: float = 400.0) -> subprocess.Popen:
    script = tmp_path / "publisher.py"
    script.write_text(PUBLISHER)
    return _start(procs, [sys.executable, str(script), str(n), str(rate)], env,
                  tmp_path / "publisher.log", stdout=subprocess.PIPE, text=True)


def _stop(p: subprocess.Popen, sig=signal.SIGINT, timeout: float = 20.0) -> int:
    os.killpg(p.pid, sig)
    return p.wait(timeout=timeout)


def test_recorded_count_equals_published_count_at_400_hz(tmp_path: Path, procs) -> None:
    env = process_env(tmp_path)
    preset = tmp_path / "run.yaml"
    preset.write_text("/**:\n  ros__parameters:\n    dvsc.c1: 0.7\n    sim.duration: 5.0\n")
    bag = tmp_path / "rec400"
    rec = _recorder(procs, tmp_path, env, bag, preset, "recorder.compression:=zstd")
    n = 2000  # 5 s at 400 Hz on five topics
    pub = _publisher(procs, tmp_path, env, n)
    out, _ = pub.communicate(timeout=90)
    assert pub.returncode == 0, (tmp_path / "recorder.log").read_text()
    published = json.loads(out.strip().splitlines()[-1])
    assert published["counts"] == dict.fromkeys(TOPICS, n)
    assert published["wall"] < n / 400.0 * 1.2  # it really ran at ~400 Hz
    time.sleep(0.5)
    assert _stop(rec, signal.SIGTERM) == 0, (tmp_path / "recorder.log").read_text()  # finishes

    info = bag_info(bag)  # finished: metadata.yaml and complete files
    counts = {t.name: t.count for t in info.topics}
    assert {f"/{t}": counts.get(f"/{t}") for t in TOPICS} == {f"/{t}": n for t in TOPICS}
    assert info.ros_distro == "jazzy" and info.compression == "chunk: zstd"
    qos = {t.name: t.qos for t in info.topics}
    assert qos["/reference"][0]["durability"] == "transient_local"
    assert qos["/wheel_states"][0]["reliability"] == "reliable"
    record, values, _ = provenance(bag)
    assert values is not None and values["dvsc.c1"] == 0.7 and values["sim.duration"] == 5.0
    assert record["package_version"] and record["source"] == "ros"
    # the second, independent reader
    seen = 0
    with (bag / f"{bag.name}_0.mcap").open("rb") as fh:
        for _s, channel, _m, msg in make_reader(
                fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                    topics=["/wheel_states"]):
            assert channel.topic == "/wheel_states" and list(msg.name) == ["a", "b"]
            seen += 1
    assert seen == n


def test_sigkill_then_reindex_recovers_messages_and_parameters(tmp_path: Path, procs,
                                                               capsys) -> None:
    env = process_env(tmp_path)
    preset = tmp_path / "run.yaml"
    preset.write_text("/**:\n  ros__parameters:\n    dvsc.c1: 0.8\n")
    bag = tmp_path / "killed"
    rec = _recorder(procs, tmp_path, env, bag, preset, "recorder.split_size:=200000")
    pub = _publisher(procs, tmp_path, env, 4000)
    assert pub.stdout.readline().strip() == "started"
    started = time.monotonic()
    time.sleep(2.5)
    elapsed = time.monotonic() - started
    assert _stop(rec, signal.SIGKILL) == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    assert main(["analyze", str(bag), "--out", str(tmp_path / "an"), "--quiet"]) == 1
    assert "reindex" in capsys.readouterr().err

    assert main(["bag", "reindex", str(bag)]) == 0
    capsys.readouterr()
    info = bag_info(bag)
    counts = {t.name: t.count for t in info.topics}
    # everything older than the flush interval (0.25 s) plus scheduling slack is on disk
    least = int(400 * (elapsed - 0.25 - 0.5))
    for t in TOPICS:
        assert counts[f"/{t}"] >= least, counts
    assert len(info.files) > 1  # split files, each recovered or indexed
    _, values, _ = provenance(bag)
    assert values is not None and values["dvsc.c1"] == 0.8


def _signal_until_exit(p: subprocess.Popen, signals: list[int], period: float = 0.003,
                       timeout: float = 30.0) -> tuple[int, int]:
    """Send ``signals`` in turn every ``period`` s until ``p`` exits; (exit code, signals sent).

    A user pressing Ctrl-C twice, or ``timeout -s INT`` then a supervisor's SIGTERM: the
    later signals land while the recorder is closing the bag, destroying the node or
    shutting rclpy down, whichever phase it is in.
    """
    sent, deadline = 0, time.monotonic() + timeout
    while p.poll() is None and time.monotonic() < deadline:
        try:
            os.kill(p.pid, signals[sent % len(signals)])
        except ProcessLookupError:
            break
        sent += 1
        time.sleep(period)
    return p.wait(timeout=5), sent


@pytest.mark.parametrize("signals", [[signal.SIGINT], [signal.SIGTERM, signal.SIGINT]],
                         ids=["sigint", "sigterm-then-sigint"])
def test_repeated_signals_still_finish_the_bag(tmp_path: Path, procs, signals) -> None:
    env = process_env(tmp_path)
    bag = tmp_path / "twice"
    rec = _recorder(procs, tmp_path, env, bag)
    pub = _publisher(procs, tmp_path, env, 4000)
    assert pub.stdout.readline().strip() == "started"
    time.sleep(1.5)
    code, sent = _signal_until_exit(rec, signals)
    log = (tmp_path / "recorder.log").read_text()
    assert code == 0, log
    assert sent >= 2  # the second signal really came while it was still running
    assert "Traceback" not in log and "KeyboardInterrupt" not in log, log
    info = bag_info(bag)  # metadata.yaml and complete files
    counts = {t.name: t.count for t in info.topics}
    assert counts["/wheel_states"] >= 200, counts
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", f"{bag.name}_0.mcap"]
    with (bag / f"{bag.name}_0.mcap").open("rb") as fh:
        seen = sum(1 for _ in make_reader(fh).iter_messages(topics=["/wheel_states"]))
    assert seen == counts["/wheel_states"]


def _limit_file_size(limit: int):
    def set_limit() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return set_limit


def test_full_disk_stops_recording_and_keeps_a_readable_bag(tmp_path: Path, procs,
                                                            small_disk) -> None:
    env = process_env(tmp_path)
    where = small_disk if small_disk is not None else tmp_path
    bag = where / "full"
    args = [sys.executable, "-m", "arnnedvsc_ros.nodes.recorder", "--ros-args",
            "-p", f"recorder.output:={bag}"]
    kw = {} if small_disk is not None else {"preexec_fn": _limit_file_size(2 << 20)}
    rec = _start(procs, args, env, tmp_path / "recorder.log", **kw)
    pub = _publisher(procs, tmp_path, env, 4000)  # 10 s, ~1.5 kB per sample: > 2 MB
    pub.communicate(timeout=120)
    assert pub.returncode == 0
    log = (tmp_path / "recorder.log").read_text()
    assert rec.poll() is None, log  # the recorder is still up: the run is not disturbed
    stopped = [line for line in log.splitlines() if "recording stopped" in line]
    assert len(stopped) == 1, log
    assert _stop(rec, signal.SIGINT) == 0
    log = (tmp_path / "recorder.log").read_text()
    assert "Traceback" not in log, log
    if small_disk is not None:  # ENOSPC: the reserve finished the bag at once
        assert "no space left on device" in stopped[0]
        assert "the bag is complete" in stopped[0]
    else:  # EFBIG: a file size limit leaves no room for the ending; reindex recovers
        assert "file too large" in stopped[0] and "bag reindex" in stopped[0]
        assert main(["bag", "reindex", str(bag)]) == 0
    info = bag_info(bag)
    counts = {t.name: t.count for t in info.topics}
    assert counts["/wheel_states"] >= 200, counts  # what came before the disk filled
    assert counts["/wheel_states"] < 4000  # ... and it really did fill
    assert not (bag / ".reserve").exists()
    read = 0
    for file in info.files:
        with file.open("rb") as fh:
            read += sum(1 for _ in make_reader(fh, decoder_factories=[DecoderFactory()])
                        .iter_decoded_messages())
    assert read == info.message_count


def test_an_existing_bag_directory_is_a_one_line_refusal(tmp_path: Path, procs) -> None:
    env = process_env(tmp_path)
    bag = tmp_path / "taken"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("keep me\n")
    rec = _recorder(procs, tmp_path, env, bag)
    assert rec.wait(timeout=60) == 2
    log = (tmp_path / "recorder.log").read_text()
    assert "Traceback" not in log and "BagError" not in log, log
    assert (f"invalid parameters: parameter 'recorder.output' = '{bag}': the bag directory "
            "exists already") in log
    assert (bag / "metadata.yaml").read_text() == "keep me\n"


def test_a_run_whose_bag_fills_the_disk_still_finishes(tmp_path: Path, procs,
                                                       small_disk) -> None:
    """`arnnedvsc run --bag` onto a full disk: the recorder stops in one line, the run goes
    on to the end and writes its metrics, and the bag holds the start of the run."""
    if small_disk is None:  # no filesystem of our own to fill (see the test above)
        bag_parent = tmp_path
        kw = {"preexec_fn": _limit_file_size(2 << 20)}  # the recorder inherits the limit
    else:
        bag_parent, kw = small_disk, {}
    env = process_env(tmp_path)
    bag, out = bag_parent / "run", tmp_path / "out"
    duration = 8.0  # 3200 samples of 5+ topics: well over 2 MB of bag
    run = _start(procs, [sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                         str(REPO / "config" / "dmr_circle.yaml"), "--mode", "lockstep",
                         "--duration", str(duration), "--bag", str(bag), "--out", str(out),
                         "--quiet"], env, tmp_path / "run.log", **kw)
    code = run.wait(timeout=300)
    log = (tmp_path / "run.log").read_text()
    assert code == 0, log
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["steps"] >= round(duration / 0.0025) - 1, metrics  # the whole run
    recorder_log = (out / "recorder.log").read_text()
    assert recorder_log.count("recording stopped:") == 1, recorder_log
    assert "Traceback" not in recorder_log
    if small_disk is None:
        assert main(["bag", "reindex", str(bag)]) == 0
    info = bag_info(bag)
    counts = {t.name: t.count for t in info.topics}
    # the start of the run, not all of it (a loaded run's recorder was 168 states in when the
    # 2 MB filled: it lags the run, and the reference topics take their share)
    assert 100 <= counts["/wheel_states"] < round(duration / 0.0025), counts
