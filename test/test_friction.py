"""Friction law (38)-(40) and the stick/slip behaviour of the DMR simulator."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from arnnedvsc_ros.core.plants.dmr import DMRPlant
from arnnedvsc_ros.core.plants.dmr_model import dmr_derivative
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.plants.friction import (
    FrictionLaw,
    karnopp_friction,
    nominal_friction,
    slip_friction,
    stick_friction,
)

P = DMRParams()
FORCE = P.force_law()
TORQUE = P.torque_law()
LAWS = [FORCE, TORQUE]
speed = st.floats(min_value=1e-9, max_value=50.0, allow_nan=False)


@pytest.mark.parametrize("law", LAWS)
@given(x=speed)
def test_slip_opposes_motion_with_stribeck_magnitude(law: FrictionLaw, x: float) -> None:
    for sgn, fs, drop in ((1.0, law.coulomb_pos, law.stribeck_pos),
                          (-1.0, law.coulomb_neg, law.stribeck_neg)):
        f = slip_friction(sgn * x, law)
        assert f * sgn > 0.0  # opposes motion
        coulomb_part = abs(f) - law.viscous * x
        assert abs(fs) - abs(drop) - 1e-12 <= coulomb_part <= abs(fs) + 1e-12


def test_slip_limits_and_table_values() -> None:
    # at rest the magnitude is the breakaway value, at speed it has dropped by delta
    assert slip_friction(1e-12, FORCE) == pytest.approx(4.53)
    assert slip_friction(-1e-12, FORCE) == pytest.approx(-4.26)
    assert slip_friction(10.0, FORCE) == pytest.approx(4.53 - 2.07 + 0.47 * 10.0)
    assert slip_friction(-10.0, FORCE) == pytest.approx(-4.26 + 1.76 - 0.47 * 10.0)
    assert slip_friction(-10.0, TORQUE) == pytest.approx(-4.38 + 1.78 - 0.5 * 10.0)
    # one Stribeck length: 1 - e^-1 of the drop is gone
    assert slip_friction(0.1, FORCE) == pytest.approx(4.53 - 2.07 * (1 - math.exp(-1)) + 0.047)


def test_nominal_is_slip_with_zero_at_rest() -> None:
    assert nominal_friction(0.0, FORCE) == 0.0
    for x in (-3.0, -0.01, 0.02, 2.0):
        assert nominal_friction(x, FORCE) == slip_friction(x, FORCE)


def test_stick_band_clips_applied_force() -> None:
    assert stick_friction(3.0, FORCE) == 3.0
    assert stick_friction(9.0, FORCE) == 4.53
    assert stick_friction(-4.3, FORCE) == -4.26
    # inside the band: stiction, outside: slip, whatever the applied force
    assert karnopp_friction(0.2, 1.0, FORCE) == 1.0
    assert karnopp_friction(-0.25, -7.0, FORCE) == -4.26
    assert karnopp_friction(0.3, -7.0, FORCE) == slip_friction(0.3, FORCE)


def test_friction_law_validates_signs() -> None:
    with pytest.raises(ValueError, match="coulomb"):
        FrictionLaw(-1.0, -2.0, 0.1, -0.1, 0.0, 0.1, 0.1)


def _run(plant: DMRPlant, u: tuple[float, float], seconds: float) -> None:
    for _ in range(round(seconds / plant.h)):
        plant.step(u)


def test_stiction_holds_below_breakaway_asymmetrically() -> None:
    # equal voltages: i = (u - e v)/R with e = K_b N / r = 11.25, force = 2 (N K_t / r) i:
    # F = 22.5 u - 253.125 v [N], no torque
    plant = DMRPlant(P)
    _run(plant, (0.2, 0.2), 1.0)  # 4.5 N < f_s+ = 4.53: held
    assert abs(plant.v) < 1e-6 and abs(plant.y - plant.initial_pose[1]) < 1e-6
    assert plant.friction_force == pytest.approx(4.5, rel=1e-3)
    # -4.5 N beyond f_s- = -4.26: breaks away backwards until the back-EMF brake brings the
    # force back to breakaway, F(v) = f_s-
    plant.reset()
    _run(plant, (-0.2, -0.2), 1.0)
    assert plant.v == pytest.approx((-4.5 + 4.26) / 253.125, rel=0.01)
    plant.reset()
    _run(plant, (0.25, 0.25), 1.0)  # 5.625 N > 4.53: forwards
    assert plant.v == pytest.approx((5.625 - 4.53) / 253.125, rel=0.01)
    assert plant.y > plant.initial_pose[1] and abs(plant.x) < 1e-12


def test_breakaway_inside_band_matches_the_literal_model() -> None:
    # from rest under 20 N: while the applied force exceeds breakaway, the plant's stick
    # friction and the paper's clip(applied) are both f_s+: compare with solve_ivp
    plant = DMRPlant(P)
    plant.set_disturbance(20.0, 0.0)
    _run(plant, (0.0, 0.0), 0.05)
    sol = solve_ivp(lambda t, s: dmr_derivative(P, s, (0.0, 0.0), (20.0, 0.0)), (0.0, 0.05),
                    [0.0, 0.0, 0.0, 0.0], rtol=1e-10, atol=1e-12, method="LSODA")
    v = sol.y[0]
    applied = 20.0 + P.force_gains()[0] * (sol.y[2] + sol.y[3])
    assert np.all(applied > 4.53) and np.all(v <= 0.25)  # the regime claimed above
    assert plant.v == pytest.approx(v[-1], rel=1e-3)
    assert plant.friction_force == 4.53


def _energy(pl: DMRPlant) -> float:
    p = pl.params
    return 0.5 * (p.mass * pl.v**2 + p.inertia * pl.w**2 + p.inductance[0] * pl.i_l**2
                  + p.inductance[1] * pl.i_r**2)


def test_passive_with_zero_voltage_everything_decays_to_rest() -> None:
    plant = DMRPlant(P)
    plant.set_state([1.5, -0.8, 2.0, -1.0])
    energies = [_energy(plant)]
    for _ in range(round(3.0 / plant.h)):
        plant.step((0.0, 0.0))
        energies.append(_energy(plant))
    e = np.array(energies)
    assert np.all(np.diff(e) <= 1e-9 * e[0])  # never gains energy
    assert abs(plant.v) < 1e-6 and abs(plant.w) < 1e-6
    assert abs(plant.i_l) < 1e-3 and abs(plant.i_r) < 1e-3
