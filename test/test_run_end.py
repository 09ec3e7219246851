"""The runner's view of a run's end, and the first start's kernel compile notice."""

from __future__ import annotations

import time

from arnnedvsc_ros import factory, warmup
from arnnedvsc_ros.runner.system import END_GRACE_S, ended_badly


def test_exit_0_seen_before_plant_finished_is_not_a_failure_within_the_grace():
    early: dict[str, float] = {}
    # the trajectory heard plant/finished and ended; the monitor has not heard it yet
    assert ended_badly({"trajectory": 0, "plant_simulator": None}, False, early, 100.0) == []
    assert ended_badly({"trajectory": 0, "plant_simulator": None}, False, early,
                       100.0 + END_GRACE_S - 0.1) == []
    # then plant/finished arrives: the run is over, every exit 0 is an end
    assert ended_badly({"trajectory": 0, "plant_simulator": 0}, True, early,
                       100.0 + 3 * END_GRACE_S) == []


def test_exit_0_that_no_plant_finished_follows_is_a_failure():
    early: dict[str, float] = {}
    assert ended_badly({"trajectory": 0, "controller": None}, False, early, 5.0) == []
    assert ended_badly({"trajectory": 0, "controller": None}, False, early,
                       5.0 + END_GRACE_S + 0.1) == ["trajectory"]


def test_any_other_exit_is_a_failure_at_once():
    for over in (False, True):
        assert ended_badly({"controller": 1, "trajectory": None}, over, {}, 0.0) == ["controller"]
        assert ended_badly({"plant_simulator": -9}, over, {}, 0.0) == ["plant_simulator"]


class _Slow:
    """A 'plant' whose first step takes ``s`` seconds, as a cold numba cache makes it."""

    def __init__(self, s: float) -> None:
        self.s = s

    def reset(self) -> None:
        pass

    def step(self, _u) -> None:
        time.sleep(self.s)


def test_a_slow_prime_says_once_that_it_compiles_and_a_fast_one_says_nothing(monkeypatch):
    monkeypatch.setattr(warmup, "COMPILE_NOTICE_S", 0.05)
    said: list[str] = []
    warmup.prime(_Slow(0.3), said.append, "plant")
    assert len(said) == 1 and "compiling the numba kernels of the plant" in said[0], said
    said.clear()
    warmup.prime(_Slow(0.0), said.append, "plant")
    time.sleep(0.1)  # a notice that was not cancelled would come now
    assert said == []


def test_metrics_of_a_plant_that_reports_real_time_factor_0_has_no_wall_time_and_no_error():
    """Two systems in one domain once gave a monitor a plant whose diagnostics said
    realtime_factor 0: metrics_of divided by it (ZeroDivisionError)."""
    import math

    from arnnedvsc_ros import params
    from arnnedvsc_ros.nodes import wire
    from arnnedvsc_ros.runner.monitor import RunRecorder
    from arnnedvsc_ros.runner.run_metrics import metrics_of

    values = params.defaults()
    h = values["sample_time"]
    rec = RunRecorder(8, h)
    rec.set_epoch(0)
    row = [0.0] * len(wire.STATE_LABELS)
    for k in range(8):
        rec.add_state(round(k * h * 1e9), row)
    trace = rec.trace(factory.build_reference(values))
    m = metrics_of(trace, values, {"realtime_factor": "0", "sim_time": "0.02"})
    assert math.isnan(m["wall_s"]) and m["samples_received"] == 8
