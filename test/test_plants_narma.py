"""NARMA Examples 1-2 (28)-(32), checked against a second, hand-written transcription."""

from math import cos, sin

import numpy as np
import pytest

from arnnedvsc_ros.core.plants import Example1Nominal, NarmaPlant, narma_output, true_parts


def hand(Y: dict, U: dict, k: int, example: int = 1, uncertain: bool = True) -> np.ndarray:
    """Y(k) straight from the paper's text; Y, U map time -> pair; d = 2."""
    def y1(j): return Y[k - j][0]
    def y2(j): return Y[k - j][1]
    def u1(j): return U.get(k - j, (0.0, 0.0))[0]
    def u2(j): return U.get(k - j, (0.0, 0.0))[1]
    d11 = 1 + y1(1) ** 2 + y2(2) ** 2 + y1(3) ** 2
    d12 = 1 + y2(1) ** 2 + y1(2) ** 2 + y2(3) ** 2
    f11 = 0.75 * y1(1) * y1(2) / d11 + 0.35 * sin(y1(1) + y1(2))
    f12 = 1.5 * y2(1) * y2(2) / d12
    f211 = 1.4 + 0.3 * cos(0.5 * u1(3) * u2(3) - y1(1) * y2(2)) - 0.3 * y1(1)
    f212 = 0.45 - 0.3 * sin(0.25 * u1(4) * u2(3) - 0.27 * y1(2) * y2(1)) - 0.3 * y1(1)
    f221 = 0.56 + 0.45 * sin(0.33 * u1(3) * u2(4) - 0.22 * y1(1) * y2(2)) + 0.35 * y2(1)
    f222 = 1.6 - 0.3 * cos(0.25 * u1(4) * u2(3) + y1(2) * y2(1)) - 0.32 * y1(2)
    if uncertain:
        f11 *= 1 + 0.48 * cos(0.2 * y2(3) - 0.12 * u1(3))
        f12 *= 1 + 0.78 * sin(0.22 * y1(2) + 0.15 * u2(4))
        f211 *= 1 + 0.77 * sin(0.2 * u2(3) + 0.12 * y2(1))
        f212 *= 1 + 0.73 * sin(0.17 * u1(3) - 0.18 * y2(3))
        f221 *= 1 + 0.75 * sin(0.22 * u2(4) - 0.2 * y1(2))
        f222 *= 1 + 0.75 * sin(0.22 * u1(4) - 0.2 * u2(3))
    out = np.array([f11 + f211 * u1(2) + f212 * u2(2), f12 + f221 * u1(2) + f222 * u2(2)])
    if uncertain:
        out += [0.2, 0.25] if k <= 350 else [0.25, 0.2]
    if example == 2:
        out += [0.25 * y2(3) * u1(3), 0.25 * y1(2) * u2(2)]
    return out


def _random_history(rng: np.random.Generator, k: int = 10) -> tuple[dict, dict]:
    Y = {k - j: tuple(rng.uniform(-2, 2, 2)) for j in (1, 2, 3)}
    U = {k - j: tuple(rng.uniform(-2, 2, 2)) for j in (2, 3, 4)}
    return Y, U


def _regressor(Y: dict, U: dict, k: int) -> tuple[np.ndarray, np.ndarray]:
    return np.array([Y[k - 1], Y[k - 2], Y[k - 3]]), np.array([U[k - 3], U[k - 4]])


