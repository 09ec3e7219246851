"""The NARMA plants of Examples 1 and 2, (28)-(32) (equations.md §8).

    Y(k) = F1(X(k)) + F2(X(k)) U(k-d) + Omega(k),  d = 2, ny = 3, nu = 2,
    X(k) = [Y(k-1), Y(k-2), Y(k-3), U(k-3), U(k-4)]

In the formulas u(k-3) = U(k-d-1) and u(k-4) = U(k-d-2); Example 2's u(k-2) = U(k-d).
The nominal parts are the f's, the true plant multiplies each by (1 + Delta f).

Example 2 (choice): its extra terms are added to the *true* output outside the (1 + Delta f)
factors: 0.25 y2(k-3) u1(k-3) to F1[0] and 0.25 y1(k-2) u2(k-2) to Y[1], the latter written
as F2[1, 1] += 0.25 y1(k-2) since u2(k-2) is the acting input U(k-d). So Example 2's
output minus Example 1's, on the same history, is exactly those two terms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .nominal_kernel import MODEL_EXAMPLE1, ModelParams, example1_model, model_params


def _nominal(y: Sequence[float], u: Sequence[float]) -> tuple[float, float, float, float,
                                                             float, float]:
    """f11, f12, f211, f212, f221, f222 of (28)-(29) (the compiled ``example1_model``).

    ``y`` = (y1(k-1), y2(k-1), y1(k-2), y2(k-2), y1(k-3), y2(k-3)),
    ``u`` = (u1(k-3), u2(k-3), u1(k-4), u2(k-4)).
    """
    f1, f2 = np.empty(2), np.empty((2, 2))
    example1_model(np.reshape(np.asarray(y, float), (3, 2)),
                   np.reshape(np.asarray(u, float), (2, 2)), f1, f2)
    return (float(f1[0]), float(f1[1]), float(f2[0, 0]), float(f2[0, 1]), float(f2[1, 0]),
            float(f2[1, 1]))


def _deltas(y: Sequence[float], u: Sequence[float]) -> tuple[float, float, float, float,
                                                            float, float]:
    """Delta f11, f12, f211, f212, f221, f222 of (30); arguments as in :func:`_nominal`."""
    _, y21, y12, _, _, y23 = y
    u13, u23, u14, u24 = u
    return (0.48 * math.cos(0.2 * y23 - 0.12 * u13),
            0.78 * math.sin(0.22 * y12 + 0.15 * u24),
            0.77 * math.sin(0.2 * u23 + 0.12 * y21),
            0.73 * math.sin(0.17 * u13 - 0.18 * y23),
            0.75 * math.sin(0.22 * u24 - 0.2 * y12),
            0.75 * math.sin(0.22 * u14 - 0.2 * u23))


def disturbance(k: int) -> np.ndarray:
    """Omega(k) of (31): [0.2, 0.25] for k <= 350, [0.25, 0.2] after."""
    return np.array([0.2, 0.25]) if k <= 350 else np.array([0.25, 0.2])


def _flat(y_past: np.ndarray, u_past: np.ndarray) -> tuple[list[float], list[float]]:
    return (np.asarray(y_past, dtype=float)[:3].ravel().tolist(),
            np.asarray(u_past, dtype=float)[:2].ravel().tolist())


def true_parts(example: int, y_past: np.ndarray, u_past: np.ndarray,
               k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F1, F2, Omega) of the true plant at X(k): Y(k) = F1 + F2 U(k-d) + Omega.

    ``y_past`` rows Y(k-1), Y(k-2), Y(k-3); ``u_past`` rows U(k-3), U(k-4).
    """
    if example not in (1, 2):
        raise ValueError(f"NARMA example must be 1 or 2, got {example}")
    y, u = _flat(y_past, u_past)
    f11, f12, f211, f212, f221, f222 = _nominal(y, u)
    e11, e12, e211, e212, e221, e222 = _deltas(y, u)
    F1 = [f11 * (1.0 + e11), f12 * (1.0 + e12)]
    F2 = [[f211 * (1.0 + e211), f212 * (1.0 + e212)],
          [f221 * (1.0 + e221), f222 * (1.0 + e222)]]
    if example == 2:  # (32)
        F1[0] += 0.25 * y[5] * u[0]  # 0.25 y2(k-3) u1(k-3)
        F2[1][1] += 0.25 * y[2]  # 0.25 y1(k-2) u2(k-2), u2(k-2) acting
    return np.array(F1), np.array(F2), disturbance(k)


def narma_output(example: int, y_past: np.ndarray, u_past: np.ndarray, u_act: Sequence[float],
                 k: int) -> np.ndarray:
    """Y(k) of the true plant (28)-(32) given X(k) and the acting input U(k-d)."""
    F1, F2, omega = true_parts(example, y_past, u_past, k)
    return F1 + F2 @ np.asarray(u_act, dtype=float) + omega


