"""The network's estimate against the true lumped uncertainty of a robot-preset run.

In simulation the lumped uncertainty is known exactly: it is the true plant's step minus the
nominal model's step from the same (true) history,

    Delta2(k) = Y(k) - [F1bar(X(k)) + F2bar U(k-d)],   X(k) = [Y(k-1..k-3), U(k-d-1)]

with Y the true (noise-free, body) outputs and U the inputs the motors actually received.
The estimate is the robot loop's learned correction for the same output, delta_hat(k) (both in
the units of Y per step; the network's Delta2_hat is -T1 delta_hat).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from arnnedvsc_ros import factory


def uncertainty_trace(values: Mapping[str, Any], steps: int | None = None) -> dict[str, Any]:
    """Run the closed loop of ``values`` (a robot preset: the controller must be a robot loop)
    and return t, the true Delta2 and the estimate delta_hat, both (steps, 2)."""
    plant = factory.build_plant(values)
    ctrl = factory.build_controller(values)
    if not hasattr(ctrl, "delta_hat"):
        raise ValueError("uncertainty_trace needs a robot loop (robot.* parameters on)")
    ref = factory.build_reference(values)
    h = values["sample_time"]
    steps = steps or factory.steps_of(values)
    offs = ctrl.sample_offsets()
    yd = np.array([ref.output(k * h) for k in range(steps + offs + 1)])
    applied = np.zeros((steps, 2))
    est = np.zeros((steps, 2))
    pending = deque([np.zeros(2)] * ctrl.compute_delay)
    y = plant.reset()
    with np.errstate(all="ignore"):
        for k in range(steps):
            est[k] = ctrl.delta_hat  # the correction the loop used for output k
            out = ctrl.step(y, yd[k:k + offs + 1])
            pending.append(out.u)
            u = pending.popleft()
            applied[k] = u
            y = plant.step(u)
    true_y = np.asarray(plant.true_y, float)[:steps] if hasattr(plant, "true_y") else None
    if true_y is None:
        raise ValueError("uncertainty_trace needs a scenario plant (it records the true Y)")
    model = factory.build_nominal(values)
    truth = np.full((steps, 2), math.nan)
    for k in range(4, steps):
        f1, f2 = model.evaluate(true_y[k - 3:k][::-1], applied[k - 3:k - 2])
        truth[k] = true_y[k] - (f1 + f2 @ applied[k - 2])
    return {"t": np.arange(steps) * h, "delta": truth, "delta_hat": est}


def correlation_after(trace: Mapping[str, Any], t0: float) -> tuple[float, float]:
    """Pearson correlation of delta_hat with Delta2 for t >= t0, per channel (v, w)."""
    sel = (trace["t"] >= t0) & np.isfinite(trace["delta"]).all(axis=1)
    out = []
    for i in range(2):
        a, b = trace["delta"][sel, i], trace["delta_hat"][sel, i]
        out.append(float(np.corrcoef(a, b)[0, 1]) if a.std() > 0 and b.std() > 0 else math.nan)
    return out[0], out[1]