def test_nominal_is_the_plant_without_uncertainty_or_disturbance() -> None:
    rng = np.random.default_rng(3)
    nom = Example1Nominal()
    for _ in range(50):
        Y, U = _random_history(rng)
        F1, F2 = nom.evaluate(*_regressor(Y, U, 10))
        assert F1.shape == (2,) and F2.shape == (2, 2)
        np.testing.assert_allclose(F1 + F2 @ U[8], hand(Y, U, 10, uncertain=False), rtol=1e-13)
        # and with the acting input zero, F1 alone
        U0 = dict(U) | {8: (0.0, 0.0)}
        np.testing.assert_allclose(F1, hand(Y, U0, 10, uncertain=False), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("example", [1, 2])
def test_true_output_matches_hand_transcription(example: int) -> None:
    rng = np.random.default_rng(4)
    for k in (10, 351):  # both sides of the disturbance switch
        Y, U = _random_history(rng, k)
        y_past, u_past = _regressor(Y, U, k)
        np.testing.assert_allclose(narma_output(example, y_past, u_past, U[k - 2], k),
                                   hand(Y, U, k, example), rtol=1e-13)


def test_example2_adds_exactly_its_extra_terms() -> None:
    rng = np.random.default_rng(5)
    Y, U = _random_history(rng)
    y_past, u_past = _regressor(Y, U, 10)
    diff = narma_output(2, y_past, u_past, U[8], 10) - narma_output(1, y_past, u_past, U[8], 10)
    np.testing.assert_allclose(diff, [0.25 * Y[7][1] * U[7][0], 0.25 * Y[8][0] * U[8][1]],
                               rtol=1e-12)
    F1a, F2a, _ = true_parts(1, y_past, u_past, 10)
    F1b, F2b, _ = true_parts(2, y_past, u_past, 10)
    assert F2b[0, 0] == F2a[0, 0] and F2b[1, 0] == F2a[1, 0] and F1b[1] == F1a[1]


@pytest.mark.parametrize("example,lag", [(1, 1), (2, 0)])
def test_plant_sequence_matches_hand_recursion(example: int, lag: int) -> None:
    rng = np.random.default_rng(6)
    plant = NarmaPlant(example, input_lag=lag, initial_output=(2.5, -2.5))
    Y = {-1: (2.5, -2.5), -2: (2.5, -2.5), -3: (2.5, -2.5)}
    U: dict = {}
    Y[0] = tuple(hand(Y, U, 0, example))
    np.testing.assert_allclose(plant.reset(), Y[0], rtol=1e-13)
    for j in range(360):  # crosses k = 350
        u = rng.uniform(-0.3, 0.3, 2)
        # call j's input is the paper's U(j + 1 - d + lag) = U(j - 1 + lag)
        U[j - 1 + lag] = tuple(u)
        Y[j + 1] = tuple(hand(Y, U, j + 1, example))
        np.testing.assert_allclose(plant.step(u), Y[j + 1], rtol=1e-10, atol=1e-12)
        assert plant.k == j + 1


@pytest.mark.parametrize("lag", [0, 1, 2])
def test_input_lag_first_affected_output(lag: int) -> None:
    j0 = 5
    base, kicked = NarmaPlant(1, input_lag=lag), NarmaPlant(1, input_lag=lag)
    base.reset(), kicked.reset()
    first = None
    for j in range(12):
        a = base.step((0.0, 0.0))
        b = kicked.step((1.0, 0.5) if j == j0 else (0.0, 0.0))
        if first is None and not np.array_equal(a, b):
            first = j + 1  # index of the output Y(j+1) returned by call j
    assert first == j0 + 1 + lag


def test_uncertainty_is_true_minus_nominal() -> None:
    plant = NarmaPlant(1)
    plant.reset()
    for u in ([0.3, -0.2], [0.1, 0.4], [-0.5, 0.2], [0.2, 0.2]):
        plant.step(u)
    y_past, u_past = plant.regressor()
    dF1, dF2, omega = plant.uncertainty()
    F1, F2 = Example1Nominal().evaluate(y_past, u_past)
    T1, T2, _ = true_parts(1, y_past, u_past, plant.k + 1)
    np.testing.assert_allclose(F1 + dF1, T1, rtol=1e-14)
    np.testing.assert_allclose(F2 + dF2, T2, rtol=1e-14)
    np.testing.assert_array_equal(omega, [0.2, 0.25])


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="example"):
        NarmaPlant(3)
    with pytest.raises(ValueError, match="input_lag"):
        NarmaPlant(1, input_lag=-1)
