"""A model-based position-velocity observer on the encoder counts (``robot.velocity_estimator:
observer``; beyond the paper, docs/design-notes.md "Learning with the encoders").

Why. An encoder rate is a count difference over one period: its error, (e(k) - e(k-1)) / h
with e the count's quantisation error (uniform over one count q, variance q^2 / 12), is a
count's worth of rate each sample. The count *position* is in error by e alone, and it does
not accumulate. So the observer tracks, per channel of Y = [v, w], the position p (the
measured rates integrated, sum h Y: the counts in Y's units, exactly) and the rate, and
predicts the rate with the nominal discrete model from its own past estimates and the
applied voltages:

    v-(k) = F1bar(v^(k-1), v^(k-2), ..; U(k-d-1), ..) + F2bar U(k-d)   (the model's step)
    p-(k) = p^(k-1) + h v-(k)
    nu    = P(k) - p-(k),   P(k) = P(k-1) + h Y(k)                      (the count position)
    p^(k) = p-(k) + l1 nu,   v^(k) = v-(k) + (l2 / h) nu

The gains place both poles of the error dynamics (I - K C) A, A = [[1, h], [0, 1]],
C = [1, 0], K = [l1, l2 / h], at lambda = exp(-h / tau) (the observer's time constant tau):
its characteristic polynomial is z^2 - (2 - l1 - l2) z + (1 - l1), so l1 = 1 - lambda^2 and
l2 = (1 - lambda)^2 (an alpha-beta tracker whose prediction is the model's instead of a
constant rate). What the model predicts (the response to the voltage) is tracked without lag;
only its error goes through the double pole.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.law.law_kernel import shift_in
from arnnedvsc_ros.core.plants.nominal_kernel import ModelParams, model_eval


class ObserverState(NamedTuple):
    """The observer's state; ``has`` is 1.0 once it started."""

    p: np.ndarray  # (2,) the position estimate p^
    pm: np.ndarray  # (2,) the count position P (the measured rates integrated)
    v: np.ndarray  # (2,) the rate estimate v^(k)
    has: np.ndarray  # (1,)
    yhist: np.ndarray  # (ny, 2) v^(k-1), v^(k-2), .. newest first
    uhist: np.ndarray  # (nu + 1, 2) the applied U(k-d), newest first
    f1: np.ndarray  # (2,) work: F1bar
    f2: np.ndarray  # (2, 2) work: F2bar
    vp: np.ndarray  # (2,) work: the predicted rate v-


def observer_state(ny: int, nu: int) -> ObserverState:
    """A zero :class:`ObserverState` for a model of ``ny`` Y rows and ``nu`` U rows."""
    z = np.zeros
    return ObserverState(z(2), z(2), z(2), z(1), z((ny, 2)), z((nu + 1, 2)), z(2),
                         z((2, 2)), z(2))


def observer_gains(h: float, tau: float) -> tuple[float, float]:
    """(l1, l2) placing both poles of the error dynamics at exp(-h / tau) (module docstring)."""
    lam = math.exp(-h / tau)
    return 1.0 - lam * lam, (1.0 - lam) ** 2


@njit
def correct(os: ObserverState, h: float, l1: float, l2: float, y: np.ndarray,
            v_pred: np.ndarray) -> None:
    """The observer's step on the measured rate ``y`` and the predicted rate ``v_pred``."""
    for c in range(2):
        os.pm[c] += h * y[c]
        p_pred = os.p[c] + h * v_pred[c]
        nu = os.pm[c] - p_pred
        os.p[c] = p_pred + l1 * nu
        os.v[c] = v_pred[c] + (l2 / h) * nu


@njit
def observe(os: ObserverState, model: ModelParams, h: float, l1: float, l2: float,
            y: np.ndarray, u_applied: np.ndarray) -> None:
    """One sample: ``y`` the measured Y(k), ``u_applied`` U(k-d) (the input that acts on
    Y(k) through F2bar); the estimate is left in ``os.v``."""
    nu = os.uhist.shape[0] - 1
    if os.has[0] == 0.0:  # start at the measurement, its histories at rest there
        for j in range(os.yhist.shape[0]):
            os.yhist[j, 0], os.yhist[j, 1] = y[0], y[1]
        os.v[0], os.v[1], os.has[0] = y[0], y[1], 1.0
        os.p[:] = 0.0
        os.pm[:] = 0.0
        shift_in(os.uhist, u_applied)
        return
    shift_in(os.uhist, u_applied)
    model_eval(model, os.yhist, os.uhist[1:nu + 1], os.f1, os.f2)
    f1, f2, ua, vp = os.f1, os.f2, os.uhist[0], os.vp
    vp[0] = f1[0] + f2[0, 0] * ua[0] + f2[0, 1] * ua[1]
    vp[1] = f1[1] + f2[1, 0] * ua[0] + f2[1, 1] * ua[1]
    correct(os, h, l1, l2, y, vp)
    shift_in(os.yhist, os.v)
