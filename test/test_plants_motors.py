"""Fast motors and geared rotors: the plant and the nominal models for L/R << h
(core/plants/dmr.py, core/plants/dmr_nominal.py), each against an independent computation.

The robot is the TurtleBot3-class robot of the gallery: 1 kg, r = 0.033 m, L = 0.16 m,
N = 258.5, R = 8.6 ohm, K_b = K_t = 0.0061, 1 mH (L/R = 0.12 ms against h = 2.5 ms), with a
1e-7 kg m^2 rotor (reflected: 258.5^2 1e-7 / 0.033^2 = 6.1 kg per motor).
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from arnnedvsc_ros.core.plants import DMRNominal, DMRParams, DMRPlant, dmr_derivative

H = 0.0025
SMALL = DMRParams(mass=1.0, inertia=0.01, wheel_radius=0.033, wheel_separation=0.16,
                  gear_ratio=(258.5, 258.5), resistance=(8.6, 8.6), back_emf=(0.0061, 0.0061),
                  torque_constant=(0.0061, 0.0061), inductance=(0.001, 0.001),
                  force_coulomb=(0.2, -0.2), force_stribeck=(0.05, -0.05), force_viscous=0.05,
                  torque_coulomb=(0.016, -0.016), torque_stribeck=(0.004, -0.004),
                  torque_viscous=0.002, stick_band=(0.005, 0.03),
                  rotor_inertia=(1e-7, 1e-7))
# unequal motors: the mass matrix couples v and w
UNEQUAL = replace(SMALL, rotor_inertia=(1e-7, 2e-7), resistance=(8.6, 9.4),
                  inductance=(0.001, 0.0013))


def test_the_mass_matrix_is_the_kinetic_energy_of_body_and_rotors():
    rng = np.random.default_rng(1)
    p = UNEQUAL
    m = p.mass_matrix()
    for _ in range(5):
        v, w = rng.uniform(-1, 1, 2)
        half = 0.5 * p.wheel_separation
        rotor_l = p.gear_ratio[0] * (v + half * w) / p.wheel_radius  # rotor speed
        rotor_r = p.gear_ratio[1] * (v - half * w) / p.wheel_radius
        energy = 0.5 * (p.mass * v * v + p.inertia * w * w + p.rotor_inertia[0] * rotor_l ** 2
                        + p.rotor_inertia[1] * rotor_r ** 2)
        x = np.array([v, w])
        assert 0.5 * x @ m @ x == pytest.approx(energy, rel=1e-12)
    # the number: several kilograms against a 1 kg body
    assert SMALL.mass_matrix()[0, 0] == pytest.approx(1.0 + 2 * 258.5 ** 2 * 1e-7 / 0.033 ** 2)


def _plant_vs_solve_ivp(p: DMRParams, substeps: int, periods: int = 12) -> float:
    """Max |error| of [v, w, i_l, i_r] against Radau over ``periods`` periods of random
    voltages held one period each, from a slip state (stiff: L/R = 0.12 ms)."""
    rng = np.random.default_rng(7)
    x0 = np.array([0.12, 0.4, 0.05, 0.02])
    plant = DMRPlant(p, h=H, substeps=substeps)
    plant.set_state(x0)
    x = x0.copy()
    worst = 0.0
    for _ in range(periods):
        u = rng.uniform(4.0, 10.0, 2) * np.array([1.0, 0.7])
        plant.step(u)
        sol = solve_ivp(lambda _t, s, u=u: dmr_derivative(p, s, u), (0.0, H), x,
                        method="Radau", rtol=1e-11, atol=1e-13)
        x = sol.y[:, -1]
        assert abs(x[0]) > p.stick_band[0] and abs(x[1]) > p.stick_band[1]  # slip throughout
        worst = max(worst, float(np.max(np.abs(plant.state - x) / np.array([1, 1, 10, 10]))))
        plant.set_state(x)  # judge each period on its own (a one-period error)
    return worst


@pytest.mark.parametrize("p", [SMALL, UNEQUAL], ids=["equal", "unequal"])
def test_the_plant_integrates_1_mH_motors_at_2_5_ms(p):
    # the linear part (with the 0.12 ms electrical pole) is exact per sub-step; only the
    # friction's variation inside a sub-step is approximated
    err = _plant_vs_solve_ivp(p, 25)
    assert err < 1e-7
    assert _plant_vs_solve_ivp(p, 5) > 4 * err  # the friction part converges with sub-steps


def _frozen_friction_run(p: DMRParams, us: np.ndarray) -> np.ndarray:
    """Y(0..n) of (33)-(36) by Radau, the friction frozen over each period at its value at the
    period's start (the discrete system the zoh model describes), voltages ``us``."""
    fl, tl = p.force_law(), p.torque_law()
    x = np.array([0.5, 0.6, 0.0, 0.0])
    ys = [x[:2].copy()]
    for u in us:
        fr = (fl.nominal(x[0]), tl.nominal(x[1]))

        def rhs(_t, s, u=u, fr=fr):
            # in slip dmr_derivative applies the slip law at s: a disturbance of that law
            # minus the frozen value leaves the frozen friction
            dist = (fl.slip(s[0]) - fr[0], tl.slip(s[1]) - fr[1])
            return dmr_derivative(p, s, u, disturbance=dist)
        x = solve_ivp(rhs, (0.0, H), x, method="Radau", rtol=1e-12, atol=1e-14).y[:, -1]
        ys.append(x[:2].copy())
    return np.array(ys)