class Example1Nominal:
    """The controller's model of Examples 1-2: the f's of (28)-(29) without Delta f, Omega.

    n = 2, ny = 3, nu = 2, d = 2; ``y_past`` rows Y(k-1..k-3), ``u_past`` rows U(k-3), U(k-4).
    """

    n = 2
    ny = 3
    nu = 2
    d = 2

    def evaluate(self, y_past: np.ndarray, u_past: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F1bar(X), F2bar(X)) of (28)-(29) (the compiled ``example1_model``)."""
        f1, f2 = np.empty(2), np.empty((2, 2))
        example1_model(np.asarray(y_past, float), np.asarray(u_past, float), f1, f2)
        return f1, f2

    def kernel_model(self) -> ModelParams:
        """The compiled model's record (core/plants/nominal_kernel.py; no constants)."""
        return model_params(MODEL_EXAMPLE1)


class NarmaPlant:
    """The true plant of Example 1 or 2 as a :class:`Plant`.

    Call j of ``step(u)`` records u_j and returns Y(j+1). The input acting on Y(j+1), the
    paper's U(j+1-d), is u_{j - input_lag}: ``input_lag = d - 1`` (default) for the causal
    controller, whose U(k) computed at time k acts on Y(k+d); 0 for the paper's mode, whose
    call at time k supplies U(k+1-d) after Y(k) is known. The regressor's U entries are the
    inputs recorded before the acting one; inputs before the first call are 0.

    ``reset()`` (choice): Y(-1), Y(-2), Y(-3) are ``initial_output`` and Y(0) is the plant's
    own output F1(X(0)) + F2(X(0)) U(-d) + Omega(0) with zero inputs: the paper gives the
    initial conditions at k0 = -1, -2, -3, so Y(0) is the first computed output.
    """

    n = 2
    ny = 3
    nu = 2

    def __init__(self, example: int = 1, d: int = 2, input_lag: int | None = None,
                 initial_output: Sequence[float] = (0.0, 0.0)) -> None:
        if example not in (1, 2):
            raise ValueError(f"plant.model: NARMA example must be 1 or 2, got {example}")
        if int(d) < 1:
            raise ValueError(f"NarmaPlant: d must be >= 1, got {d}")
        self.example, self.d = int(example), int(d)
        self.input_lag = self.d - 1 if input_lag is None else int(input_lag)
        if self.input_lag < 0:
            raise ValueError(f"NarmaPlant: input_lag must be >= 0, got {input_lag}")
        y0 = [float(x) for x in initial_output]
        if len(y0) != 2:
            raise ValueError("plant.initial_output needs 2 values")
        self.initial_output = (y0[0], y0[1])
        self.reset()

    def _U(self, m: int) -> np.ndarray:
        """The paper's U(m) = u_{m + d - 1 - input_lag}; 0 before the first call."""
        j = m + self.d - 1 - self.input_lag
        return self._u[j] if 0 <= j < len(self._u) else np.zeros(2)

    def _Y(self, m: int) -> np.ndarray:
        return self._y[m + 3]  # _y[0] is Y(-3)

    def regressor(self, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """X(k) as (y_past, u_past); default k = the next output's index."""
        k = self.k + 1 if k is None else k
        y_past = np.array([self._Y(k - 1), self._Y(k - 2), self._Y(k - 3)])
        u_past = np.array([self._U(k - self.d - 1), self._U(k - self.d - 2)])
        return y_past, u_past

    def _output(self, k: int) -> np.ndarray:
        y_past, u_past = self.regressor(k)
        return narma_output(self.example, y_past, u_past, self._U(k - self.d), k)

    def uncertainty(self, k: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Delta F1, Delta F2, Omega) at X(k): true minus nominal; default the next k."""
        k = self.k + 1 if k is None else k
        y_past, u_past = self.regressor(k)
        F1, F2, omega = true_parts(self.example, y_past, u_past, k)
        F1n, F2n = Example1Nominal().evaluate(y_past, u_past)
        return F1 - F1n, F2 - F2n, omega

    def reset(self) -> np.ndarray:
        """Initial outputs at k = -1, -2, -3, no inputs; returns Y(0)."""
        y0 = np.array(self.initial_output)
        self._y: list[np.ndarray] = [y0.copy(), y0.copy(), y0.copy()]
        self._u: list[np.ndarray] = []
        self.k = -1
        return self._advance()

    def _advance(self) -> np.ndarray:
        y = self._output(self.k + 1)
        self._y.append(y)
        self.k += 1
        return y.copy()

    def step(self, u: Sequence[float]) -> np.ndarray:
        """Record ``u``; return Y(k+1), driven by the input recorded ``input_lag`` calls ago."""
        self._u.append(np.array([float(u[0]), float(u[1])]))
        return self._advance()

    @property
    def outputs(self) -> np.ndarray:
        """Every output so far, Y(-3) .. Y(k), shape (k + 4, 2)."""
        return np.array(self._y)
