"""robot.learned_preview: with a constant model error that the network has learnt, the loop
settles on the reference (issue 17).

The invariant. The robot is the controller's own zero-order-hold model plus a constant
one-step error delta (Y(k+1) = F1bar + F2bar U + delta). The network learns delta, so the
model Yhat(k+1) = F1bar + F2bar U + delta_hat equals the robot and eps -> 0; F(1) = 1 then
feeds no correction, and Y = Y_d only if the law brings the model onto Y_d, that is only if
the law's preview predicts the model it steers. Both are exact in steady state, so the
steady error must be zero (to the learning's residual), whatever delta is.
"""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.plants.model_plant import ModelPlant

TURTLEBOT = "config/robots/turtlebot3_burger.yaml"  # controller.nominal_form auto: zoh
DELTA = np.array([1.0e-3, 2.0e-3])  # [m/s, rad/s] per step: the size issue 17 measured


def _settle(mode: str, seconds: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """(mean Y - Y_d, mean delta_hat) over the last second, on the circle at constant rates,
    with robot.learned_preview ``mode``."""
    v = params.load(TURTLEBOT, {"pose_loop.enabled": False, "plant.encoder_counts": 0,
                                "robot.learned_preview": mode})
    assert params.nominal_form_of(v) == "zoh"
    assert params.learned_preview_of(v) == (mode != "off")  # auto: on with the zoh form
    ctrl = factory.build_controller(v)
    plant = ModelPlant(factory.build_nominal(v), input_lag=1, disturbance=lambda k: DELTA)
    ref = factory.build_reference(v)
    h, offs = v["sample_time"], ctrl.sample_offsets()
    y, e, dh = plant.reset(), [], []
    steps = round(seconds / h)
    for k in range(steps):
        yd = np.array([ref.output((k + i) * h) for i in range(offs + 1)])
        out = ctrl.step(y, yd)
        if k >= steps - round(1.0 / h):
            e.append(y - yd[0])
            dh.append(ctrl.delta_hat)
        y = plant.step(out.u)
    return np.mean(e, axis=0), np.mean(dh, axis=0)


def test_a_learnt_constant_model_error_leaves_no_steady_error():
    e, dh = _settle("auto")
    np.testing.assert_allclose(dh, DELTA, rtol=0.05)  # the network has learnt delta
    assert np.all(np.abs(e) < 0.01 * DELTA), e


def test_without_the_learnt_part_in_the_preview_the_law_misses_by_delta():
    """The defect the parameter removes: the law aims from a preview delta off the model, and
    the held surface turns that into a steady error of the order of delta."""
    e, dh = _settle("off")
    np.testing.assert_allclose(dh, DELTA, rtol=0.05)
    assert np.any(np.abs(e) > 0.3 * DELTA), e
