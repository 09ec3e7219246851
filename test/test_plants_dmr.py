"""The DMR: continuous model (33)-(41), its simulator, and the nominal model (42)-(44)."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from arnnedvsc_ros import params as prm
from arnnedvsc_ros.core.plants import DMRNominal, DMRParams, DMRPlant, dmr_derivative, euler_step

P = DMRParams()
# unequal motors: R/L differs, so a0 != b0 (the general exact form is needed)
P_ASYM = replace(P, resistance=(1.0, 1.3), inductance=(0.08, 0.09),
                 torque_constant=(0.03, 0.035), back_emf=(0.031, 0.028))
H = 0.0025


def _slip_trajectory(p: DMRParams, rng: np.random.Generator):
    """Three Euler steps from a random state well inside slip; Y(k-3) .. Y(k), U(k-3..k-1)."""
    sgn = rng.choice([-1.0, 1.0], size=2)
    x = np.array([*(sgn * rng.uniform(0.6, 2.5, size=2)), *rng.uniform(-3, 3, size=2)])
    U = rng.uniform(-24.0, 24.0, size=(3, 2))
    xs = [x]
    for j in range(3):
        xs.append(euler_step(p, xs[-1], U[j], H))
    Y = np.array([s[:2] for s in xs])
    assert np.all(np.abs(Y) > 0.25)  # stayed in slip
    return Y, U


@pytest.mark.parametrize("p", [P, P_ASYM], ids=["table1", "unequal-motors"])
def test_exact_nominal_equals_three_euler_steps(p: DMRParams) -> None:
    rng = np.random.default_rng(1)
    exact, trunc = DMRNominal(p, H, "exact"), DMRNominal(p, H, "truncated")
    worst_exact = worst_trunc = 0.0
    for _ in range(200):
        Y, U = _slip_trajectory(p, rng)
        y_past, u_past = Y[[2, 1, 0]], U[[0]]  # Y(k-1), Y(k-2), Y(k-3); U(k-3)
        scale = np.max(np.abs(Y))
        F1, F2 = exact.evaluate(y_past, u_past)
        worst_exact = max(worst_exact, np.max(np.abs(F1 + F2 @ U[1] - Y[3])) / scale)
        F1, F2 = trunc.evaluate(y_past, u_past)
        worst_trunc = max(worst_trunc, np.max(np.abs(F1 + F2 @ U[1] - Y[3])) / scale)
    assert worst_exact < 1e-12
    assert worst_trunc > 1e-3  # the printed (42) drops the a0^2 p(k-3) terms


def test_nominal_coefficients_and_F2() -> None:
    nom = DMRNominal(P, H)
    c = nom.coefficients
    assert c["a0"] == pytest.approx(1 - H / 0.082)
    assert c["a4"] == pytest.approx(H * 0.03 * 30 / (20 * 0.08))
    assert c["b4"] == pytest.approx(H * 0.25 * 0.03 * 30 / (2 * 0.5 * 0.08))
    _, F2 = nom.evaluate(np.ones((3, 2)), np.zeros((1, 2)))
    # F2bar is d Y(k) / d U(k-2): two Euler steps from a fixed state, finite difference
    x0 = np.array([1.0, 0.7, 0.3, -0.2])
    def y_after(u: np.ndarray) -> np.ndarray:
        return euler_step(P, euler_step(P, x0, u, H), np.zeros(2), H)[:2]
    J = np.column_stack([(y_after(e) - y_after(-e)) / 2 for e in np.eye(2)])
    np.testing.assert_allclose(F2, J, rtol=1e-9)
    assert not F2.flags.writeable
    assert F2.shape == (2, 2) and abs(np.linalg.det(F2)) > 0


def test_nominal_rejects_bad_form() -> None:
    with pytest.raises(ValueError, match="nominal_form"):
        DMRNominal(P, H, "printed")


def test_linearisation_eigenvalues_match_equations_md() -> None:
    # deep in slip (Stribeck term e^-50): only the viscous parts remain
    x0 = np.array([5.0, 5.0, 1.0, -1.0])
    eps = 1e-6
    J = np.column_stack([(dmr_derivative(P, x0 + eps * e, (0, 0))
                          - dmr_derivative(P, x0 - eps * e, (0, 0))) / (2 * eps)
                         for e in np.eye(4)])
    eig = np.sort_complex(np.linalg.eigvals(J))
    want = np.sort_complex(np.array([-6.11 + 10.83j, -6.11 - 10.83j, -6.60 + 8.07j,
                                     -6.60 - 8.07j]))
    np.testing.assert_allclose(eig, want, atol=0.01)


def test_circle_equilibrium_voltages() -> None:
    v, w = 1.488, 0.496
    def residual(z: np.ndarray) -> np.ndarray:
        return dmr_derivative(P, [v, w, z[0], z[1]], z[2:])
    z = fsolve(residual, [1.0, -1.0, 18.0, 15.0], xtol=1e-13)
    assert np.max(np.abs(residual(z))) < 1e-9
    assert z[2] == pytest.approx(18.6, abs=0.1) and z[3] == pytest.approx(15.1, abs=0.1)
    # the simulator settles on the same circle from a perturbed slip state
    plant = DMRPlant(P)
    plant.set_state([1.2, 0.7, 0.0, 0.0])
    for _ in range(round(3.0 / H)):
        plant.step(z[2:])
    assert plant.v == pytest.approx(v, abs=1e-6) and plant.w == pytest.approx(w, abs=1e-6)
    assert plant.i_l == pytest.approx(z[0], abs=1e-5)
    # a circle of radius v/w: distance from its centre stays r1 = 3 m after the transient
    x0, y0 = plant.x, plant.y
    cx, cy = x0 - 3.0 * math.sin(plant.theta), y0 + 3.0 * math.cos(plant.theta)
    radii = []
    for _ in range(round(6.0 / H)):
        plant.step(z[2:])
        radii.append(math.hypot(plant.x - cx, plant.y - cy))
    np.testing.assert_allclose(radii, 3.0, atol=2e-5)


def _plant_vs_solve_ivp(substeps: int) -> tuple[float, float]:
    """Max |error| of (state, pose) after 0.5 s at constant voltages, from a slip state."""
    u = np.array([20.0, 12.0])
    x0 = [1.0, 0.6, 0.5, -0.3]
    pose0 = (0.3, -0.2, 0.4)
    T = 0.5
    plant = DMRPlant(P, substeps=substeps, initial_pose=pose0)
    plant.set_state(x0)
    for _ in range(round(T / H)):
        plant.step(u)

    def rhs(_t: float, s: np.ndarray) -> np.ndarray:
        d = dmr_derivative(P, s[:4], u)
        return np.concatenate([d, [s[0] * math.cos(s[6]), s[0] * math.sin(s[6]), s[1]]])

    sol = solve_ivp(rhs, (0.0, T), [*x0, *pose0], rtol=1e-11, atol=1e-12, method="DOP853")
    assert np.all(np.abs(sol.y[:2]) > 0.25)  # a slip segment throughout
    ref = sol.y[:, -1]
    return (float(np.max(np.abs(plant.state - ref[:4]))),
            float(np.max(np.abs(plant.pose - ref[4:]))))


def test_plant_agrees_with_solve_ivp_in_slip() -> None:
    # measured with 25 sub-steps: 1.2e-8 (currents), 5e-9 (pose)
    err_state, err_pose = _plant_vs_solve_ivp(25)
    assert err_state < 5e-8 and err_pose < 2e-8
    # second order in the sub-step: 5x coarser is ~25x worse
    coarse_state, coarse_pose = _plant_vs_solve_ivp(5)
    assert coarse_state / err_state > 15 and coarse_pose / err_pose > 15


def test_from_values_reads_dmr_parameters() -> None:
    assert DMRParams.from_values(prm.defaults()) == P
    vals = prm.defaults() | {"dmr.mass": 25.0, "dmr.force_coulomb": [5.0, -5.0]}
    p = DMRParams.from_values(vals)
    assert p.mass == 25.0 and p.force_coulomb == (5.0, -5.0) and p.inertia == P.inertia
    with pytest.raises(ValueError, match=r"dmr\.mass"):
        DMRParams(mass=0.0)


def test_wheel_convention_and_kinematics() -> None:
    plant = DMRPlant(P)
    plant.set_state([1.0, 0.0, 0.0, 0.0])
    for _ in range(400):
        plant.step((12.0, 12.0))  # symmetric motors, equal voltages: straight along +y
    assert abs(plant.w) < 1e-15 and abs(plant.x) < 1e-12
    assert plant.theta == pytest.approx(math.pi / 2)
    assert plant.y == pytest.approx(plant.wheel_angle_l * P.wheel_radius, rel=1e-12)
    assert plant.wheel_angle_l == pytest.approx(plant.wheel_angle_r, rel=1e-12)
    plant.reset()
    for _ in range(400):
        plant.step((18.0, 12.0))  # left harder: positive (counter-clockwise) turn
    assert plant.w > 0.25 and plant.wheel_rate_l > plant.wheel_rate_r
    assert plant.wheel_rate_l == pytest.approx((plant.v + 0.125 * plant.w) / 0.08)
    assert plant.torque_l == pytest.approx(30 * 0.03 * plant.i_l)
    assert plant.wheel_angle_l - plant.wheel_angle_r == pytest.approx(
        0.25 * (plant.theta - math.pi / 2) / 0.08, rel=1e-9)


def test_set_params_and_disturbance_change_the_dynamics() -> None:
    a, b = DMRPlant(P), DMRPlant(P)
    for pl in (a, b):
        pl.set_state([1.5, 0.5, 0.0, 0.0])
    b.set_params(replace(P, force_viscous=5.0))  # a stickier floor, mid-run
    for _ in range(40):
        a.step((0.0, 0.0))
        b.step((0.0, 0.0))
    assert b.v < a.v - 0.01
    c = DMRPlant(P)
    c.set_state([1.5, 0.5, 0.0, 0.0])
    c.set_disturbance(0.0, 3.0)
    for _ in range(40):
        c.step((0.0, 0.0))
    assert c.w > a.w + 0.01 and c.v == pytest.approx(a.v, abs=1e-3)


def test_noise_is_seeded_and_sized() -> None:
    def run(seed: int) -> np.ndarray:
        pl = DMRPlant(P, noise_std=(0.01, 0.02), rng=seed)
        return np.array([pl.step((0.0, 0.0)) for _ in range(3000)])
    y1, y2, y3 = run(7), run(7), run(8)
    np.testing.assert_array_equal(y1, y2)
    assert not np.array_equal(y1, y3)
    np.testing.assert_allclose(y1.std(axis=0), [0.01, 0.02], rtol=0.1)
    assert np.all(DMRPlant(P).step((0.0, 0.0)) == 0.0)  # no noise: the true output
