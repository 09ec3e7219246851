"""Parameters of the real nodes: start-up rejection, live rejection and live acceptance."""

from __future__ import annotations

import subprocess
import sys

import pytest
from ros_helpers import CONFIG, REPO, Nodes, Probe, needs_ros, ros_domain, ros_env

pytestmark = needs_ros


@pytest.mark.parametrize(("node", "setting", "name"), [
    ("controller", "arnn.ns2:=0.0001", "arnn.ns2"),        # a rule between parameters
    ("controller", "dvsc.alpha:=1.5", "dvsc.alpha"),       # out of its range
    ("plant_simulator", "plant.supply_voltage:=-3.0", "plant.supply_voltage"),
    ("trajectory", "reference.shape:=square", "reference.shape"),
])
def test_bad_parameter_refuses_to_start(tmp_path, node, setting, name):
    env = ros_env(50, tmp_path)
    r = subprocess.run([sys.executable, "-m", f"arnnedvsc_ros.nodes.{node}", "--ros-args",
                        "--params-file", str(CONFIG), "-p", setting],
                       capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2, r.stderr
    assert name in r.stderr and "invalid parameters" in r.stderr, r.stderr


def test_run_with_bad_config_exits_with_the_nodes_message(tmp_path):
    env = ros_env(51, tmp_path)
    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                        str(CONFIG), "--set", "arnn.ns1=0.5", "--duration", "1", "--quiet"],
                       capture_output=True, text=True, timeout=90, env=env, cwd=REPO)
    assert r.returncode != 0
    assert "arnn.ns2" in r.stderr and "controller" in r.stderr, r.stderr


def _set(probe: Probe, node: str, **values):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = probe.node.create_client(SetParameters, f"/{node}/set_parameters")
    probe.spin_until(lambda: client.service_is_ready(), 30, "set_parameters service")
    req = SetParameters.Request()
    req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    fut = client.call_async(req)
    probe.spin_until(fut.done, 10, "set_parameters reply")
    return fut.result().results


def _get(probe: Probe, node: str, name: str):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    client = probe.node.create_client(GetParameters, f"/{node}/get_parameters")
    probe.spin_until(lambda: client.service_is_ready(), 30, "get_parameters service")
    fut = client.call_async(GetParameters.Request(names=[name]))
    probe.spin_until(fut.done, 10, "get_parameters reply")
    return parameter_value_to_python(fut.result().values[0])


def test_live_changes_are_validated_against_the_whole_law(tmp_path):
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            ctrl = nodes.start("controller")
            probe = Probe()
            # below S* (about 0.02): n_s1 > n_s2 > S* is broken -> rejected with the reason
            (res,) = _set(probe, "controller", **{"arnn.ns2": 0.001})
            assert not res.successful
            assert "arnn.ns2" in res.reason and "S*" in res.reason
            assert _get(probe, "controller", "arnn.ns2") == pytest.approx(0.9)
            # a read-only (structural) parameter cannot change at all
            (res,) = _set(probe, "controller", **{"arnn.neurons": 12})
            assert not res.successful
            # a valid change is applied
            results = _set(probe, "controller", **{"dvsc.c3": 300.0, "arnn.ns2": 0.8})
            assert all(r.successful for r in results), [r.reason for r in results]
            assert _get(probe, "controller", "dvsc.c3") == pytest.approx(300.0)
            assert _get(probe, "controller", "arnn.ns2") == pytest.approx(0.8)
            assert ctrl.poll() is None, ctrl.output()
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()
