"""What the controllers and the simulator need from a plant model.

Index conventions (paper form (1)-(3), n outputs, delay d):

    Y(k) = F1(X(k)) + F2(X(k)) U(k-d) + Omega(k)
    X(k) = [Y(k-1) ... Y(k-ny), U(k-d-1) ... U(k-d-nu)]

A regressor is passed as two arrays:

* ``y_past`` of shape (ny, n): row j is Y(k-1-j);
* ``u_past`` of shape (nu, n): row j is U(k-d-1-j).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class NominalModel(Protocol):
    """The known part F1bar, F2bar of a NARMA model: what the controller believes."""

    n: int
    ny: int
    nu: int
    d: int

    def evaluate(self, y_past: np.ndarray, u_past: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (F1bar(X) of shape (n,), F2bar(X) of shape (n, n))."""
        ...


class Plant(Protocol):
    """A simulated true plant, stepped once per sample period.

    ``reset()`` returns the measured output Y(0); ``step(u)`` applies the controller's newest
    voltage/input ``u`` and returns the measured Y(k+1). Which past input acts on Y(k+1)
    is the plant's business (a physical plant holds ``u`` over the period; a NARMA plant uses
    the input of its lag).
    """

    n: int

    def reset(self) -> np.ndarray: ...

    def step(self, u: np.ndarray) -> np.ndarray: ...
