"""Samples on the grid of header stamps: a bag's messages matched to the sample they are for.

A topic's messages carry the stamp of the sample they belong to (the plant's time base). The
grid is the stamps of the measured output; every other quantity is put on it by stamp:
exactly where a stamp matches, else linearly between neighbours, never extrapolated.
"""

from __future__ import annotations

import math

import numpy as np


def first_per_stamp(stamps: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sort by stamp and keep each stamp's first occurrence (a re-sent sample counts once)."""
    if stamps.size < 2 or bool(np.all(stamps[1:] > stamps[:-1])):
        return (stamps, *cols)  # the usual case: already in order, nothing to copy
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.ones(len(s), bool)
    keep[1:] = s[1:] != s[:-1]
    return (s[keep], *(c[order][keep] for c in cols))


def last_per_stamp(stamps: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Sort by stamp and keep each stamp's last value (a repeated reference sample wins)."""
    if stamps.size < 2 or bool(np.all(stamps[1:] > stamps[:-1])):
        return (stamps, *cols)
    order = np.argsort(stamps, kind="stable")
    s = stamps[order]
    keep = np.ones(len(s), bool)
    keep[:-1] = s[:-1] != s[1:]
    return (s[keep], *(c[order][keep] for c in cols))


def match(grid: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """Index into sorted unique ``stamps`` of each grid stamp, -1 where absent."""
    if stamps.size == 0:
        return np.full(len(grid), -1)
    i = np.clip(np.searchsorted(stamps, grid), 0, len(stamps) - 1)
    return np.where(stamps[i] == grid, i, -1)


def on_grid(grid: np.ndarray, stamps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Values at the grid stamps: exact where the stamp matches, else linear between
    neighbours, NaN outside the recorded range (no extrapolation)."""
    values = values.reshape(len(values), -1)
    out = np.full((len(grid), values.shape[1]), math.nan)
    if stamps.size == 0:
        return out
    idx = match(grid, stamps)
    exact = idx >= 0
    out[exact] = values[idx[exact]]
    inside = ~exact & (grid >= stamps[0]) & (grid <= stamps[-1])
    if inside.any():
        x = (grid[inside] - stamps[0]).astype(float)
        xp = (stamps - stamps[0]).astype(float)
        for j in range(values.shape[1]):
            out[inside, j] = np.interp(x, xp, values[:, j])
    return out


def yaw(z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The heading of a planar quaternion (0, 0, z, w)."""
    return 2.0 * np.arctan2(z, w)
