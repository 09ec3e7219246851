"""One system per ROS domain and namespace: a second `arnnedvsc run` there refuses in one
line before it starts anything, and the first runs on undisturbed (real runs over DDS)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
from ros_helpers import REPO, needs_ros, ros_domain

pytestmark = needs_ros
ROBOT = REPO / "config" / "dmr_robot.yaml"  # millimetres off its path when undisturbed


def _run(env, tmp_path, name, duration):
    return subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                             str(ROBOT), "--mode", "realtime", "--duration", str(duration),
                             "--out", str(tmp_path / name), "--quiet"],
                            env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for_a_plant(first, timeout: float = 90.0) -> None:
    """Until the first run's plant is in the graph (its runner compiled, its nodes are up)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("look", context=ctx, start_parameter_services=False)
        end = time.monotonic() + timeout
        while time.monotonic() < end and first.poll() is None \
                and node.count_publishers("/wheel_states") == 0:
            time.sleep(0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    assert first.poll() is None, "the first run ended before its plant was seen"


def test_a_second_run_in_the_same_domain_and_namespace_refuses_and_the_first_is_undisturbed(
        tmp_path):
    with ros_domain(tmp_path) as env:
        first = _run(env, tmp_path, "first", 20)  # longer than the second's start-up
        try:
            _wait_for_a_plant(first)
            second = _run(env, tmp_path, "second", 4)
            out2, err2 = second.communicate(timeout=120)
            _, err1 = first.communicate(timeout=120)
        finally:
            if first.poll() is None:
                first.kill()
                first.wait()
    assert second.returncode == 2, (out2, err2)
    # (Fast DDS may add its own shared-memory port warnings on a busy machine)
    lines = [ln for ln in err2.strip().splitlines() if "RTPS_TRANSPORT_SHM" not in ln]
    assert len(lines) == 1, err2
    assert f"ROS domain {env['ROS_DOMAIN_ID']}" in lines[0] and "namespace /" in lines[0]
    assert "--namespace" in lines[0] and "ROS_DOMAIN_ID" in lines[0]
    assert not (tmp_path / "second").exists()  # refused before anything was run or written
    assert first.returncode == 0, err1
    m = json.loads((tmp_path / "first" / "metrics.json").read_text())
    # undisturbed: one answer per sample (a second controller would double them) and on
    # the path (a few mm, also beside CPU hogs; two systems in one domain ran 1.4-1.8 m RMS
    # off it in issue 20)
    assert m["plant_commands"] <= 1.02 * m["samples_expected"], m
    assert math.isfinite(m["pos_rms_after_ramp"]) and m["pos_rms_after_ramp"] < 0.1, m
    assert np.isfinite(m["rms_v"]), m


def test_a_node_that_refuses_to_start_gives_the_runner_its_one_line(tmp_path):
    """Beside a CPU hog the runner's own look (2 s) may not see the other system yet; a node
    then refuses (exit 2, its "refused to start: ..." line): the run's error is that one line,
    not every node's log (a CI run beside a hog printed six lines)."""
    from arnnedvsc_ros.runner.processes import NodeSpec, Process
    from arnnedvsc_ros.runner.system import _failed

    why = ("another system already publishes on /reference in ROS domain 7, namespace /: "
           "give this one its own namespace (arnnedvsc run --namespace NAME) or its own "
           "ROS_DOMAIN_ID")
    (tmp_path / "refuser.py").write_text(
        "import sys\nprint('[INFO] [trajectory]: starting', file=sys.stderr)\n"
        f"print('refused to start: ' + {why!r}, file=sys.stderr)\nsys.exit(2)\n")
    p = Process(NodeSpec("trajectory", "refuser", [], {"PYTHONPATH": str(tmp_path)}),
                tmp_path)
    assert p.popen.wait(timeout=60) == 2
    err = _failed([p], p)
    assert err.code == 2 and str(err) == why, str(err)
