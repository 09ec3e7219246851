"""Properties of the switching law from the paper's Theorem 1, Lemma 1 and Remark 5."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from arnnedvsc_ros.core.law.arnnedvsc import sigma_blend
from arnnedvsc_ros.core.law.dvsc import g_coefficients, gain_interval, s_star, switching_gain

alphas = st.floats(1e-4, 0.5)
mus = st.floats(1e-4, 0.9)
betas = st.floats(1e-4, 10.0)


def _feasible(alpha: float, mu: float) -> bool:
    return 1.0 - mu * (1 + alpha) ** 2 / (1 - alpha) ** 2 > 1e-3


@settings(max_examples=400, deadline=None)
@given(alpha=alphas, mu=mus, beta=betas, excess=st.floats(1e-3, 1e3),
       c1=st.floats(1e-3, 1.99), c2=st.floats(1e-3, 1.0), c3=st.floats(1e-3, 1e3))
def test_shifted_gain_lies_strictly_inside_the_convergent_interval(alpha, mu, beta, excess,
                                                                   c1, c2, c3):
    if not _feasible(alpha, mu):
        return
    s_norm = s_star(alpha, mu, beta) * (1.0 + excess)
    xi1, xi2 = gain_interval(s_norm, alpha, mu, beta)
    xi = switching_gain(s_norm, alpha, mu, beta, c1, c2, c3, "shifted")
    assert xi1 < xi < xi2
    # c1 = 2 reaches xi2 only as c2 exp(-c3 ||S||) underflows: never beyond it (but rounding).
    xi_top = switching_gain(s_norm, alpha, mu, beta, 2.0, c2, c3, "shifted")
    assert xi1 < xi_top <= xi2 * (1 + 1e-12)


@settings(max_examples=400, deadline=None)
@given(alpha=alphas, mu=mus, beta=betas, ratio=st.floats(0.01, 100.0))
def test_discriminant_positive_exactly_outside_s_star(alpha, mu, beta, ratio):
    """Lemma 1: g1^2 - g2 > 0 iff ||S|| > S*."""
    if not _feasible(alpha, mu) or abs(ratio - 1.0) < 1e-6:
        return
    s_norm = s_star(alpha, mu, beta) * ratio
    g1, g2 = g_coefficients(s_norm, alpha, mu, beta)
    # g1 must also be positive for the interval to be of positive gains.
    assert (g1 * g1 - g2 > 0.0 and g1 > 0.0) == (ratio > 1.0)


def test_literal_print_leaves_the_interval_for_c1_above_one():
    """The printed xi = g1 + c1 r f exceeds xi2 when c1 f > 1 (Example 3 uses c1 = 1.1)."""
    alpha, mu, beta = 0.001, 0.003, 0.005
    s_norm = 10 * s_star(alpha, mu, beta)
    _, xi2 = gain_interval(s_norm, alpha, mu, beta)
    assert switching_gain(s_norm, alpha, mu, beta, 1.1, 0.98, 400.0, "literal") > xi2
    assert switching_gain(s_norm, alpha, mu, beta, 1.1, 0.98, 400.0, "shifted") < xi2


def test_no_switching_inside_s_star():
    alpha, mu, beta = 0.001, 0.003, 0.005
    assert switching_gain(0.5 * s_star(alpha, mu, beta), alpha, mu, beta, 1, 0.98, 400) == 0.0


@given(ns2=st.floats(0.01, 10.0), width=st.floats(1e-3, 10.0))
def test_sigma_is_continuous_at_both_thresholds_and_monotone(ns2, width):
    ns1 = ns2 + width
    eps = 1e-9 * ns1
    jump = 2 * eps / width + 1e-12  # a continuous ramp of slope 1/width moves this much
    assert abs(sigma_blend(ns1 - eps, ns1, ns2) - sigma_blend(ns1 + eps, ns1, ns2)) <= jump
    assert abs(sigma_blend(ns2 - eps, ns1, ns2) - sigma_blend(ns2 + eps, ns1, ns2)) <= jump
    grid = np.linspace(0, 2 * ns1, 101)
    vals = [sigma_blend(s, ns1, ns2) for s in grid]
    assert all(a >= b for a, b in itertools.pairwise(vals))
    assert vals[0] == 1.0 and vals[-1] == 0.0
