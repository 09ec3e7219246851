"""Faults on real node processes: command timeout, malformed/non-finite/stale messages,
a killed and restarted controller."""

from __future__ import annotations

import contextlib
import math
import os
import time

from ros_helpers import fresh_domain, needs_ros, nodes_and_probe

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

    with nodes_and_probe(tmp_path) as (nodes, probe):
        plant = nodes.start("plant_simulator", sets={
            "plant.wait_for_peers": "false", "plant.start_delay": "0.0",
            "plant.command_timeout": "0.05", "sim.duration": "60.0"})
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


def _feed_controller(probe):
    """Publishers of wheel_states and reference to a lone controller, once it reads both;
    its diagnostics and motor_voltages collected."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes import wire
    from arnnedvsc_ros.nodes.base import COMMAND_QOS, reference_qos

    probe.watch_diagnostics()
    probe.collect(Float64MultiArray, "motor_voltages", COMMAND_QOS)
    spub = probe.node.create_publisher(JointState, "wheel_states", COMMAND_QOS)
    rpub = probe.node.create_publisher(Odometry, "reference",
                                       reference_qos(wire.REFERENCE_DEPTH))
    probe.spin_until(lambda: spub.get_subscription_count() > 0
                     and rpub.get_subscription_count() > 0, 30, "the controller")
    return spub, rpub


def test_controller_drops_bad_messages_and_zeroes_without_reference(tmp_path):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    from arnnedvsc_ros.nodes import wire

    with nodes_and_probe(tmp_path) as (nodes, probe):
        nodes.start("controller", sets={"controller.input_timeout": "0.05"})
        spub, rpub = _feed_controller(probe)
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


def test_killed_controller_leads_to_0V_and_a_restarted_one_takes_over(tmp_path):
    with nodes_and_probe(tmp_path) as (nodes, probe):
        rt = {"timing.mode": "realtime", "sim.duration": "60.0"}
        nodes.start("trajectory", sets=rt)
        nodes.start("controller", sets=rt)
        nodes.start("plant_simulator", sets=rt)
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


# --- hostile input (issue 11): each attack sent to the real nodes over DDS -----------------

# Each system runs in a namespace of its own: another test session on this machine may have
# drawn the same domain id, and its /controller must not answer for ours.
NS = f"/hostile{os.getpid()}"
PLANT, CTRL = f"{NS}/plant_simulator", f"{NS}/controller"


@contextlib.contextmanager
def running_system(tmp_path, mode: str = "realtime", duration: float = 120.0):
    """Trajectory, controller and plant as processes (in namespace NS), and a probe that
    watches /diagnostics and controller/state; everything stopped on exit."""
    from sensor_msgs.msg import JointState

    with nodes_and_probe(tmp_path, NS) as (nodes, probe):
        sets = {"timing.mode": mode, "sim.duration": str(duration)}
        lock = {"use_sim_time": "true"} if mode == "lockstep" else {}
        nodes.start("trajectory", sets={**sets, **lock}, namespace=NS)
        nodes.start("controller", sets={**sets, **lock}, namespace=NS)
        probe.watch_diagnostics()
        probe.collect(JointState, "controller/state")
        nodes.start("plant_simulator", sets=sets, namespace=NS)
        probe.spin_until(lambda: probe.diag_value(PLANT, "commands") > 400, 60,
                         "the loop running")
        yield nodes, probe


def _state_msg(ns: int, vel):
    from sensor_msgs.msg import JointState

    from arnnedvsc_ros.nodes import wire

    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = wire.split_ns(ns)
    m.name = list(wire.JOINTS)
    m.velocity = [float(v) for v in vel]
    return m


def _ref_msg(ns: int, v: float, w: float):
    from nav_msgs.msg import Odometry

    from arnnedvsc_ros.nodes import wire

    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = wire.split_ns(ns)
    m.twist.twist.linear.x, m.twist.twist.angular.z = float(v), float(w)
    return m


def _attack_publishers(probe):
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from arnnedvsc_ros.nodes import wire
    from arnnedvsc_ros.nodes.base import COMMAND_QOS, reference_qos

    spub = probe.node.create_publisher(JointState, "wheel_states", COMMAND_QOS)
    rpub = probe.node.create_publisher(Odometry, "reference", reference_qos(wire.REFERENCE_DEPTH))
    cpub = probe.node.create_publisher(Float64MultiArray, "motor_voltages", COMMAND_QOS)
    probe.spin_until(lambda: spub.get_subscription_count() >= 1
                     and rpub.get_subscription_count() >= 1
                     and cpub.get_subscription_count() >= 1, 20, "the attack links")
    return spub, rpub, cpub


def _epoch(probe) -> int:
    """The plant's epoch (plant/epoch, latched)."""
    from std_msgs.msg import Header

    from arnnedvsc_ros.nodes import wire
    from arnnedvsc_ros.nodes.base import LATCHED_QOS

    got: list = []
    sub = probe.node.create_subscription(Header, wire.EPOCH, got.append, LATCHED_QOS)
    probe.spin_until(lambda: bool(got), 10, "plant/epoch")
    probe.node.destroy_subscription(sub)
    return got[-1].stamp.sec * 1_000_000_000 + got[-1].stamp.nanosec


