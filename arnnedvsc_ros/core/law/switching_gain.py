"""The scalars of the switching term, compiled: S* of (14), g1 and g2 of Theorem 1
(12)-(13), the switching gain xi of (15) and ARNNEDVSC's learning blend sigma(||S||). The
law's step (core/law/law_kernel.py) and the Python law (core/law/dvsc.py, arnnedvsc.py)
evaluate these same functions."""

from __future__ import annotations

import math

from arnnedvsc_ros.core.jit import njit


@njit
def s_star_of(alpha: float, mu: float, beta: float) -> float:
    """S* of (14)."""
    gamma = 1.0 - mu * (1.0 + alpha) ** 2 / (1.0 - alpha) ** 2
    return 2.0 * (1.0 + alpha) * beta / ((1.0 - alpha) * gamma)


@njit
def g_coefficients_of(s_norm: float, alpha: float, mu: float, beta: float
                      ) -> tuple[float, float]:
    """g1, g2 of Theorem 1 (12)-(13) (core/law/dvsc.py ``g_coefficients``)."""
    om = 1.0 - alpha
    g1 = om * om * s_norm / ((1.0 + alpha) * beta) - om
    g2 = om * om * (beta * beta + mu * s_norm * s_norm) / (beta * beta)
    return g1, g2


@njit
def sigma_of(s_norm: float, ns1: float, ns2: float) -> float:
    """The learning blend sigma(||S||) (core/law/arnnedvsc.py ``sigma_blend``)."""
    if s_norm < ns2:
        return 1.0
    if s_norm > ns1:
        return 0.0
    return (ns1 - s_norm) / (ns1 - ns2)


@njit
def switching_gain_of(s_norm: float, alpha: float, mu: float, beta: float, c1: float,
                      c2: float, c3: float, literal: bool) -> float:
    """xi of (15), 0 when g1^2 - g2 <= 0 (core/law/dvsc.py ``switching_gain``)."""
    g1, g2 = g_coefficients_of(s_norm, alpha, mu, beta)
    disc = g1 * g1 - g2
    if disc <= 0.0:
        return 0.0
    r = math.sqrt(disc)
    f = 1.0 - c2 * math.exp(-c3 * s_norm)
    base = g1 if literal else g1 - r
    return base + c1 * r * f
