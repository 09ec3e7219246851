"""Lifecycle as a ROS user meets it, on real node processes over DDS and real bags: the nodes
end with the run, refuse a bad set together, survive any number of signals, die with their
runner, and a lock-step bag is complete from sample 0 (issue 12 items 1-4, 7, 11)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from ros_helpers import CONFIG, REPO, Nodes, Probe, needs_ros, process_env, ros_domain

from arnnedvsc_ros.bag.reader import bag_info, open_bag
from arnnedvsc_ros.nodes import wire

pytestmark = needs_ros

H_NS = 2_500_000
FOUR = ("plant_simulator", "trajectory", "controller", "recorder")


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _cli(args: list[str], env: dict[str, str], **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", *args], env=env,
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, **kw)


def _children(pid: int) -> list[int]:
    """Every descendant of ``pid`` (from /proc)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"  # a zombie has ended; only its exit status is left


def test_lockstep_run_ends_by_itself_and_its_bag_is_complete_from_sample_0(tmp_path, procs):
    """Item 1: every node ends (exit 0) once sim.duration is over, without being stopped
    (run_system refuses a run whose nodes had to be stopped). Item 7: every recorded topic
    starts at sample 0 and has no hole. Item 11: the recorder takes the run's --set values."""
    bag = tmp_path / "bag"
    duration = 2.0
    run = _cli(["run", "--config", str(CONFIG), "--mode", "lockstep", "--duration",
                str(duration), "--bag", str(bag), "--quiet", "--out", str(tmp_path / "out"),
                "--set", "recorder.compression=zstd", "--set", "recorder.split_duration=0.5"],
               process_env(tmp_path))
    procs.append(run)
    _out, err = run.communicate(timeout=240)
    assert run.returncode == 0, err
    for name in ("plant_simulator", "trajectory", "controller", "recorder"):
        log = (tmp_path / "out" / f"{name}.log").read_text()
        assert "Traceback" not in log, log
        if name != "plant_simulator":
            assert "the plant finished its run: ending" in log, log
    info = bag_info(bag)
    assert "zstd" in info.compression, info.compression  # item 11
    assert len(info.files) >= 3, info.files  # 2 s of message time in 0.5 s pieces
    steps = round(duration / 0.0025)
    got: dict[str, list] = {}
    with open_bag(bag) as b:
        for topic, _type, _t, msg in b.messages():
            got.setdefault(topic.lstrip("/"), []).append(msg)
    grid = np.arange(steps) * H_NS

    def exact(topic: str, stamps, n: int | None = None) -> None:
        s = np.sort(np.array(stamps, dtype=np.int64))
        want = grid if n is None else np.arange(n) * H_NS
        assert s.size == want.size and np.array_equal(s, want), (
            f"{topic}: {s.size} stamps, first {s[:3]}, holes at "
            f"{np.setdiff1d(want, s)[:10]}")

    exact("wheel_states", [_stamp(m) for m in got["wheel_states"]])
    exact("controller/state", [_stamp(m) for m in got["controller/state"]])
    # the answers' labels name the state they answer: one per state, none missing
    exact("motor_voltages", [wire.parse_answer(m.layout.dim[0].label)
                             for m in got["motor_voltages"]])
    # the reference: from sample 0, consecutive, at least up to the last state
    ref = np.unique([_stamp(m) for m in got["reference"]])
    assert ref[0] == 0 and np.all(np.diff(ref) == H_NS) and ref[-1] >= grid[-1], ref[:5]
    # /clock every 10th sample from 0, and the end
    clock = [m.clock.sec * 1_000_000_000 + m.clock.nanosec for m in got["clock"]]
    assert clock[0] == 0 and set(range(0, steps * H_NS, 10 * H_NS)) <= set(clock)
    assert clock[-1] == steps * H_NS
    odom = np.array([_stamp(m) for m in got["ground_truth/odom"]])
    assert odom[0] == 0 and set(grid[::8]) <= set(odom)
    assert got["plant/epoch"], "no epoch recorded"


