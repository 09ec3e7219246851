"""Closed loops: Theorem 1's convergent set, boundedness, and ARNNEDVSC against DVSC."""

from pathlib import Path

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.plants.model_plant import ModelPlant
from arnnedvsc_ros.core.simulation.simulate import simulate
from arnnedvsc_ros.offline import run_set

CONFIG = Path(__file__).resolve().parents[1] / "config"


@pytest.mark.parametrize("preset", ["dmr_circle.yaml", "example1.yaml"])
def test_dvsc_with_exact_model_enters_and_stays_in_theorem_1_set(preset):
    """No uncertainty (the plant *is* the nominal model): ||S(k)|| ends below
    S* = 2(1+a)beta/((1-a)gamma) and stays there (Theorem 1)."""
    values = params.load(CONFIG / preset, {"controller.type": "dvsc", "controller.mode": "causal",
                                           "controller.voltage_limit": 1e6})
    ctrl = factory.build_controller(values)
    plant = ModelPlant(factory.build_nominal(values), input_lag=1,
                       initial_output=values["plant.initial_output"])
    steps = 2000 if preset.startswith("dmr") else 1000
    tr = simulate(ctrl, plant, factory.build_reference(values), steps, values["sample_time"])
    s = np.linalg.norm(tr.s, axis=1)
    bound = params.s_star(values["dvsc.alpha"], values["dvsc.mu"], values["dvsc.beta"])
    entered = int(np.argmax(s <= bound))
    assert s[entered] <= bound and entered < steps // 2
    # Reference steps (Example 1) kick S out; it must come back within a few samples.
    outside = s[entered:] > bound * (1 + 1e-9)
    assert outside.mean() < 0.05


def test_causal_prediction_is_exact_on_the_nominal_model_and_not_on_the_true_plant():
    """Causal mode predicts the unmeasured Y(k+1) with the nominal model: exact when the
    plant is that model, off by the uncertainty on Example 1's true plant."""
    values = params.load(CONFIG / "example1.yaml", {"controller.type": "dvsc",
                                                    "controller.mode": "causal"})
    errors = {}
    for name, plant in (("model", ModelPlant(factory.build_nominal(values), input_lag=1)),
                        ("true", factory.build_plant(values))):
        ctrl = factory.build_controller(values)
        ref = factory.build_reference(values)
        y, worst = plant.reset(), 0.0
        for k in range(300):
            out = ctrl.step(y, np.array([ref.output(k + i) for i in range(3)]))
            y = plant.step(out.u)
            worst = max(worst, float(np.max(np.abs(out.y_pred - y))))
        errors[name] = worst
    assert errors["model"] < 1e-12
    assert errors["true"] > 1e-3


@pytest.mark.parametrize("preset", ["example1.yaml", "example1_far.yaml", "example2.yaml",
                                    "dmr_circle.yaml"])
def test_every_example_is_bounded_and_arnnedvsc_beats_dvsc(preset):
    results = {}
    for ctrl in ("dvsc", "arnnedvsc"):
        values = params.load(CONFIG / preset, {"controller.type": ctrl})
        done = run_set(values)  # the preset's duration: one full circle after the ramp
        tr = done.trace
        assert np.isfinite(tr.y).all() and np.isfinite(tr.u).all()
        assert np.abs(tr.y).max() < (5.0 if preset.startswith("dmr") else 3.0)
        results[ctrl] = done.metrics
    a, d = results["arnnedvsc"], results["dvsc"]
    assert a["rms_v"] < d["rms_v"] and a["rms_omega"] < d["rms_omega"]
    assert a["chattering"] < d["chattering"]
    if preset.startswith("dmr"):
        assert a["rms_pos"] < d["rms_pos"]
        assert a["max_pos_err"] < 1.0  # the circle is tracked: within 1 m of the desired point


def test_offline_run_is_deterministic_for_a_seed():
    values = params.load(CONFIG / "dmr_circle.yaml", {"plant.noise_std": [0.01, 0.01]})
    a, b = run_set(values, 1.0).trace, run_set(values, 1.0).trace
    np.testing.assert_array_equal(a.u, b.u)
    c = run_set(dict(values, seed=1), 1.0).trace
    assert not np.array_equal(a.u, c.u)


def test_compute_delay_is_predicted_exactly_on_the_nominal_model():
    """With a one-sample computation delay (the real-time loop: the command computed from
    Y(k) acts from k+1) the causal controller predicts one step further. Against its own
    model that prediction is exact; a controller that ignores the delay mispredicts."""
    values = params.load(CONFIG / "dmr_circle.yaml", {"controller.type": "dvsc"})
    model = factory.build_nominal(values)
    ref = factory.build_reference(values)
    errors = {}
    for name, ctrl_delay in (("predicted", 1), ("ignored", 0)):
        ctrl = factory.build_controller(dict(values, **{"timing.compute_delay": ctrl_delay}))
        plant = ModelPlant(model, input_lag=1)
        offs = ctrl.sample_offsets()
        y, pending, worst = plant.reset(), np.zeros(2), 0.0
        for k in range(800):
            out = ctrl.step(y, np.array([ref.output((k + i) * 0.0025) for i in range(offs + 1)]))
            y = plant.step(pending)  # the command computed one sample earlier
            pending = out.u
            worst = max(worst, float(np.max(np.abs(out.y_pred - y))))
        errors[name] = worst
    assert errors["predicted"] < 1e-12
    assert errors["ignored"] > 1e-4
