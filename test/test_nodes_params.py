"""Parameters of the real nodes: start-up rejection, live rejection and live acceptance."""

from __future__ import annotations

import os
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
    # finite but absurd: refused by their bounds, not an OverflowError in a timer
    ("controller", "controller.input_timeout:=1e300", "controller.input_timeout"),
    ("plant_simulator", "plant.command_timeout:=1e300", "plant.command_timeout"),
    ("controller", "controller.voltage_limit:=1e308", "controller.voltage_limit"),
    ("controller", "controller.voltage_limit:=2e6", "controller.voltage_limit"),
    ("plant_simulator", "plant.noise_std:=[1.0e308,0.0]", "plant.noise_std"),
    # the type rule sim applies too (test_params): no double for an integer, no quoted number
    ("plant_simulator", "plant.substeps:=25.0", "plant.substeps"),
    # every node validates the whole set: the plant refuses the controller's bad value
    ("plant_simulator", "arnn.ns2:=0.0001", "arnn.ns2"),
])
def test_bad_parameter_refuses_to_start(tmp_path, node, setting, name):
    env = ros_env(50, tmp_path)
    r = subprocess.run([sys.executable, "-m", f"arnnedvsc_ros.nodes.{node}", "--ros-args",
                        "--params-file", str(CONFIG), "-p", setting],
                       capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2, r.stderr
    assert name in r.stderr and "invalid parameters" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr, r.stderr


def test_quoted_number_in_a_preset_refuses_to_start(tmp_path):
    preset = tmp_path / "quoted.yaml"
    preset.write_text(CONFIG.read_text().replace("c3: 400.0", "c3: '400.0'"))
    assert "c3: '400.0'" in preset.read_text()
    env = ros_env(53, tmp_path)
    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.nodes.controller", "--ros-args",
                        "--params-file", str(preset)],
                       capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2, r.stderr
    assert "'dvsc.c3' = '400.0': must be of type double" in r.stderr, r.stderr


def test_run_with_bad_config_exits_with_the_nodes_message(tmp_path):
    env = ros_env(51, tmp_path)
    r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                        str(CONFIG), "--set", "arnn.ns1=0.5", "--duration", "1", "--quiet"],
                       capture_output=True, text=True, timeout=90, env=env, cwd=REPO)
    assert r.returncode != 0
    assert "arnn.ns2" in r.stderr and "controller" in r.stderr, r.stderr


def _call(probe: Probe, srv_type, node: str, service: str, request):
    """One call of a node's parameter service (``node``: a name, or a full /ns/name)."""
    path = node if node.startswith("/") else f"/{node}"
    client = probe.node.create_client(srv_type, f"{path}/{service}")
    probe.spin_until(lambda: client.service_is_ready(), 30, f"{path}/{service}")
    fut = client.call_async(request)
    probe.spin_until(fut.done, 10, f"{service} reply")
    return fut.result()


def _msgs(values: dict) -> list:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]


def _set(probe: Probe, node: str, **values):
    from rcl_interfaces.srv import SetParameters

    return _call(probe, SetParameters, node, "set_parameters",
                 SetParameters.Request(parameters=_msgs(values))).results


def _get(probe: Probe, node: str, name: str):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    res = _call(probe, GetParameters, node, "get_parameters", GetParameters.Request(names=[name]))
    return parameter_value_to_python(res.values[0])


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


def test_sim_and_run_take_one_decision_on_a_double_for_an_integer(tmp_path):
    env = ros_env(52, tmp_path)
    for cmd in (["sim", "--out", str(tmp_path / "sim")],
                ["run", "--duration", "1", "--quiet", "--out", str(tmp_path / "run")]):
        r = subprocess.run([sys.executable, "-m", "arnnedvsc_ros.cli", *cmd, "--config",
                            str(CONFIG), "--set", "plant.substeps=25.0"],
                           capture_output=True, text=True, timeout=120, env=env, cwd=REPO)
        assert r.returncode != 0, r.stderr
        assert "'plant.substeps' = 25.0: must be of type integer" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr, r.stderr


def _set_atomically(probe: Probe, node: str, **values):
    from rcl_interfaces.srv import SetParametersAtomically

    return _call(probe, SetParametersAtomically, node, "set_parameters_atomically",
                 SetParametersAtomically.Request(parameters=_msgs(values))).result


def _names(probe: Probe, node: str) -> set[str]:
    from rcl_interfaces.srv import ListParameters

    return set(_call(probe, ListParameters, node, "list_parameters",
                     ListParameters.Request()).result.names)


