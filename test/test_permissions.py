"""docs/ros.md's SROS2 table and start commands and config/sros2/policy.xml are what the
nodes really create, for every node the package ships."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from ros_helpers import REPO, needs_ros, process_env

from arnnedvsc_ros.nodes import permissions as perm


def _scripts_by_regex() -> set[str]:
    """A second reader of setup.py: the console scripts whose entry is a node module."""
    text = (REPO / "setup.py").read_text()
    return set(re.findall(r'"(\w+)\s*=\s*arnnedvsc_ros\.nodes\.\w+:main"', text))


def test_every_shipped_node_is_built_by_a_variant() -> None:
    shipped = perm.shipped_nodes()
    # the real-robot nodes too (issue 23: they were once left out)
    assert {"plant_simulator", "controller", "robot_controller", "command_watchdog",
            "fake_robot", "odometry", "recorder", "trajectory"} <= set(shipped)
    assert set(shipped) == _scripts_by_regex()
    assert perm.unbuilt(shipped) == []
    assert {n for v in perm.VARIANTS for n in v.nodes} <= set(shipped)


def test_a_node_in_no_variant_is_named(tmp_path) -> None:
    setup = tmp_path / "setup.py"
    setup.write_text((REPO / "setup.py").read_text().replace(
        '"console_scripts": [',
        '"console_scripts": [\n            "lidar = arnnedvsc_ros.nodes.lidar:main",'))
    shipped = perm.shipped_nodes(setup)
    assert "lidar" in shipped and "arnnedvsc" not in shipped  # the CLI is no node
    assert perm.unbuilt(shipped) == ["lidar"]


@needs_ros
def test_the_permissions_match_the_nodes(tmp_path) -> None:
    code = ("import json, sys\n"
            "from arnnedvsc_ros.nodes import permissions as p\n"
            "eps = p.endpoints()\n"
            "json.dump({'md': p.markdown(eps), 'xml': p.policy(eps),\n"
            "           'run': p.start_commands(eps),\n"
            "           'eps': {n: {k: sorted(v) for k, v in e.items()} for n, e in eps.items()}},"
            " sys.stdout)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=process_env(tmp_path), cwd=REPO, timeout=180)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    doc = (REPO / "docs" / "ros.md").read_text()
    _, table, _ = perm.between(doc, perm.BEGIN, perm.END)
    _, commands, _ = perm.between(doc, perm.RUN_BEGIN, perm.RUN_END)
    stale = "run python -m arnnedvsc_ros.nodes.permissions --write"
    assert table == got["md"], stale
    assert commands == got["run"], stale
    assert perm.POLICY.read_text() == got["xml"], stale
    eps = got["eps"]
    assert set(eps) == _scripts_by_regex()  # every shipped node has its permissions
    # the design's edges are there: plant -> controller -> plant, trajectory -> controller
    assert "wheel_states" in eps["plant_simulator"]["publish"]
    assert "wheel_states" in eps["controller"]["subscribe"]
    assert "motor_voltages" in eps["controller"]["publish"]
    assert "motor_voltages" in eps["plant_simulator"]["subscribe"]
    assert "reference" in eps["trajectory"]["publish"] and "reference" in \
        eps["controller"]["subscribe"]
    # the hardware mode (docs/real-robot.md, config/robot_hardware.yaml's topics): joint
    # states in, forward-controller commands out, guarded by the watchdog; no plant/finished
    robot, dog, fake, odo = (eps[n] for n in ("robot_controller", "command_watchdog",
                                              "fake_robot", "odometry"))
    assert {"/joint_states", "cmd_vel"} <= set(robot["subscribe"])
    assert {"/wheel_controller/commands", "limited_cmd_vel"} <= set(robot["publish"])
    assert not {"plant/finished", "plant/epoch"} & set(robot["subscribe"])
    assert "/wheel_controller/commands" in dog["publish"] and \
        "/wheel_controller/commands" in dog["subscribe"]
    assert "/joint_states" in fake["publish"] and "/wheel_controller/commands" in \
        fake["subscribe"]
    # every mode of a node counts: /tf only with enable_odom_tf, limited_cmd_vel only open loop
    assert "/tf" in odo["publish"] and {"limited_cmd_vel", "/joint_states"} <= \
        set(odo["subscribe"])
    assert {"/clock", "plant/sample_clock"} <= set(eps["plant_simulator"]["publish"])
    # every topic a node subscribes is published by one of them, or is the velocity command
    # a navigation stack or a teleop sends
    published = {t for e in eps.values() for t in e["publish"]} | {"cmd_vel"}
    orphans = {(n, t) for n, e in eps.items() for t in e["subscribe"]
               if t not in published}
    assert not orphans, orphans
    # the SROS2 section names every enclave outside the table too (its start commands)
    section = doc.split("## Running under SROS2", 1)[1].split("\n## ", 1)[0]
    prose = section.replace(table, "")
    for node in eps:
        assert f"--enclave /arnnedvsc/{node}" in prose, node
    # sros2's policy format: enclaves of profiles of topics/services lists
    root = ET.fromstring(got["xml"].split("\n", 2)[2])  # after the declaration and comment
    assert root.tag == "policy" and root.get("version") == "0.2.0"
    enclaves = root.findall("./enclaves/enclave")
    assert {e.get("path") for e in enclaves} == {f"/arnnedvsc/{n}" for n in eps}
    for enc in enclaves:
        prof = enc.find("./profiles/profile")
        node = prof.get("node")
        pubs = {t.text for t in prof.findall("./topics[@publish='ALLOW']/topic")}
        subs = {t.text for t in prof.findall("./topics[@subscribe='ALLOW']/topic")}
        assert pubs == set(eps[node]["publish"]) and subs == set(eps[node]["subscribe"])


def test_a_stale_marker_is_named() -> None:
    with pytest.raises(ValueError, match="no line"):
        perm.doc_with("no markers here\n", "| t |\n", "```sh\n```\n")