def _tracking_error(probe, last: int = 400) -> float:
    """RMS of v - v_d over the newest controller/state samples (computed ones)."""
    from arnnedvsc_ros.nodes import wire

    i_y, i_yd = wire.STATE_INDEX["y_v"], wire.STATE_INDEX["yd_v"]
    rows = [m.position for m in probe.got["controller/state"][-last:]]
    err = [r[i_y] - r[i_yd] for r in rows if math.isfinite(r[i_y] - r[i_yd])]
    if len(err) <= last // 2:  # mostly held or 0 V: not tracking
        return math.inf
    return math.sqrt(sum(e * e for e in err) / len(err))


def _newest_stamp(probe) -> int:
    st = probe.got["controller/state"][-1].header.stamp
    return st.sec * 1_000_000_000 + st.nanosec


def test_absurd_but_finite_inputs_are_dropped_and_never_poison_the_law(tmp_path):
    # lock-step: what the law computes does not depend on how loaded the machine is
    with running_system(tmp_path, mode="lockstep", duration=600.0) as (nodes, probe):
        spub, rpub, _ = _attack_publishers(probe)
        probe.spin(1.0)
        before = probe.fresh_diag(CTRL, ("dropped_states", "dropped_references", "errors",
                                         "computed"))
        now = _newest_stamp(probe)
        for i in range(5):   # 1e308 rad/s, on the grid: it turned the weights to NaN
            spub.publish(_state_msg(now + i * 2_500_000, [1e308, 1e308]))
        for i in range(10):  # a reference twist of 1e308: 0 V for the rest of the run before
            rpub.publish(_ref_msg(now + 50_000_000 + i * 2_500_000, 1e308, 1e308))
        # implausible, not only huge: 1000 rad/s is 60x the wheels' no-load speed
        spub.publish(_state_msg(now + 20_000_000, [1000.0, 0.0]))
        probe.spin_until(lambda: probe.diag_value(CTRL, "dropped_states")
                         == before["dropped_states"] + 6
                         and probe.diag_value(CTRL, "dropped_references")
                         == before["dropped_references"] + 10, 10, "the drops counted",
                         detail=lambda: f"before {before}, now {probe.diag.get(CTRL)}")
        probe.spin(3.0)
        assert probe.diag_value(CTRL, "errors") == before["errors"] == 0
        assert probe.diag_value(CTRL, "law_resets") == 0
        assert probe.diag_value(CTRL, "computed") > before["computed"] + 300
        assert _tracking_error(probe) < 0.05  # still tracking (clean runs: about 0.01 m/s)
        assert "control law failed" not in nodes.procs["controller"].output()