def _dump(probe: Probe, node: str) -> dict:
    """What ``ros2 param dump`` writes: every parameter of the node and its value."""
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python

    names = sorted(_names(probe, node))
    res = _call(probe, GetParameters, node, "get_parameters", GetParameters.Request(names=names))
    vals = [parameter_value_to_python(v) for v in res.values]
    return {n: (list(v) if hasattr(v, "tolist") or isinstance(v, list) else v)
            for n, v in zip(names, vals, strict=True)}


# (name, value, what the refusal must say): each sent to the running nodes
CONTROLLER_ATTACKS = [
    ("", 1.0, "parameter '': the empty name"),
    ("no.such.parameter", 1.0, "parameter 'no.such.parameter': unknown"),
    ("pi.kp", 1.0, "parameter 'pi.kp': not used by this node"),
    ("reference.radius", 5.0, "parameter 'reference.radius': not used by this node"),
    ("dvsc.c1", "big", "parameter 'dvsc.c1' = 'big': must be of type double"),
    ("controller.voltage_limit", 1e308, "parameter 'controller.voltage_limit' = 1e+308"),
    ("controller.input_timeout", 1e300, "parameter 'controller.input_timeout' = 1e+300"),
    ("arnn.bias", 1e308, "parameter 'arnn.bias' = 1e+308"),
    ("arnn.ns1", 0.5, "parameter 'arnn.ns1' = 0.5: n_s1 > n_s2 > S* is required"),
    ("arnn.neurons", 12, "parameter 'arnn.neurons' = 12: read-only"),
    ("use_sim_time", "yes", ""),  # rclpy's own refusal (a type error): counted too
]


def test_hostile_live_parameters_are_refused_by_name_and_counted(tmp_path):
    with ros_domain(tmp_path) as env:
        nodes = Nodes(tmp_path, env)
        probe = None
        try:
            # a namespace of our own: another session may have drawn the same domain
            ns = f"/hostile{os.getpid()}"
            c, p = f"{ns}/controller", f"{ns}/plant_simulator"
            ctrl = nodes.start("controller", namespace=ns)
            plant = nodes.start("plant_simulator", namespace=ns,
                                sets={"plant.wait_for_peers": "false", "sim.duration": "600.0"})
            probe = Probe()
            probe.watch_diagnostics()
            # each node declares only what it uses
            names = _names(probe, c)
            assert "dvsc.c1" in names and "arnn.eta" in names
            assert not any(n.startswith(("pi.", "reference.", "scenario.")) for n in names)
            assert not any(n.startswith("reference.") for n in _names(probe, p))
            for name, value, said in CONTROLLER_ATTACKS:
                (res,) = _set(probe, c, **{name: value})
                assert not res.successful, name
                assert said in res.reason, (name, res.reason)
            (res,) = _set(probe, c, **{"arnn.ns2": 0.001})
            assert not res.successful and "(with arnn.ns1 = 1.0" in res.reason, res.reason
            assert "" not in _names(probe, c)
            # an integer for a double is that double, live as at start-up
            (res,) = _set(probe, c, **{"dvsc.c1": 1})
            assert res.successful, res.reason
            got = _get(probe, c, "dvsc.c1")
            assert got == 1.0 and isinstance(got, float)
            # ros2 param load of a ros2 param dump: the unchanged read-only values pass
            dump = _dump(probe, c)
            results = _set(probe, c, **dump)
            assert all(r.successful for r in results), [r.reason for r in results
                                                        if not r.successful]
            assert _set_atomically(probe, c, **dump).successful
            # the plant: the same guards and the same counter
            (res,) = _set(probe, p, **{"plant.command_timeout": 1e300})
            assert not res.successful and "plant.command_timeout" in res.reason
            (res,) = _set(probe, p, **{"plant.noise_std": [1e308, 0.0]})
            assert not res.successful and "plant.noise_std" in res.reason
            refused = len(CONTROLLER_ATTACKS) + 1
            # the whole count at once: a controller report sent between its last refusal
            # and the accepted change has every refusal and no acceptance
            probe.spin_until(
                lambda: probe.diag_value(c, "rejected_parameter_changes") == refused
                and probe.diag_value(c, "accepted_parameter_changes") >= 1
                and probe.diag_value(p, "rejected_parameter_changes") == 2,
                10, f"{refused} and 2 refusals and an acceptance counted",
                lambda: (probe.diag.get(c), probe.diag.get(p)))
            assert ctrl.poll() is None, ctrl.output()
            assert plant.poll() is None, plant.output()
            assert "Traceback" not in ctrl.output() + plant.output()
        finally:
            if probe is not None:
                probe.close()
            nodes.stop()
