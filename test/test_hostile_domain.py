"""A stranger on the domain: it cannot end or restart a run unnoticed, its motor commands are
counted, and its parameter floods cannot flood the log.

Real node processes over DDS; the stranger is an rclpy node of its own in this process,
in the run's namespace, publishing what the issue's attacker published.
"""

from __future__ import annotations

import os
import threading

import numpy as np
from ros_helpers import CONFIG, Nodes, Probe, needs_ros, ros_domain

from arnnedvsc_ros import params

pytestmark = needs_ros


class Stranger:
    """Publishes a rogue ``plant/finished`` (latched, as the plant's), ``plant/epoch`` every
    0.1 s and, if asked, ``motor_voltages`` [12, -12] at 100 Hz once the controller answers,
    until stopped."""

    def __init__(self, namespace: str, voltages: bool) -> None:
        self.ns, self.voltages = namespace, voltages
        self.stop = threading.Event()
        self.sent = {"epoch": 0, "finished": 0, "voltages": 0}
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        from std_msgs.msg import Float64MultiArray, Header

        from arnnedvsc_ros.nodes.base import LATCHED_QOS, publisher
        from arnnedvsc_ros.nodes.wire import EPOCH, MOTOR_VOLTAGES, PLANT_FINISHED

        probe = Probe(self.ns)
        try:
            node = probe.node
            fin = publisher(node, Header, PLANT_FINISHED, LATCHED_QOS)
            epoch = publisher(node, Header, EPOCH, LATCHED_QOS)
            # motor commands once the controller has answered (before its first answer it
            # refuses to run beside a second publisher on motor_voltages, and rightly so)
            running: list = []
            if self.voltages:
                from sensor_msgs.msg import JointState

                from arnnedvsc_ros.nodes.wire import CONTROLLER_STATE

                node.create_subscription(JointState, CONTROLLER_STATE, running.append, 10)
            cmd = None
            fin.publish(Header(frame_id="finished"))
            self.sent["finished"] += 1
            k = 0
            while not self.stop.is_set():
                if k % 10 == 0:
                    h = Header(frame_id="odom")
                    h.stamp.sec = 1000 + k
                    epoch.publish(h)
                    self.sent["epoch"] += 1
                if cmd is None and running:
                    cmd = publisher(node, Float64MultiArray, MOTOR_VOLTAGES, 10)
                if cmd is not None:
                    cmd.publish(Float64MultiArray(data=[12.0, -12.0]))
                    self.sent["voltages"] += 1
                k += 1
                probe.spin(0.01)
        finally:
            probe.close()

    def __enter__(self) -> Stranger:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop.set()
        self.thread.join(timeout=10)


def _ns(tmp_path) -> str:
    return f"hostile{os.getpid()}_{sum(map(ord, tmp_path.name))}"


def test_a_stranger_cannot_end_or_restart_a_lockstep_run(tmp_path) -> None:
    """Its finished and epochs are ignored and counted; the run is the offline run, exactly."""
    from arnnedvsc_ros.offline import run_set
    from arnnedvsc_ros.runner.system import run_system

    duration = 2.0
    ns = _ns(tmp_path)
    with ros_domain(tmp_path), Stranger(ns, voltages=False) as rogue:
        res = run_system(CONFIG, {}, mode="lockstep", duration=duration, namespace=ns,
                         out=tmp_path / "out", progress=False)
    assert rogue.sent["epoch"] >= 2 and rogue.sent["finished"] == 1
    m = res.metrics
    assert m["controller_foreign_finished"] >= 1, res.controller_diag
    assert m["controller_foreign_epochs"] >= 1, res.controller_diag
    assert f"/{ns}/test_probe" in res.controller_diag["foreign_plant_publishers"]
    assert m["shared_commands"] == 0  # the stranger never published motor commands
    off = run_set(params.load(CONFIG, {"sim.duration": duration})).trace
    assert int(m["steps"]) == len(off.t)
    for key in ("y", "u", "s_norm"):  # tracking as without the stranger, to the last bit
        assert np.max(np.abs(getattr(off, key) - res.trace[key])) <= 1e-9, key


