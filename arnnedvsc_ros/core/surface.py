"""The switching surface (4)."""

from __future__ import annotations

import numpy as np


def surface(h: np.ndarray, t1: np.ndarray, t2: np.ndarray, s_past: list[np.ndarray],
            e: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
    """S(k) = sum_j H_j S(k-j) + T1 E(k) + T2 E(k-1)   (4).

    ``h`` has shape (d, n) (the diagonals of H_1..H_d), ``t1``/``t2`` shape (n,),
    ``s_past[j]`` is S(k-1-j).
    """
    s = t1 * e + t2 * e_prev
    for j in range(h.shape[0]):
        s = s + h[j] * s_past[j]
    return s
