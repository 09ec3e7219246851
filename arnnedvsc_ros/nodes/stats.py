"""Timing samples of a long run in bounded memory (no rclpy).

The plant used to append every period and every latency to a list: 400 floats per second
each, i.e. ~16 kB more RSS per simulated second, for ever (issue 11's soak). Here the newest
``window`` samples sit in a fixed ring (the running percentiles of /diagnostics) and the
whole run in a fixed logarithmic histogram (the percentiles at the end, to within one bin,
0.5 %); count and max are exact.
"""

from __future__ import annotations

import math

import numpy as np

_LO_S, _HI_S = 1e-6, 100.0  # histogram range; outside it the end bins take the sample
_BINS_PER_DECADE = 460  # bin width 0.5 %


class Samples:
    """Seconds: ``add`` one, ``percentile_ms`` over the window or the whole run."""

    def __init__(self, window: int = 4000) -> None:
        self._ring = np.zeros(window)
        self._n = 0
        self.max = -math.inf
        decades = math.log10(_HI_S / _LO_S)
        self._hist = np.zeros(int(decades * _BINS_PER_DECADE) + 1, dtype=np.int64)

    def add(self, x: float) -> None:
        self._ring[self._n % self._ring.size] = x
        self._n += 1
        if x > self.max:
            self.max = x
        i = int(math.log10(max(x, _LO_S) / _LO_S) * _BINS_PER_DECADE) if x > 0 else 0
        self._hist[min(i, self._hist.size - 1)] += 1

    def __len__(self) -> int:
        return self._n

    def window(self) -> np.ndarray:
        """The newest samples (up to the window size), oldest first."""
        w = self._ring.size
        if self._n <= w:
            return self._ring[:self._n].copy()
        i = self._n % w
        return np.concatenate([self._ring[i:], self._ring[:i]])

    def percentile_ms(self, q: float, whole_run: bool = False) -> float:
        """q-th percentile in ms over the window, or (``whole_run``) over every sample."""
        if not self._n:
            return math.nan
        if not whole_run or self._n <= self._ring.size:
            return float(np.percentile(self.window(), q) * 1e3)
        cum = np.cumsum(self._hist)
        i = int(np.searchsorted(cum, q / 100.0 * self._n))
        # the bin's geometric centre
        return float(_LO_S * 10 ** ((i + 0.5) / _BINS_PER_DECADE) * 1e3)

    def max_ms(self) -> float:
        return self.max * 1e3 if self._n else math.nan