def test_a_strangers_motor_commands_are_counted_and_the_run_still_ends(tmp_path) -> None:
    from arnnedvsc_ros.runner.system import run_system

    ns = _ns(tmp_path)
    with ros_domain(tmp_path), Stranger(ns, voltages=True) as rogue:
        res = run_system(CONFIG, {}, mode="realtime", duration=3.0, namespace=ns,
                         out=tmp_path / "out", progress=False)
    assert rogue.sent["voltages"] > 50
    m = res.metrics
    assert m["steps"] == round(3.0 / 0.0025) and np.isfinite(m["rms_v"])
    assert 0 < m["shared_commands"] <= m["plant_commands"], res.plant_diag
    assert int(res.plant_diag["command_publishers"]) >= 1  # the graph at the very end
    assert f"/{ns}/test_probe" in res.plant_diag["foreign_command_publishers"]
    assert m["controller_foreign_finished"] >= 1
    assert (tmp_path / "out" / "metrics.json").exists()


def test_a_flood_of_huge_rejected_values_keeps_the_log_short(tmp_path) -> None:
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    from arnnedvsc_ros.nodes.ros_params import REJECTIONS_PER_WINDOW

    huge = "x" * (1 << 20)
    tries = 3 * REJECTIONS_PER_WINDOW
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            ns = f"/{_ns(tmp_path)}"
            ctrl = nodes.start("controller", namespace=ns)
            probe = Probe()
            probe.watch_diagnostics()
            client = probe.node.create_client(SetParameters, f"{ns}/controller/set_parameters")
            probe.spin_until(client.service_is_ready, 30, "set_parameters")
            for i in range(tries):
                name = "dvsc.c1" if i % 2 else huge  # a huge value, or a huge name
                value = huge if i % 2 else 1.0
                req = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                        .to_parameter_msg()])
                fut = client.call_async(req)
                probe.spin_until(fut.done, 20, "set_parameters reply")
                (res,) = fut.result().results
                assert not res.successful and len(res.reason) <= 300, len(res.reason)
            probe.spin_until(lambda: probe.diag_value(f"{ns}/controller",
                                                      "rejected_parameter_changes") == tries,
                             15, f"{tries} refusals counted")
            log = ctrl.output()
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()
    lines = [ln for ln in log.splitlines() if "rejected parameter change" in ln]
    assert lines and all(len(ln) <= 300 for ln in lines), max(map(len, lines))
    # the flood came within a window or two: most refusals were counted, not logged
    assert len(lines) <= 2 * REJECTIONS_PER_WINDOW < tries, len(lines)
    assert len(log) < 20_000, len(log)
    if len(lines) > REJECTIONS_PER_WINDOW:
        assert "more not logged" in lines[REJECTIONS_PER_WINDOW]



def test_a_burst_of_strangers_epochs_cannot_push_out_the_plants_one(tmp_path) -> None:
    """The plant publishes its epoch once; a stranger's 30 epochs follow at once, before the
    node takes any: the node still gets the plant's (the readers keep 100, not the newest
    one), and counts the 30."""
    import time

    from std_msgs.msg import Header

    from arnnedvsc_ros.nodes.base import GUARD_QOS, LATCHED_QOS, guard_of, publisher
    from arnnedvsc_ros.nodes.wire import EPOCH

    ns = _ns(tmp_path)
    with ros_domain(tmp_path):
        src, dst = Probe(ns), Probe(ns)
        try:
            got: list[Header] = []
            guard = guard_of(dst.node)
            guard.on_epoch(got.append)
            # two writers, as a plant and a stranger are; the stranger's keeps all it sends
            # (a reliable writer of depth 1 may replace a sample not yet delivered)
            plant = publisher(src.node, Header, EPOCH, LATCHED_QOS)
            stranger = publisher(src.node, Header, EPOCH, GUARD_QOS)
            dst.spin_until(lambda: plant.get_subscription_count() >= 1
                           and stranger.get_subscription_count() >= 1, 30, "the node's reader")
            real = Header(frame_id=f"/{ns}/plant_simulator run 0123456789abcdef")
            real.stamp.sec = 42
            plant.publish(real)
            for k in range(30):
                h = Header(frame_id="odom")
                h.stamp.sec = 1000 + k
                stranger.publish(h)
            time.sleep(1.0)  # delivered into the node's queue; the node takes none yet
            dst.spin_until(lambda: guard.foreign_epochs == 30, 30, "the 30 foreign epochs",
                           lambda: (guard.foreign_epochs, [m.stamp.sec for m in got]))
            assert [m.stamp.sec for m in got] == [42]
        finally:
            src.close()
            dst.close()
