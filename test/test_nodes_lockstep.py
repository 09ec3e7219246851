"""Lock-step over real DDS equals the offline loop (core/simulation/simulate.py) at every step."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ros_helpers import CONFIG, needs_ros, ros_domain

from arnnedvsc_ros import params

pytestmark = needs_ros

DURATION = 1.5


ROBOT = CONFIG.parent / "dmr_robot.yaml"


@pytest.mark.parametrize("config, compute_delay", [(CONFIG, 0), (CONFIG, 1), (ROBOT, 1)])
def test_lockstep_equals_offline(tmp_path, config, compute_delay):
    """compute_delay 0: the paper's timing; 1: the real-time loop's (the plant applies the
    answer to state k from k+1, the law predicts one more step). The robot preset: its
    loop (model feedback, learning, pose loop on odometry) and 4096-count encoders give the
    same numbers over DDS as offline too."""
    from arnnedvsc_ros.offline import run_set
    from arnnedvsc_ros.runner.system import run_system

    overrides = {"controller.type": "arnnedvsc", "timing.compute_delay": compute_delay}
    with ros_domain(tmp_path):
        res = run_system(config, overrides, mode="lockstep", duration=DURATION,
                         out=tmp_path / "out", progress=False)
    values = params.load(config, {**overrides, "sim.duration": DURATION})
    done = run_set(values)
    off = done.trace
    tr = res.trace
    assert tr["received"].all(), f"{(~tr['received']).sum()} samples not recorded"
    for key in ("y", "yd", "u", "u_eq", "u_sw", "s", "s_norm", "xi", "sigma", "w_norms"):
        diff = np.max(np.abs(getattr(off, key) - tr[key]))
        assert diff <= 1e-9, f"{key}: max |lockstep - offline| = {diff:.3g}"
    assert np.array_equal(off.learning, tr["learning"])
    assert np.array_equal(off.saturated, tr["saturated"])
    # odom comes at plant.odom_rate (every 8th sample at 50 Hz), and the last sample
    finite = np.isfinite(tr["pose"]).all(axis=1)
    every = round(1.0 / (values["plant.odom_rate"] * values["sample_time"]))
    assert finite[::every].all() and finite[-1], f"{finite.sum()} odom samples"
    assert np.max(np.abs(off.pose[finite] - tr["pose"][finite])) <= 1e-9
    # odom's twist is the plant's true [v, w]: the offline truth at the same samples, and the
    # run's *_true metrics are the RMS of the reference minus it over those samples
    truth = off.y if off.y_true is None else off.y_true  # None: Y is the truth offline
    assert np.max(np.abs(truth[finite] - tr["y_true"][finite])) <= 1e-9
    e_true = off.yd[finite] - truth[finite]
    m_true = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m_true["truth_samples"] == finite.sum()
    assert m_true["rms_v_true"] == pytest.approx(np.sqrt(np.mean(e_true[:, 0] ** 2)), abs=1e-9)
    assert m_true["rms_omega_true"] == pytest.approx(np.sqrt(np.mean(e_true[:, 1] ** 2)),
                                                     abs=1e-9)
    # the same metric keys as `arnnedvsc sim`, plus the timing
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    missing = set(done.metrics) - set(m)
    assert not missing, missing
    for key in ("late_fraction", "period_p99_ms", "latency_p50_ms", "latency_p99_ms",
                "realtime_factor"):
        assert key in m
    assert (tmp_path / "out" / "trace.npz").exists()
