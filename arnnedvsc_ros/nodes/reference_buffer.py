"""The controller's reference samples by stamp, without rclpy: Y_d looked up exactly where the
samples lie on the plant's grid, else interpolated linearly, never extrapolated."""

from __future__ import annotations

import bisect
from collections.abc import Sequence

import numpy as np

# samples kept (41 s at 400 Hz): a path paused behind its clock (controller.hold_recovery)
# is read up to ReferencePace.max_lag in the past
CAPACITY = 16384


class ReferenceBuffer:
    """[v_d, w_d] by stamp [ns]: stamps in time order, a repeated stamp's newest value wins,
    at most ``capacity`` samples (the oldest go)."""

    def __init__(self, h: float, capacity: int = CAPACITY) -> None:
        self.step_ns = round(h * 1e9)
        self.capacity = capacity
        self.keys: list[int] = []
        self.values: dict[int, tuple[float, float]] = {}
        self.interpolated = 0

    def __len__(self) -> int:
        return len(self.keys)

    def add(self, ns: int, v: float, w: float) -> bool:
        """Store a sample; False (not stored) if it is older than the whole buffer."""
        keys = self.keys
        if keys and ns < keys[0]:
            return False
        if keys and ns <= keys[-1]:
            if ns not in self.values:
                bisect.insort(keys, ns)
            self.values[ns] = (v, w)
            return True
        keys.append(ns)
        self.values[ns] = (v, w)
        if len(keys) > self.capacity:
            for old in keys[:len(keys) - self.capacity]:
                del self.values[old]
            del keys[:len(keys) - self.capacity]
        return True

    def keep_from(self, ns: int | None) -> None:
        """Drop every sample before ``ns`` (None: all of them)."""
        kept = [] if ns is None else [k for k in self.keys if k >= ns]
        self.values = {k: self.values[k] for k in kept}
        self.keys = kept

    def rows(self, ns: int, count: int) -> np.ndarray | None:
        """Y_d at ns + i h, i = 0..count-1: the stored samples when they are consecutive
        grid samples from ns, else :meth:`at`."""
        val = self.values
        if ns in val:
            i = bisect.bisect_left(self.keys, ns)
            if i + count - 1 < len(self.keys):
                ks = self.keys[i:i + count]
                n = count - 1
                if ks[-1] - ks[0] <= n * self.step_ns + n:  # consecutive grid samples
                    return np.array([val[k] for k in ks])
        return self.at([ns + i * self.step_ns for i in range(count)])

    def at(self, stamps: Sequence[int]) -> np.ndarray | None:
        """Y_d at each stamp, interpolated between the samples around it; None if one lies
        outside the buffer."""
        keys, val = self.keys, self.values
        out = np.empty((len(stamps), 2))
        exact = True
        for i, t in enumerate(stamps):
            j = bisect.bisect_left(keys, t)
            if j >= len(keys) or (j == 0 and keys[0] != t):
                return None
            if keys[j] == t:
                out[i] = val[t]
                continue
            exact = False
            t0, t1 = keys[j - 1], keys[j]
            a = (t - t0) / (t1 - t0)
            v0, v1 = val[t0], val[t1]
            out[i] = ((1 - a) * v0[0] + a * v1[0], (1 - a) * v0[1] + a * v1[1])
        if not exact:
            self.interpolated += 1
        return out
