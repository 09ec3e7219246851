"""docs/ros.md's SROS2 table and config/sros2/policy.xml are what the nodes really create."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

from ros_helpers import REPO, needs_ros, process_env

pytestmark = needs_ros


def test_the_permissions_match_the_nodes(tmp_path) -> None:
    code = ("import json, sys\n"
            "from arnnedvsc_ros.nodes import permissions as p\n"
            "eps = p.endpoints()\n"
            "json.dump({'md': p.markdown(eps), 'xml': p.policy(eps),\n"
            "           'eps': {n: {k: sorted(v) for k, v in e.items()} for n, e in eps.items()}},"
            " sys.stdout)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=process_env(tmp_path), cwd=REPO, timeout=180)
    assert done.returncode == 0, done.stderr
    import json

    got = json.loads(done.stdout)
    from arnnedvsc_ros.nodes.permissions import BEGIN, END, POLICY

    doc = (REPO / "docs" / "ros.md").read_text()
    table = doc.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n") + "\n"
    stale = "run python -m arnnedvsc_ros.nodes.permissions --write"
    assert table == got["md"], stale
    assert POLICY.read_text() == got["xml"], stale
    eps = got["eps"]
    # the design's edges are there: plant -> controller -> plant, trajectory -> controller
    assert "wheel_states" in eps["plant_simulator"]["publish"]
    assert "wheel_states" in eps["controller"]["subscribe"]
    assert "motor_voltages" in eps["controller"]["publish"]
    assert "motor_voltages" in eps["plant_simulator"]["subscribe"]
    assert "reference" in eps["trajectory"]["publish"] and "reference" in \
        eps["controller"]["subscribe"]
    # every topic a node subscribes is published by one of them, or comes from the robot
    # (a real robot's joint_state_broadcaster feeds the odometry node)
    published = {t for e in eps.values() for t in e["publish"]} | {"/joint_states"}
    orphans = {(n, t) for n, e in eps.items() for t in e["subscribe"]
               if t not in published}
    assert not orphans, orphans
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