def test_a_bad_preset_ends_every_node_at_once_with_the_same_reason(tmp_path):
    """Item 2: every node validates the run's whole set, so each one refuses it (exit 2) at
    start-up with the same one-line reason, whatever it declares itself."""
    preset = yaml.safe_load(CONFIG.read_text())
    preset["/**"]["ros__parameters"]["arnn"]["ns2"] = 0.001
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(preset))
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        try:
            started = [nodes.start(n, params_file=bad) for n in FOUR]
            codes = [p.popen.wait(timeout=60) for p in started]
        finally:
            nodes.stop()
    assert codes == [2, 2, 2, 2], codes
    reasons = set()
    for p in started:
        lines = [x for x in p.output().splitlines() if x.startswith("invalid parameters:")]
        assert len(lines) == 1, p.output()
        assert "Traceback" not in p.output()
        reasons.add(lines[0])
    assert len(reasons) == 1, reasons
    assert "arnn.ns2" in reasons.pop()


def test_any_number_of_signals_ends_every_node_cleanly_and_the_bag_is_complete(tmp_path):
    """Items 1 and 3: sim.duration 0 runs until stopped; then SIGINT, SIGINT again while
    closing, then SIGTERM: every node exits 0 within 2 s with no traceback, and the bag has
    its metadata and reads back."""
    bag = tmp_path / "bag"
    rt = {"timing.mode": "realtime", "sim.duration": "0.0"}
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        try:
            for n in FOUR:
                sets = dict(rt)
                if n == "recorder":
                    sets = {"recorder.output": str(bag)}
                if n == "plant_simulator":
                    sets["plant.wait_for_odom_subscribers"] = "1"
                nodes.start(n, sets=sets)
            plant = nodes.procs["plant_simulator"]
            end = time.monotonic() + 60
            while "motor commands received" not in plant.output():
                assert time.monotonic() < end, plant.output()
                assert all(p.poll() is None for p in nodes.procs.values()), \
                    {k: p.output() for k, p in nodes.procs.items()}
                time.sleep(0.1)
            time.sleep(3.0)  # > sim.duration's default: 0 must mean "until stopped"
            assert all(p.poll() is None for p in nodes.procs.values())
            t0 = time.monotonic()
            for sig, pause in ((signal.SIGINT, 0.0), (signal.SIGINT, 0.002),
                               (signal.SIGINT, 0.05), (signal.SIGTERM, 0.1),
                               (signal.SIGINT, 0.2), (signal.SIGTERM, 0.3)):
                time.sleep(pause)
                for p in nodes.procs.values():
                    if p.poll() is None:
                        os.kill(p.pid, sig)
            codes = {}
            for key, p in nodes.procs.items():
                codes[key] = p.popen.wait(timeout=max(0.1, t0 + 2.0 - time.monotonic()))
            took = time.monotonic() - t0
            outputs = {k: p.output() for k, p in nodes.procs.items()}
        finally:
            nodes.stop()
    assert codes == dict.fromkeys(FOUR, 0), (codes, outputs)
    assert took <= 2.0, took
    for key, text in outputs.items():
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, (key, text)
    info = bag_info(bag)
    counts = {t.name.lstrip("/"): t.count for t in info.topics}
    assert counts.get("wheel_states", 0) > 400, counts  # > 1 s at 400 Hz
    assert (bag / "metadata.yaml").exists()


