"""A plant whose truth is a NARMA model: Y(k+1) = F1(X(k+1)) + F2(X(k+1)) U + Omega(k+1).

Used to run a controller against its own nominal model (no uncertainty: the setting of
Theorem 1) or against the DMR's discrete model (42)-(44), as the paper's Example 3 does.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from arnnedvsc_ros.core.plants.base import NominalModel


class ModelPlant:
    """Steps ``model`` as the true plant. ``input_lag`` as in NarmaPlant: the input recorded
    ``input_lag`` calls ago is the U(k+1-d) acting on Y(k+1) (d-1 for a causal controller,
    0 for the paper's mode). ``disturbance(k)`` is added to Y(k) if given."""

    def __init__(self, model: NominalModel, input_lag: int, initial_output=None,
                 disturbance: Callable[[int], np.ndarray] | None = None) -> None:
        self.model, self.n = model, model.n
        self.input_lag = input_lag
        self._y0 = np.zeros(self.n) if initial_output is None else np.asarray(initial_output, float)
        self.disturbance = disturbance
        self.reset()

    def reset(self) -> np.ndarray:
        m = self.model
        self._y = deque([self._y0.copy()] * m.ny, maxlen=m.ny)  # [-1] newest
        self._u = deque([np.zeros(self.n)] * (m.nu + self.input_lag + 1),
                        maxlen=m.nu + self.input_lag + 1)
        self.k = 0
        return self._y0.copy()

    def step(self, u: np.ndarray) -> np.ndarray:
        m = self.model
        self._u.append(np.asarray(u, float))
        lag = self.input_lag
        y_past = np.array([self._y[-1 - j] for j in range(m.ny)])
        u_past = np.array([self._u[-2 - lag - j] for j in range(m.nu)])
        f1, f2 = m.evaluate(y_past, u_past)
        y = f1 + f2 @ self._u[-1 - lag]
        self.k += 1
        if self.disturbance is not None:
            y = y + self.disturbance(self.k)
        self._y.append(y)
        return y.copy()
