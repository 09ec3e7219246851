"""Real-time runs over DDS: the circle is tracked; two robots in one domain do not mix."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
from ros_helpers import CONFIG, REPO, needs_ros, ros_domain

pytestmark = needs_ros


def test_realtime_run_tracks_the_circle(tmp_path):
    from arnnedvsc_ros.runner.system import run_system

    with ros_domain(tmp_path):
        res = run_system(CONFIG, mode="realtime", duration=10.0, out=tmp_path / "out",
                         progress=False)
    m = res.metrics
    tr = res.trace
    # (a loaded machine loses real-time samples; the others must still be tracked)
    assert tr["received"].mean() > 0.5
    assert np.isfinite(tr["u"][tr["received"]]).all()
    # bounded error: within half the radius of the circle, velocities close on average
    assert m["max_pos_err"] < 1.5, m  # 0.13 m on an idle machine, ~1.1 m at load 7
    # a loop whose answers come a period late / that falls behind the states saturates and
    # wobbles (rms_omega 0.45, saturation 0.8 measured); idle: ~0.03 and ~0.03
    assert m["rms_v"] < 0.15 and m["rms_omega"] < 0.2, m
    assert m["saturation_fraction"] < 0.5, m
    # real time runs with the driver's timing: the command acts from the next tick
    assert m["compute_delay"] == 1, m
    # (the plant loses ticks when the 2 cores are shared: sim time then runs slow)
    assert math.isfinite(m["latency_p50_ms"]) and m["realtime_factor"] > 0.5, m
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["mode"] == "realtime"


def test_two_robots_in_one_domain_do_not_mix(tmp_path):
    with ros_domain(tmp_path) as env:
        runs = [subprocess.Popen([sys.executable, "-m", "arnnedvsc_ros.cli", "run", "--config",
                                  str(CONFIG), "--mode", "realtime", "--duration", "4",
                                  "--namespace", ns, "--out", str(tmp_path / ns), "--quiet"],
                                 env=env, cwd=REPO, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
                for ns in ("robot1", "robot2")]
        try:
            outs = [r.communicate(timeout=120) for r in runs]
        finally:
            for r in runs:
                if r.poll() is None:
                    r.kill()
                    r.wait()
    for r, (_, err) in zip(runs, outs, strict=True):
        assert r.returncode == 0, err
    for ns in ("robot1", "robot2"):
        m = json.loads((tmp_path / ns / "metrics.json").read_text())
        # each controller answered its own plant only: one sample per step, no strangers
        assert m["samples_received"] > 0.5 * m["samples_expected"], m
        assert m["max_pos_err"] < 1.5, m  # 0.13 m on an idle machine, ~1.1 m at load 7
        # crosstalk would double the commands a plant receives
        assert m["plant_commands"] <= 1.02 * m["samples_expected"], m
        diag = (tmp_path / ns / "plant_simulator.log").read_text()
        assert f"/{ns}/plant_simulator" in diag or "started" in diag
