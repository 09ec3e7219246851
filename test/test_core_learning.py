"""The RNN's learning laws (17)-(21): the projection bound, and learning that actually learns."""

import math

import numpy as np
import pytest

from arnnedvsc_ros.core.network.rnn import RNN, LearningRates


def _drive(rnn: RNN, steps: int, seed: int) -> float:
    """Feed random inputs and surfaces; return the largest ||W3||_F seen."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(steps):
        x = np.concatenate((rng.normal(0, 3, 4), [1.0]))
        s = rng.normal(0, 2, 2)
        st = rnn.forward(x, s, float(np.linalg.norm(s)))
        rnn.update(st)
        rnn.advance(st)
        worst = max(worst, float(np.linalg.norm(rnn.W3)))
        assert np.isfinite(rnn.W1).all() and np.isfinite(rnn.W2).all()
    return worst


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_projection_keeps_w3_inside_sqrt_m_with_large_learning_rates(seed):
    m = 6
    rates = LearningRates(gamma=np.array([0.5, 0.5, 5.0, 0.5]), eta=np.full(4, 0.01), kappa=0.5)
    rnn = RNN(2, m, rates, seed=seed, w2_init_scale=1.0)
    assert _drive(rnn, 5000, seed) < math.sqrt(m)


def test_the_unclamped_print_would_leave_the_ball():
    """Without the discrete-time clamp the printed projection lets ||W3|| pass sqrt(m): the
    test above is not vacuous."""
    m = 6
    rates = LearningRates(gamma=np.array([0.5, 0.5, 5.0, 0.5]), eta=np.full(4, 0.01), kappa=0.5)

    rnn = RNN(2, m, rates, seed=0, w2_init_scale=1.0)
    # Re-implement (20) literally for W3 and compare the norm growth.
    rng = np.random.default_rng(0)
    W3 = np.zeros((m, m))
    worst = 0.0
    for _ in range(5000):
        x = np.concatenate((rng.normal(0, 3, 4), [1.0]))
        s = rng.normal(0, 2, 2)
        st = rnn.forward(x, s, float(np.linalg.norm(s)))
        L3 = rates.gamma[2] * np.outer(st.phi_prev, st.v)
        inc = L3 - rates.eta[2] * W3
        n3 = np.linalg.norm(W3)
        t = float(np.sum(inc * W3))
        pr = t / (rates.kappa + n3 * n3) if (n3 >= math.sqrt(m) and t > 0) else 0.0
        W3 = W3 + inc - pr * W3
        worst = max(worst, float(np.linalg.norm(W3)))
        rnn.update(st)
        rnn.advance(st)
    assert worst > math.sqrt(m)


def test_zero_initial_w2_never_learns_and_random_does():
    """equations.md section 4: with W2(0) = 0, Phi == 0 and nothing is learned."""
    rates = LearningRates(gamma=np.full(4, 0.01), eta=np.full(4, 0.01), kappa=0.5)
    s = np.array([0.5, -0.3])
    x = np.array([1.0, 0.5, 2.0, -1.0, 1.0])
    dead = RNN(2, 6, rates, seed=0, w2_init_scale=1e-300)
    dead.W2[:] = 0.0
    live = RNN(2, 6, rates, seed=0, w2_init_scale=0.5)
    for rnn in (dead, live):
        for _ in range(50):
            st = rnn.forward(x, s, float(np.linalg.norm(s)))
            rnn.update(st)
            rnn.advance(st)
    assert np.allclose(dead.W1, 0.0, atol=1e-12)
    assert np.linalg.norm(live.W1) > 1e-3
