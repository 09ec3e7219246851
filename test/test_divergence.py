"""A run that diverges stops and says when and what, on both paths (core/simulation/simulate.py,
core/simulation/fast.py), instead of running on to NaN.

The divergent robot is the issue's TurtleBot3-class robot with the printed Euler model: its
a0 = 1 - h R / L = 1 - 0.0025 * 8.6 / 0.001 = -20.5, so the model's current recursion has a
pole at -20.5 and the law's prediction grows twenty-fold per step.
"""

import math

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.plants import DMRParams, DMRPlant
from arnnedvsc_ros.core.simulation.fast import simulate_fast
from arnnedvsc_ros.core.simulation.simulate import simulate

SMALL = {"dmr.mass": 1.0, "dmr.inertia": 0.01, "dmr.wheel_radius": 0.033,
         "dmr.wheel_separation": 0.16, "dmr.gear_ratio": [258.5, 258.5],
         "dmr.resistance": [8.6, 8.6], "dmr.back_emf": [0.0061, 0.0061],
         "dmr.torque_constant": [0.0061, 0.0061], "dmr.inductance": [0.001, 0.001],
         "dmr.force_coulomb": [0.2, -0.2], "dmr.force_stribeck": [0.05, -0.05],
         "dmr.force_viscous": 0.05, "dmr.torque_coulomb": [0.016, -0.016],
         "dmr.torque_stribeck": [0.004, -0.004], "dmr.torque_viscous": 0.002,
         "dmr.stick_band": [0.005, 0.03], "plant.supply_voltage": 12.0,
         "controller.voltage_limit": 12.0, "reference.radius": 0.5, "reference.omega": 0.3,
         "controller.nominal_form": "exact"}
STEPS = 400  # 1 s


def _run(fn, overrides):
    values = params.load("config/dmr_robot.yaml", overrides)
    c, p, r = (factory.build_controller(values), factory.build_plant(values),
               factory.build_reference(values))
    return fn(c, p, r, STEPS, values["sample_time"]), p


@pytest.mark.parametrize("form", ["exact", "truncated"])
def test_the_euler_model_of_a_fast_motor_diverges_and_both_paths_say_so(form):
    a, _ = _run(simulate, {**SMALL, "controller.nominal_form": form})
    b, _ = _run(simulate_fast, {**SMALL, "controller.nominal_form": form})
    assert a.divergence is not None
    assert b.divergence == a.divergence
    assert a.divergence.t < 1.0
    assert "not finite" in a.divergence.what or "runaway" in a.divergence.what
    k = a.divergence.step
    for tr in (a, b):
        assert np.isnan(tr.u[k + 1:]).all() and np.isnan(tr.y[k + 1:]).all()
        assert np.isfinite(tr.y[:k + 1]).all()
    np.testing.assert_allclose(b.u[:k], a.u[:k], rtol=0, atol=1e-12)


def test_a_sound_run_has_no_divergence():
    a, _ = _run(simulate_fast, {})
    assert a.divergence is None and np.isfinite(a.u).all()


def test_a_runaway_plant_state_is_named_with_its_bound():
    p = DMRParams()
    plant = DMRPlant(p)
    v_max, w_max, i_max = p.runaway_bounds()
    # 10 kV over the paper's motor (K_b N = 0.9 V s/rad, r = 0.08 m) drives ~889 m/s
    assert v_max == pytest.approx(1e4 * 0.08 / 0.9)
    assert w_max == pytest.approx(2 * v_max / 0.25) and i_max == pytest.approx(2e4)
    assert plant.divergence() is None
    plant.set_state([0.0, 0.0, 3.0 * i_max, 0.0])
    assert plant.divergence().startswith("plant state i_l = 6e+04 beyond its runaway bound")
    plant.set_state([0.0, math.nan, 0.0, 0.0])
    assert plant.divergence() == "plant state w is not finite (nan)"