def test_nodes_end_when_their_runner_is_killed_and_the_bag_is_finished(tmp_path, procs):
    """Item 4: SIGKILL of `arnnedvsc run` itself: its 4 node processes end within 2 s
    (PR_SET_PDEATHSIG), and the recorder still finishes its bag."""
    from sensor_msgs.msg import JointState

    bag = tmp_path / "bag"
    with ros_domain(tmp_path) as env:
        env = {**env, "PYTHONPATH": f"{REPO}{os.pathsep}{env.get('PYTHONPATH', '')}"}
        run = _cli(["run", "--config", str(CONFIG), "--mode", "realtime", "--duration", "120",
                    "--bag", str(bag), "--quiet"], env)
        procs.append(run)
        probe = Probe()
        try:
            probe.collect(JointState, "wheel_states", qos=10)
            # the plant stepping for 1 s (the recorder records it from sample 0)
            probe.spin_until(lambda: len(probe.got["wheel_states"]) > 400 or run.poll()
                             is not None, 90, "1 s of states")
        finally:
            probe.close()
    assert run.poll() is None, run.communicate()
    kids = [k for k in _children(run.pid) if _alive(k)]
    assert len(kids) >= 4, kids
    os.kill(run.pid, signal.SIGKILL)
    run.wait(timeout=5)
    t0 = time.monotonic()
    while any(_alive(k) for k in kids) and time.monotonic() - t0 < 5.0:
        time.sleep(0.02)
    took = time.monotonic() - t0
    left = [k for k in kids if _alive(k)]
    for k in left:  # do not leave them behind, whatever the outcome
        os.kill(k, signal.SIGKILL)
    assert not left and took <= 2.0, (left, took)
    info = bag_info(bag)  # metadata.yaml written: the bag was finished, not just flushed
    assert (bag / "metadata.yaml").exists()
    counts = {t.name.lstrip("/"): t.count for t in info.topics}
    assert counts.get("wheel_states", 0) > 400, counts


def test_sim_duration_0_is_refused_by_arnnedvsc_run_in_one_line(tmp_path, procs):
    """0 (run until stopped) is for ros2 launch / ros2 run; the runner's run has an end."""
    run = _cli(["run", "--config", str(CONFIG), "--set", "sim.duration=0", "--quiet"],
               process_env(tmp_path))
    procs.append(run)
    _out, err = run.communicate(timeout=60)
    assert run.returncode == 2, err
    assert "sim.duration" in err and "Traceback" not in err and len(err.splitlines()) == 1, err


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def test_the_reference_follows_the_plant_clock_through_a_long_stall(tmp_path, procs):
    """Item 5: the plant is stopped (SIGSTOP) for 11 s, longer than the controller's
    reference buffer (4096 samples, 10.2 s), so its sample clock lags wall time by that much
    for the rest of the run. The reference follows the plant's clock, so the controller
    tracks to the end; the metrics and /diagnostics report the lag."""
    from sensor_msgs.msg import JointState

    stall = 11.0
    with ros_domain(tmp_path) as env:
        env = {**env, "PYTHONPATH": f"{REPO}{os.pathsep}{env.get('PYTHONPATH', '')}"}
        run = _cli(["run", "--config", str(CONFIG), "--mode", "realtime", "--duration", "12",
                    "--out", str(tmp_path / "out"), "--quiet"], env)
        procs.append(run)
        probe = Probe()
        try:
            probe.collect(JointState, "wheel_states", qos=10)
            # 2 s of the plant's samples, then stop it
            probe.spin_until(lambda: probe.got["wheel_states"] and
                             _stamp(probe.got["wheel_states"][-1])
                             - _stamp(probe.got["wheel_states"][0]) > 2e9, 90, "2 s of states")
        finally:
            probe.close()
        plant = next(k for k in _children(run.pid) if "nodes.plant_simulator" in _cmdline(k))
        os.kill(plant, signal.SIGSTOP)
        time.sleep(stall)
        os.kill(plant, signal.SIGCONT)
        _out, err = run.communicate(timeout=120)
    assert run.returncode == 0, err
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["clock_lag_max_s"] > 10.0 and m["clock_lag_s"] > 10.0, m  # reported
    tr = np.load(tmp_path / "out" / "trace.npz")
    last = slice(-800, None)  # the last 2 s of the run, 12 s after the stall began
    got = tr["received"][last]
    assert got.mean() > 0.9, got.mean()
    assert not tr["held"][last][got].any(), "held samples: no reference for the state's time"
    ev = tr["yd"][last][got, 0] - tr["y"][last][got, 0]
    assert np.sqrt(np.mean(ev ** 2)) < 0.1, np.sqrt(np.mean(ev ** 2))
    assert "falling behind" in (tmp_path / "out" / "plant_simulator.log").read_text()


