"""One function that runs a parameter set offline: its trace, metrics and divergence.

``sim``, ``reproduce``, ``resim``, the sweep (and so the tuner), the benchmarks and the tests
all run a parameter set through :func:`run_set`, so they build the same loop and score it
the same way: the errors on the measured output and on the true motion (no noise; the body
rates of the plant itself), the pose error, chattering, saturation and learning fractions.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from arnnedvsc_ros import factory
from arnnedvsc_ros.core.simulation.divergence import Divergence
from arnnedvsc_ros.core.simulation.metrics import tracking_metrics
from arnnedvsc_ros.core.simulation.simulate import Trace, simulate


@dataclass(frozen=True)
class OfflineRun:
    """A run of one parameter set: what it did, how well, and where it diverged (or None)."""

    trace: Trace
    metrics: dict[str, Any]
    divergence: Divergence | None


def run_set(values: Mapping[str, Any], duration: float | None = None,
            progress: Callable[[int, int], None] | None = None, fast: bool = False
            ) -> OfflineRun:
    """Build the closed loop a validated parameter set describes, run it and score it.

    ``duration`` overrides ``sim.duration``. ``fast`` runs it as one compiled call
    (core/simulation/fast.py) where the plant and controller allow it: the same numbers to 1e-12
    (test_fast), the step-by-step ``simulate`` otherwise. Floating-point warnings are off:
    a diverging run is told by ``divergence``. Raises what building or stepping the loop
    raises (a singular input gain, a bad value).
    """
    from arnnedvsc_ros.core.simulation.fast import simulate_fast, supports

    ctrl, plant = factory.build_controller(values), factory.build_plant(values)
    run = simulate_fast if fast and supports(ctrl, plant) else simulate
    with np.errstate(all="ignore"):
        trace = run(ctrl, plant, factory.build_reference(values),
                    factory.steps_of(values, duration), values["sample_time"], progress)
        metrics = metrics_of(trace, values)
    return OfflineRun(trace, metrics, factory.divergence_of(trace, values))


def metrics_of(trace: Trace, values: Mapping[str, Any]) -> dict[str, Any]:
    """The tracking metrics of an offline run (core/simulation/metrics.py), the true motion's
    included,
    and its wall time ``wall_s``."""
    m = tracking_metrics(trace.t, trace.y, trace.yd, trace.u, trace.pose, trace.pose_d,
                         trace.saturated, trace.sigma, steady_from=values["reference.ramp_time"],
                         y_true=trace.y if trace.y_true is None else trace.y_true)
    m["wall_s"] = trace.wall_s
    return m