@pytest.mark.parametrize("p", [SMALL, UNEQUAL, DMRParams()], ids=["small", "unequal", "paper"])
def test_the_zoh_model_is_exact_on_its_discrete_system(p):
    # voltages held two periods each: the model's U(k-1) = U(k-2)
    rng = np.random.default_rng(3)
    us = np.repeat(rng.uniform([10.0, 2.0], [12.0, 3.0], (6, 2)), 2, axis=0)  # a left turn
    ys = _frozen_friction_run(p, us)
    assert np.all(np.abs(ys) > p.stick_band)  # slip throughout
    m = DMRNominal(p, h=H, form="zoh")
    scale = np.max(np.abs(ys), axis=0)
    for k in range(4, len(us), 2):  # Y(k) with U(k-1) = U(k-2)
        f1, f2 = m.evaluate(ys[[k - 1, k - 2, k - 3]], us[[k - 3]])
        pred = f1 + f2 @ us[k - 2]
        np.testing.assert_allclose(pred / scale, ys[k] / scale, rtol=0, atol=1e-8)


def test_the_reduced_model_is_the_zoh_model_of_a_vanishing_inductance():
    fast = replace(SMALL, inductance=(1e-6, 1e-6), rotor_inertia=(0.0, 0.0))
    z, r = DMRNominal(fast, h=H, form="zoh"), DMRNominal(fast, h=H, form="reduced")
    # the current settles in 1e-7 s: the two-period responses agree to ~L/(R h)
    np.testing.assert_allclose(r.kernel_model().f2, z.kernel_model().f2, rtol=1e-3)
    yp, up = np.array([[0.1, 0.3], [0.1, 0.3], [0.1, 0.3]]), np.zeros((1, 2))
    np.testing.assert_allclose(r.evaluate(yp, up)[0], z.evaluate(yp, up)[0], rtol=1e-3)


def test_the_euler_and_zoh_models_agree_on_the_papers_slow_motor():
    # L/R = 82 ms >> h: the Euler step is a good approximation, F2bar to first order in h
    p = DMRParams()
    e, z = DMRNominal(p, h=H, form="exact"), DMRNominal(p, h=H, form="zoh")
    np.testing.assert_allclose(z.kernel_model().f2, e.kernel_model().f2, rtol=0.05)


def test_the_euler_model_of_a_fast_motor_has_an_unstable_current_pole():
    # a0 = 1 - h R / L = -20.5: why the printed model cannot serve small motors
    assert DMRNominal(SMALL, h=H).coefficients["a0"] == pytest.approx(1 - H * 8.6 / 0.001)
    z = DMRNominal(SMALL, h=H, form="zoh").kernel_model()
    # the zoh model's own poles, of [[A1, C2], [I, 0]]: inside the unit circle
    comp = np.block([[z.a1, z.c2], [np.eye(2), np.zeros((2, 2))]])
    assert np.max(np.abs(np.linalg.eigvals(comp))) < 1.0


def test_rotor_inertia_slows_the_start_but_not_the_steady_speed():
    p0 = replace(SMALL, rotor_inertia=(0.0, 0.0))
    d0 = dmr_derivative(p0, [0.1, 0.0, 0.2, 0.2], [6.0, 6.0])
    d1 = dmr_derivative(SMALL, [0.1, 0.0, 0.2, 0.2], [6.0, 6.0])
    assert d1[0] / d0[0] == pytest.approx(1.0 / SMALL.mass_matrix()[0, 0])
    speeds = []
    for p in (p0, SMALL):
        plant = DMRPlant(p, h=H)
        for _ in range(4000):  # 10 s: far past both time constants
            plant.step([6.0, 6.0])
        speeds.append(plant.v)
    assert speeds[1] == pytest.approx(speeds[0], rel=1e-9)
    assert math.isfinite(speeds[0]) and speeds[0] > 0.05