def test_without_the_permission_the_plant_warns_once_with_the_fix_and_still_ends(tmp_path):
    """Item 6: SCHED_FIFO is the default in real time; a process that may not use it says
    once how to get it and runs on. Item 1: a plant alone ends by itself after its run."""
    import shutil

    from arnnedvsc_ros.nodes import rtsched

    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("root without setpriv: cannot drop CAP_SYS_NICE")
        prefix = ["setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice"]
    elif rtsched.permitted(20):
        pytest.skip("this user may use SCHED_FIFO: nothing to warn about")
    else:
        prefix = []
    r = subprocess.run([*prefix, sys.executable, "-m", "arnnedvsc_ros.nodes.plant_simulator",
                        "--ros-args", "-p", "plant.wait_for_peers:=false", "-p",
                        "sim.duration:=0.5"], env=process_env(tmp_path), capture_output=True,
                       text=True, timeout=60)
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    warnings = [x for x in text.splitlines() if "SCHED_FIFO not permitted" in x]
    assert len(warnings) == 1 and "Fix:" in warnings[0], text
    assert "finished 200 steps" in text, text


@pytest.mark.parametrize("delay", [0.3, 0.8, 1.5])
def test_a_signal_during_start_up_ends_a_node_cleanly(tmp_path, delay):
    """Item 3 from the very start: a Ctrl-C while the node still imports rclpy (or is
    declaring its parameters) ends it with exit 0 within 2 s and no traceback."""
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        try:
            p = nodes.start("controller")
            time.sleep(delay)
            t0 = time.monotonic()
            p.signal(signal.SIGINT)
            code = p.popen.wait(timeout=10)
            took = time.monotonic() - t0
            text = p.output()
        finally:
            nodes.stop()
    assert code == 0 and took <= 2.0, (code, took, text)
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text


def test_sigusr1_writes_a_nodes_stacks_to_its_log_and_it_runs_on(tmp_path):
    """What the runner asks of a node that does not end after its run: every thread's stack in
    its log (where it was), and the node not disturbed by the asking."""
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        try:
            proc = nodes.start("trajectory")
            deadline = time.monotonic() + 60
            while "lockstep" not in proc.output() and "samples ahead" not in proc.output():
                assert proc.poll() is None and time.monotonic() < deadline, proc.output()
                time.sleep(0.1)
            os.kill(proc.popen.pid, signal.SIGUSR1)
            deadline = time.monotonic() + 10
            while "most recent call first" not in proc.output():
                assert time.monotonic() < deadline, proc.output()
                time.sleep(0.1)
            time.sleep(1.0)
            assert proc.poll() is None, proc.output()  # still running
            assert "spin" in proc.output()  # the main thread's stack: in the executor
        finally:
            codes = nodes.stop()
    assert all(c == 0 for c in codes.values()), codes


def test_a_teardown_that_hangs_is_cut_off_with_its_stacks_and_exit_0():
    """lifecycle.bound_teardown, armed once a node's work is closed: a process then stuck (as
    a DDS teardown in destroy_node was, for over 20 s in a CI run) ends after the bound,
    says so, leaves its stacks in the log, and exits 0."""
    code = ("import time\n"
            "from arnnedvsc_ros.nodes import lifecycle\n"
            "lifecycle.bound_teardown(0.5)\n"
            "time.sleep(60)  # the stuck teardown\n")
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=30, cwd=REPO)
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - t0 < 20
    assert "teardown did not finish within 0.5 s" in r.stderr
    assert "most recent call first" in r.stderr
    assert 'File "<string>", line 4' in r.stderr  # where it was stuck
