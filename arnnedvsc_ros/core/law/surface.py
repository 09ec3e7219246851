"""The switching surface (4)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from arnnedvsc_ros.core.law.law_kernel import surface_into


def surface(h: np.ndarray, t1: np.ndarray, t2: np.ndarray, s_past: Sequence[np.ndarray],
            e: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
    """S(k) = sum_j H_j S(k-j) + T1 E(k) + T2 E(k-1)   (4).

    ``h`` has shape (d, n) (the diagonals of H_1..H_d), ``t1``/``t2`` shape (n,),
    ``s_past[j]`` is S(k-1-j). The law's own (compiled) transcription: core/law/law_kernel.py.
    """
    hm = np.asarray(h, float)
    e = np.asarray(e, float)
    out = np.empty(e.shape[0])
    surface_into(hm, np.asarray(t1, float), np.asarray(t2, float),
                 np.asarray(s_past, float)[:hm.shape[0]], 0, e, np.asarray(e_prev, float), out)
    return out


def schur_roots(h1: float, h2: float) -> np.ndarray:
    """Roots of z^2 - h1 z - h2, the characteristic polynomial of the surface (4) with d = 2."""
    return np.roots([1.0, -h1, -h2])
