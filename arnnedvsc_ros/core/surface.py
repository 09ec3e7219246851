"""The switching surface (4)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def surface(h: np.ndarray, t1: np.ndarray, t2: np.ndarray, s_past: Sequence[np.ndarray],
            e: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
    """S(k) = sum_j H_j S(k-j) + T1 E(k) + T2 E(k-1)   (4).

    ``h`` has shape (d, n) (the diagonals of H_1..H_d), ``t1``/``t2`` shape (n,),
    ``s_past[j]`` is S(k-1-j).
    """
    return np.array(surface_values(np.asarray(h, float).tolist(), np.asarray(t1, float).tolist(),
                                   np.asarray(t2, float).tolist(),
                                   [np.asarray(s, float).tolist() for s in s_past],
                                   np.asarray(e, float).tolist(),
                                   np.asarray(e_prev, float).tolist()))


def surface_values(h: Sequence[Sequence[float]], t1: Sequence[float], t2: Sequence[float],
                   s_past: Sequence[Sequence[float]], e: Sequence[float],
                   e_prev: Sequence[float]) -> list[float]:
    """(4) on plain floats, the controller's hot path: the same arguments as :func:`surface`
    as sequences of floats (``h[j]`` the diagonal of H_{j+1}), the result as a list.

    With n = 2 a numpy operation on a 2-vector costs ~0.7 us, a float operation ~50 ns.
    """
    s = []
    for i in range(len(e)):  # (explicit loops: cheaper than comprehensions on Python 3.11)
        v = t1[i] * e[i] + t2[i] * e_prev[i]
        for hj, sj in zip(h, s_past, strict=False):  # s_past may hold more than d
            v += hj[i] * sj[i]
        s.append(v)
    return s
