"""Each scenario changes the true plant exactly as specified, and only the true plant."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.core.plants.dmr import DMRPlant
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.plants.narma import Example1Nominal, NarmaPlant
from arnnedvsc_ros.core.simulation.scenario_plants import ScaledNarmaPlant, ScenarioDMRPlant
from arnnedvsc_ros.core.simulation.scenarios import Scenario, scale_friction, true_params
from arnnedvsc_ros.params import ParameterError

U = np.array([18.6, 15.1])
FRICTION = ("force_coulomb", "force_stribeck", "force_viscous", "torque_coulomb",
            "torque_stribeck", "torque_viscous")


def _plant(scenario: str, **over):
    return factory.build_plant(params.load(None, {"plant.scenario": scenario, **over}))


def _fields(p: DMRParams) -> dict:
    return dataclasses.asdict(p)


def test_nominal_is_the_plain_plant():
    assert type(_plant("nominal")) is DMRPlant


def test_mismatch_scales_exactly_those_parameters_and_not_the_model():
    v = params.load(None, {"plant.scenario": "mismatch", "scenario.mass_scale": 1.5,
                           "scenario.inertia_scale": 1.5, "scenario.friction_scale": 2.0,
                           "scenario.resistance_scale": 1.3})
    true = factory.build_plant(v).params
    nom = DMRParams()
    a, b = _fields(true), _fields(nom)
    assert true.mass == pytest.approx(30.0) and true.inertia == pytest.approx(0.75)
    assert true.resistance == pytest.approx((1.3, 1.3))
    for name in FRICTION:
        np.testing.assert_allclose(a[name], 2.0 * np.asarray(b[name]))
    changed = {"mass", "inertia", "resistance", *FRICTION}
    for name in set(a) - changed:
        assert a[name] == b[name], name
    # the controller's nominal model keeps the dmr.* values
    model = factory.build_nominal(v)
    assert model.params == nom
    assert factory.build_controller(v).model.params == nom


def test_floor_change_happens_at_the_set_step():
    p = _plant("floor_change", **{"scenario.floor_time": 0.05,
                                  "scenario.floor_friction_scale": 3.0})
    k_f = round(0.05 / 0.0025)
    p.reset()
    for _ in range(k_f):
        p.step(U)
        assert p.params == DMRParams()
    p.step(U)  # the period starting at k_f h runs on the new floor
    assert p.params == scale_friction(DMRParams(), 3.0)
    assert p.params.force_coulomb == pytest.approx((3 * 4.53, 3 * -4.26))
    assert p.params.mass == 20.0


def test_floor_change_trajectory_equals_a_plain_plant_switched_by_hand():
    k_f = 30
    sc = _plant("floor_change", **{"scenario.floor_time": k_f * 0.0025})
    ref = DMRPlant(DMRParams())
    sc.reset()
    ref.reset()
    for k in range(60):
        if k == k_f:
            ref.set_params(scale_friction(DMRParams(), 2.0))
        np.testing.assert_array_equal(sc.step(U), ref.step(U))


def test_disturbance_appears_only_in_its_window():
    p = _plant("disturbance", **{"scenario.disturbance_start": 0.01,
                                 "scenario.disturbance_length": 0.02,
                                 "scenario.disturbance_force": 7.0,
                                 "scenario.disturbance_torque": -2.0})
    k0, n = 4, 8
    seen = []
    p.reset()
    for k in range(20):
        seen.append(p.disturbance_at(k))
        p.step(U)
        assert p.inner.disturbance == ((7.0, -2.0) if k0 <= k < k0 + n else (0.0, 0.0)), k
    assert sum(s != (0.0, 0.0) for s in seen) == n
    # the effect: the same as a plain plant given the pulse by hand
    q = _plant("disturbance", **{"scenario.disturbance_start": 0.01,
                                 "scenario.disturbance_length": 0.02,
                                 "scenario.disturbance_force": 7.0,
                                 "scenario.disturbance_torque": -2.0})
    ref = DMRPlant(DMRParams())
    q.reset()
    ref.reset()
    for k in range(20):
        ref.set_disturbance(*((7.0, -2.0) if k0 <= k < k0 + n else (0.0, 0.0)))
        np.testing.assert_array_equal(q.step(U), ref.step(U))


def test_noise_has_the_set_std_and_the_true_output_is_clean():
    p = _plant("noise", **{"scenario.noise_std": [0.01, 0.03], "seed": 3})
    ref = DMRPlant(DMRParams())
    p.reset()
    ref.reset()
    ys, ts = [], []
    for _ in range(3000):
        ys.append(p.step(U))
        ts.append(ref.step(U))
    d = np.array(ys) - np.array(ts)
    np.testing.assert_allclose(d.std(axis=0), [0.01, 0.03], rtol=0.06)
    np.testing.assert_allclose(np.array(p.true_y[1:]), np.array(ts), atol=1e-12)
    # in quadrature with plant.noise_std
    q = _plant("noise", **{"scenario.noise_std": [0.03, 0.0], "plant.noise_std": [0.04, 0.0]})
    assert q.noise_std == pytest.approx((0.05, 0.0))


def test_slip_limits_the_wheel_force_and_odometry_reads_the_spinning_wheels():
    fmax = 12.0
    p = _plant("slip", **{"scenario.traction_force": fmax})
    kl, kr = DMRParams().force_gains()
    p.reset()
    y = None
    for _ in range(40):  # full voltage from rest: far above the traction limit
        y = p.step([24.0, 24.0])
        assert abs(kl * p.i_l) <= fmax + 1e-9 and abs(kr * p.i_r) <= fmax + 1e-9
    assert p.slipping == (True, True)
    # the body gets exactly 2 fmax minus friction: v grows at most (2 fmax) / M per second
    assert p.v <= 2 * fmax / 20.0 * 40 * 0.0025 + 1e-9
    # the encoders see the spinning wheels: faster than the body
    assert y[0] > 2.0 * p.v
    assert p.true_y[-1][0] == p.v
    # without slip the same input drives the body much faster
    free = DMRPlant(DMRParams())
    for _ in range(40):
        free.step([24.0, 24.0])
    assert free.v > 3.0 * p.v


def test_slip_with_a_high_limit_is_the_nominal_plant():
    p = _plant("slip", **{"scenario.traction_force": 1e6})
    ref = DMRPlant(DMRParams())
    p.reset()
    ref.reset()
    for _ in range(80):
        y, r = p.step(U), ref.step(U)
    np.testing.assert_allclose(y, r, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(p.pose, ref.pose, atol=1e-9)


def test_live_set_params_keeps_the_scenario():
    p = _plant("mismatch", **{"scenario.mass_scale": 1.5})
    p.set_params(dataclasses.replace(DMRParams(), mass=10.0))
    assert p.params.mass == pytest.approx(15.0)
    p.noise_std = (0.0, 0.0)  # as the plant node does on a live change
    assert p.noise_std == (0.0, 0.0)


def test_narma_uncertainty_scale():
    vals = {"plant.model": "example1", "controller.mode": "paper", "reference.shape": "narma",
            "sample_time": 1.0, "surface.h1": [1.23, 1.23], "surface.h2": [-0.235, -0.235],
            "arnn.ns1": 2.0, "arnn.ns2": 1.85}
    one = factory.build_plant(params.load(None, {**vals, "plant.scenario": "uncertainty"}))
    assert isinstance(one, ScaledNarmaPlant)
    plain = NarmaPlant(1, 2, 0)
    zero = ScaledNarmaPlant(1, 2, 0, scale=0.0)
    nom = Example1Nominal()
    rng = np.random.default_rng(0)
    for _ in range(30):
        u = rng.uniform(-1, 1, 2)
        np.testing.assert_allclose(one.step(u), plain.step(u), atol=1e-12)
        yz = zero.step(u)
        # scale 0: the output is the nominal model's on the same history
        f1n, f2n = nom.evaluate(*zero.regressor(zero.k))
        np.testing.assert_allclose(yz, f1n + f2n @ zero._U(zero.k - zero.d), atol=1e-12)


def test_scenarios_are_validated_against_the_plant():
    with pytest.raises(ParameterError, match=r"plant\.scenario"):
        params.load(None, {"plant.scenario": "uncertainty"})
    with pytest.raises(ParameterError, match=r"plant\.scenario"):
        params.load(None, {"plant.scenario": "slip", "plant.model": "example1",
                           "surface.h1": [1.23, 1.23], "surface.h2": [-0.235, -0.235]})


def test_scenario_wrapper_is_a_plant_for_simulate():
    v = params.load(None, {"plant.scenario": "disturbance", "sim.duration": 0.5,
                           "controller.type": "pi"})
    from arnnedvsc_ros.core.simulation.simulate import simulate

    plant = factory.build_plant(v)
    assert isinstance(plant, ScenarioDMRPlant)
    tr = simulate(factory.build_controller(v), plant, factory.build_reference(v), 200, 0.0025)
    assert np.isfinite(tr.pose).all() and len(plant.true_y) == 201


def test_every_mismatch_scale_defaults_to_no_error_and_scales_its_constant_alone():
    from arnnedvsc_ros.core.simulation.scenarios import SCALED_CONSTANTS

    assert factory.build_plant(params.load(None, {"plant.scenario": "mismatch"})).params \
        == DMRParams()
    nom = replace(DMRParams(), rotor_inertia=(1e-5, 2e-5))
    for name in SCALED_CONSTANTS:
        true = true_params(nom, Scenario(kind="mismatch", **{f"{name}_scale": 1.25}))
        a, b = _fields(true), _fields(nom)
        np.testing.assert_allclose(a[name], 1.25 * np.asarray(b[name]), rtol=1e-15)
        assert all(a[k] == b[k] for k in a if k != name), name


def test_a_wheel_radius_error_is_an_odometry_error():
    # the encoders turn wheel angles into rates with the model's radius: a true wheel 2 %
    # larger rolls 2 % farther than the robot believes
    v = params.load(None, {"plant.scenario": "mismatch", "scenario.wheel_radius_scale": 1.02,
                           "plant.encoder_counts": 1 << 20})
    plant = factory.build_plant(v)
    plant.reset()
    for _ in range(800):
        y = plant.step(U)
    assert y[0] == pytest.approx(plant.v / 1.02, rel=2e-3)