def test_stamps_that_do_not_fit_the_run_are_dropped_and_reset_nothing(tmp_path):
    from arnnedvsc_ros.nodes import wire

    with running_system(tmp_path) as (nodes, probe):
        spub, rpub, _ = _attack_publishers(probe)
        probe.spin(1.0)
        keys = ("misstamped_states", "misstamped_references", "old_states", "held", "zeroed",
                "interpolated", "runs", "law_resets")
        before = probe.fresh_diag(CTRL, keys)
        now = probe.node.get_clock().now().nanoseconds
        epoch = _epoch(probe)
        n_before = len(probe.got["controller/state"])

        def on_grid(ns):  # the forger knows the run's sample grid
            return wire.sample_stamp_ns(epoch, (ns - epoch) // 2_500_000, 0.0025)

        # one each: stamped 0, 10 s ago, 5 s ahead and 0.5 s ahead, with a state that asks
        # for full reverse (-24 V) if answered
        forged = (0, now - 10**10, on_grid(now + 5 * 10**9), on_grid(now + 5 * 10**8))
        for ns in forged:
            spub.publish(_state_msg(ns, [-100.0, -100.0]))
            probe.spin(0.05)
        # references of no sample of this run: stamped 0, long ago, and off the sample grid
        for ns in (0, now - 20 * 10**9, now - 10**9 + 1_234_567):
            rpub.publish(_ref_msg(ns, 0.5, 0.1))
        probe.spin_until(lambda: probe.diag_value(CTRL, "misstamped_states")
                         == before["misstamped_states"] + 4
                         and probe.diag_value(CTRL, "misstamped_references")
                         == before["misstamped_references"] + 3, 10, "the misstamped",
                         detail=lambda: f"{before} -> {probe.diag.get(CTRL)}")
        probe.spin(3.0)
        after = {k: probe.diag_value(CTRL, k) for k in keys}
        for k in ("runs", "law_resets", "interpolated"):
            assert after[k] == before[k], (k, before, after)
        # (a plant starved of CPU on a loaded machine may still cost a held sample or two)
        assert after["held"] + after["zeroed"] - before["held"] - before["zeroed"] < 10
        assert after["old_states"] - before["old_states"] < 10, (before, after)
        # the law was not reset: ||W2|| never went back to its initial value (about 0.45;
        # learnt, it is an order of magnitude smaller within a second)
        i_w2 = wire.STATE_INDEX["w2"]
        w2 = [m.position[i_w2] for m in probe.got["controller/state"][n_before:]]
        assert w2 and max(x for x in w2 if math.isfinite(x)) < 0.3, max(w2)
        # and none of them was answered: an answer at a forged stamp (the run reaches the
        # future ones) is to the plant's own state, not to the forged -8 m/s
        i_y = wire.STATE_INDEX["y_v"]
        at_forged = [m.position[i_y] for m in probe.got["controller/state"][n_before:]
                     if m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec in forged]
        assert all(not y < -1.0 for y in at_forged), at_forged
        out = nodes.procs["controller"].output()
        assert "new run" not in out and "stamped in the future" in out


def test_a_new_plant_epoch_is_a_new_run_for_the_controller(tmp_path):
    with running_system(tmp_path) as (nodes, probe):
        nodes.kill("plant_simulator")
        # the controller's diagnostics come once a second: wait for one (the loop may have
        # run its 400 commands before the first), then it has seen no new run yet
        runs = probe.fresh_diag(CTRL, ("runs",), timeout=10)["runs"]
        assert runs == 0
        # a restarted plant publishes a new epoch: that, not any one state, starts a run
        nodes.start("plant_simulator", sets={"timing.mode": "realtime",
                                             "sim.duration": "120.0"}, namespace=NS)
        probe.spin_until(lambda: probe.diag_value(CTRL, "runs") == 1, 30, "the new run seen")
        probe.spin_until(lambda: probe.diag_value(PLANT, "commands") > 400, 30,
                         "the new run tracking")
        assert "a new run of the plant" in nodes.procs["controller"].output()


def test_one_misstamped_message_cannot_deadlock_lockstep(tmp_path):
    with running_system(tmp_path, mode="lockstep", duration=600.0) as (_nodes, probe):
        spub, rpub, _ = _attack_publishers(probe)
        probe.spin(0.5)
        now = _newest_stamp(probe)
        # a state 1 s (400 samples) ahead, on the grid: answered, it made every real state
        # after it "old" and the plant waited for ever; a reference 1000 s ahead cleared the
        # buffer the waiting state needed. Ahead of the newest state the probe has seen, by
        # more than a loaded machine lets the run get past that (then it would be old, not
        # misstamped); sent again until one is counted, as the first can come before the
        # controller's reader has matched the probe's writer (volatile: it is lost)
        sent = [0]

        def sent_and_counted() -> bool:
            if probe.diag_value(CTRL, "misstamped_states") >= 1:
                return True
            spub.publish(_state_msg(_newest_stamp(probe) + 10**9, [1.0, 1.0]))
            sent[0] += 1
            probe.spin(0.5)
            return False

        rpub.publish(_ref_msg(now + 1000 * 10**9, 0.5, 0.1))
        probe.spin_until(sent_and_counted, 20, "the misstamped state counted")
        probe.spin_until(lambda: probe.diag_value(CTRL, "misstamped_references") >= 1, 10,
                         "the misstamped reference counted")
        steps = probe.diag_value(PLANT, "steps")
        probe.spin_until(lambda: probe.diag_value(PLANT, "steps") > steps + 2000, 30,
                         "the clock moving on")
        # answered, the forged state would have made every real state after it old (thousands);
        # a resend the run had already passed when it came (the counts lag up to 1 s behind
        # the sends) is old itself, and at most those are
        assert probe.diag_value(CTRL, "old_states") <= sent[0] - 1


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as f:
            for c in f.read().split():
                out += [int(c), *_children(int(c))]
    return out


def _cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            return f.read().replace("\0", " ")
    except OSError:
        return ""


def test_runner_reports_a_stalled_lockstep_clock_naming_what_it_waits_for(tmp_path):
    import signal
    import subprocess
    import sys

    from ros_helpers import CONFIG, REPO, Probe, ros_domain
    from sensor_msgs.msg import JointState

    with ros_domain(tmp_path) as env:
        env = dict(env, PYTHONPATH=f"{REPO}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
        probe = Probe()
        probe.collect(JointState, "/wheel_states")
        proc = subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                                 str(CONFIG), "--mode", "lockstep", "--duration", "600",
                                 "--quiet"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env, cwd=REPO, start_new_session=True)
        stopped: list[int] = []
        try:
            # stop the controller once the clock runs (a fixed wait could fall before the
            # plant's start under load: the run then fails on its start timeout instead)
            probe.spin_until(lambda: len(probe.got["/wheel_states"]) >= 400
                             or proc.poll() is not None, 120, "the lock-step clock to run")
            assert proc.poll() is None, proc.communicate()[1]
            ctrl = next((c for c in _children(proc.pid)
                         if "arnnedvsc_ros.nodes.controller" in _cmdline(c)), None)
            assert ctrl is not None, "no controller process"
            os.kill(ctrl, signal.SIGSTOP)  # the controller stops answering: the clock stalls
            stopped.append(ctrl)
            t0 = time.monotonic()
            _out, err = proc.communicate(timeout=60)
            waited = time.monotonic() - t0
            assert proc.returncode not in (0, None), err
            assert "the simulated clock stalled at t = " in err, err
            assert "waits for the controller's motor_voltages answer" in err, err
            assert waited < 20.0, waited
            assert "Traceback" not in err, err
        finally:
            probe.close()
            for pid in stopped:
                try:
                    os.kill(pid, signal.SIGCONT)
                except ProcessLookupError:
                    pass
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def test_a_flood_is_counted_with_what_the_transport_lost_and_tracking_recovers(tmp_path):
    n = 10_000
    with running_system(tmp_path) as (_nodes, probe):
        spub, rpub, cpub = _attack_publishers(probe)
        probe.spin(1.0)
        keys = ("misstamped_states", "lost_states", "misstamped_references", "lost_references")
        before = probe.fresh_diag(CTRL, keys)
        dropped = probe.diag_value(PLANT, "dropped_commands")
        # a loaded machine tracks worse in real time: recovery is to the error before
        clean = max(0.05, 2.0 * _tracking_error(probe, 200))
        for i in range(n):  # as fast as rclpy publishes: states and references of no run,
            spub.publish(_state_msg(0, [0.0, 0.0]))  # NaN commands
            rpub.publish(_ref_msg(0, 0.0, 0.0))
            cpub.publish(_cmd([math.nan, 0.0]))
            if i % 200 == 0:
                probe.spin(0.0)

        def counted(kind: str) -> float:
            return sum(probe.diag_value(CTRL, k) - before[k] for k in keys if kind in k)

        # every forged message is either taken and counted or reported lost by the
        # middleware (the surplus: the plant's and the trajectory's own messages it lost)
        probe.spin_until(lambda: counted("states") >= n and counted("references") >= n, 30,
                         "every forged message accounted for")
        assert probe.diag_value(CTRL, "misstamped_states") - before["misstamped_states"] <= n
        assert probe.diag_value(PLANT, "dropped_commands") - dropped <= n
        # and the loop tracks again as before the flood
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            probe.spin(1.0)
            if _tracking_error(probe, 200) < clean:
                break
        assert _tracking_error(probe, 200) < clean


def test_a_poisoned_law_is_reset_said_and_resumes(capfd):
    """The last line of defence, inside the real controller node: no input within the bounds
    poisons the law (the tests above), so poison its weights the way a 1e308 velocity did."""
    import numpy as np
    import rclpy
    from ros_helpers import CONFIG

    from arnnedvsc_ros.nodes.controller import Controller

    # the node's own (default) context, in this process, with a private domain
    rclpy.init(args=["--ros-args", "--params-file", str(CONFIG), "-p", "timing.mode:=lockstep"],
               domain_id=fresh_domain())
    node = None
    try:
        node = Controller()
        h_ns = 2_500_000
        from rclpy.serialization import serialize_message

        for k in range(400):  # the reference as it arrives: serialized Odometry
            node._add_reference(serialize_message(_ref_msg(k * h_ns, 0.5, 0.1)))
        k = 0

        def step():
            nonlocal k
            node._on_state(serialize_message(_state_msg(k * h_ns, [1.0, 1.0])))
            k += 1

        for _ in range(20):
            step()
        assert node.computed == 20 and node.law_resets == 0
        assert not np.array_equal(node.law.rnn.W2, node.law.rnn._w2_init)  # it has learnt
        node.law.rnn.W2[:] = np.nan  # what wheel_states of 1e308 rad/s did to the weights
        step()
        assert node.law_resets == 1 and node.zeroed == 1
        assert list(node.u) == [0.0, 0.0]
        assert np.array_equal(node.law.rnn.W2, node.law.rnn._w2_init)  # from rest again
        for _ in range(20):
            step()
        assert node.computed == 40 and node.law_resets == 1  # resumed
        assert np.all(np.isfinite(node.law.rnn.W2)) and np.any(node.u != 0.0)
        assert "law reset" in capfd.readouterr().err
        # and /diagnostics says so, as a real subscriber receives it
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        from rclpy.executors import SingleThreadedExecutor

        got: list = []
        listener = rclpy.create_node("diag_listener")
        listener.create_subscription(DiagnosticArray, "/diagnostics", got.append, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(listener)
        end = time.monotonic() + 10.0
        while not got and time.monotonic() < end:
            node._diagnostics()
            executor.spin_once(timeout_sec=0.1)
        executor.shutdown()
        listener.destroy_node()
        assert got, "no /diagnostics"
        st = got[-1].status[0]
        assert st.level == DiagnosticStatus.WARN and "law reset 1x" in st.message, st
        assert {kv.key: kv.value for kv in st.values}["law_resets"] == "1"
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def test_skipped_states_are_stepped_through_so_the_law_stays_on_the_grid(tmp_path):
    """Real time, states queued behind a busy callback: only the newest is answered, but the
    law steps through the skipped ones first. Bursts of states make the controller skip; the
    answer to each burst's newest state equals an offline robot loop stepped through every
    state in order (a loop stepped once per burst gives another voltage)."""
    import numpy as np
    from nav_msgs.msg import Odometry
    from ros_helpers import REPO
    from sensor_msgs.msg import JointState

    from arnnedvsc_ros import factory, params, topics
    from arnnedvsc_ros.nodes import wire

    preset = REPO / "config" / "dmr_robot.yaml"
    # hold recovery off: a gap of over plant.command_timeout between two answers (bursts that
    # queue together on a loaded machine) is a hold, coasted through, not stepped
    off = {"timing.compute_delay": 1, "controller.hold_recovery": False}
    values = params.load(preset, off)  # what a real-time node uses
    h, geom = values["sample_time"], (values["dmr.wheel_radius"], values["dmr.wheel_separation"])
    n_states, burst = 240, 6
    ref = [(min(1.0, 0.5 * k * h) + 0.3, 0.2 + 0.1 * k * h) for k in range(n_states + 8)]
    meas = [np.array([0.95 * v + 0.01 * math.sin(0.3 * k), 1.02 * w])
            for k, (v, w) in enumerate(ref[:n_states])]
    with nodes_and_probe(tmp_path) as (nodes, probe):
        nodes.start("controller", params_file=preset,
                    sets={"timing.compute_delay": "1", "controller.hold_recovery": "false"})
        spub, rpub = _feed_controller(probe)
        t0 = probe.node.get_clock().now().nanoseconds - 5_000_000_000
        stamp = [t0 + k * round(h * 1e9) for k in range(len(ref))]
        # the reference first, in bursts, each taken before the next: the publisher keeps
        # REFERENCE_DEPTH (64), and beside a CPU hog two bursts sent 50 ms apart outran the
        # controller (lost_references 31, then a skipped state found no reference to step on).
        # The states only once it holds every reference: it takes wheel_states first.
        for i in range(0, len(ref), 32):
            sent = min(i + 32, len(ref))
            for k in range(i, sent):
                m = Odometry()
                m.header.stamp.sec, m.header.stamp.nanosec = wire.split_ns(stamp[k])
                m.twist.twist.linear.x, m.twist.twist.angular.z = ref[k]
                rpub.publish(m)
            probe.spin_until(lambda n=sent: probe.diag_value(
                "/controller", "reference_samples") >= n, 30, "the references taken",
                lambda: probe.diag.get("/controller"))

        def state(k):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = wire.split_ns(stamp[k])
            m.name = list(wire.JOINTS)
            m.velocity = [float(x) for x in topics.wheel_rates(meas[k], *geom)]
            return m

        newest = []
        for i in range(0, n_states, burst):
            for k in range(i, min(i + burst, n_states)):  # back to back: they queue up
                spub.publish(state(k))
            newest.append(min(i + burst, n_states) - 1)
            label = topics.answer_label(stamp[newest[-1]])
            probe.spin_until(lambda lb=label: any(
                c.layout.dim and c.layout.dim[0].label == lb
                for c in probe.got["motor_voltages"]), 10, "the burst's answer")
        name = "/controller"
        probe.spin_until(lambda: probe.diag_value(name, "computed") >= len(newest), 5,
                         "the diagnostics")
        skipped = probe.diag_value(name, "skipped_states")
        caught = probe.diag_value(name, "caught_up")
        answers = {c.layout.dim[0].label: np.array(c.data) for c in probe.got["motor_voltages"]
                   if c.layout.dim}
    assert skipped >= 1, "no burst queued up: the test did not exercise skipping"
    assert caught == skipped
    law = factory.build_controller(values)
    offs = law.sample_offsets()
    want = {}
    for k in range(n_states):
        # the node's y: the body rates of the wheel rates it was sent
        left, right = topics.wheel_rates(meas[k], *geom)
        y = np.array(topics.body_rates(float(left), float(right), *geom))
        u = law.step(y, np.array(ref[k:k + offs + 1])).u
        want[topics.answer_label(stamp[k])] = topics.wire_order(u)  # REP-103 on the wire
    for k in newest:
        lb = topics.answer_label(stamp[k])
        np.testing.assert_allclose(answers[lb], want[lb], rtol=0, atol=1e-9)
