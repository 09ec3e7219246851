"""The lifecycle's pure parts (no DDS): bounded timing statistics (issue 11's soak), the one
compute_delay rule, the launcher's per-node settings, the SCHED_FIFO fix text."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from arnnedvsc_ros import params
from arnnedvsc_ros.nodes import rtsched
from arnnedvsc_ros.nodes.stats import Samples
from arnnedvsc_ros.runner.roles import exit_problem, node_overrides


def test_samples_window_and_whole_run_percentiles():
    rng = np.random.default_rng(1)
    x = rng.lognormal(np.log(1e-3), 0.5, 50_000)  # latencies around 1 ms
    s = Samples(window=4000)
    for v in x:
        s.add(float(v))
    assert len(s) == x.size
    # the window: exactly numpy's percentiles over the newest 4000
    assert s.percentile_ms(99) == pytest.approx(np.percentile(x[-4000:], 99) * 1e3, rel=1e-12)
    assert np.array_equal(s.window(), x[-4000:])
    # the whole run: within one histogram bin (0.5 %) of numpy over every sample
    for q in (50, 99):
        assert s.percentile_ms(q, whole_run=True) == pytest.approx(
            np.percentile(x, q) * 1e3, rel=0.006)
    assert s.max_ms() == pytest.approx(x.max() * 1e3)


def test_samples_memory_does_not_grow_with_the_run():
    """The plant's RSS grew ~16 kB per simulated second (a list of every latency and period,
    400 each per second). 100,000 samples (250 s) now allocate nothing that stays."""
    s = Samples(window=4000)
    for _ in range(5000):
        s.add(1e-3)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for i in range(100_000):
        s.add(1e-3 + 1e-9 * i)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(d.size_diff for d in after.compare_to(before, "filename"))
    assert grown < 20_000, grown  # a list would hold 100,000 floats: > 3 MB


@pytest.mark.parametrize(("given", "mode", "controller_mode", "ros", "want"), [
    (-1, "realtime", "causal", True, 1),   # auto: a real-time ROS loop answers next tick
    (-1, "lockstep", "causal", True, 0),   # auto: lock-step equals the offline loop
    (-1, "realtime", "causal", False, 0),  # auto offline: the paper's timing
    (0, "realtime", "causal", True, 0),    # explicit values are kept
    (1, "lockstep", "causal", True, 1),
])
def test_compute_delay_is_decided_in_one_place(given, mode, controller_mode, ros, want):
    v = params.validate({"timing.compute_delay": given, "timing.mode": mode,
                         "controller.mode": controller_mode})
    assert params.compute_delay_of(v, ros=ros) == want


def test_auto_compute_delay_is_0_in_paper_mode_and_1_is_refused_there():
    v = params.validate({"timing.compute_delay": -1, "controller.mode": "paper",
                         "plant.model": "example1", "plant.scenario": "nominal"})
    assert params.compute_delay_of(v, ros=True) == 0
    with pytest.raises(params.ParameterError, match=r"timing\.compute_delay"):
        params.validate({"timing.compute_delay": 1, "controller.mode": "paper",
                         "plant.model": "example1", "plant.scenario": "nominal"})


def test_launcher_settings_per_node():
    assert node_overrides("plant_simulator", "lockstep", odom_readers=2) == {
        "timing.mode": "lockstep", "plant.wait_for_odom_subscribers": 2}
    assert node_overrides("controller", "lockstep")["use_sim_time"] is True
    assert node_overrides("trajectory", "realtime")["use_sim_time"] is False
    assert exit_problem("plant_simulator", 0) is None
    assert "refused its parameters" in exit_problem("controller", 2)
    assert "exit code -11" in exit_problem("recorder", -11)


def test_the_sched_fifo_warning_names_the_fix():
    text = rtsched.not_permitted_message(20, PermissionError(1, "Operation not permitted"))
    assert ("/etc/security/limits.conf" in text and "rtprio 20" in text) or (
        "CAP_SYS_NICE" in text and "rtprio=99" in text)
    assert "timing.realtime_priority" in text and "\n" not in text
