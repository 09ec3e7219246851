"""The model's wheel rates over segments of a recording, by the package's own plant.

Each segment starts from its own state [v, w, i_l, i_r] (multiple shooting) and is stepped by
:func:`~arnnedvsc_ros.core.plants.dmr_kernel.dmr_period`, the period of the simulator
itself (zero-order hold, sub-steps, the friction of (38)-(40)): the fit's model is the plant,
not a second DMR model. The rate compared with a measured one is the wheel's mean rate over
the period before the sample (what an encoder's count difference gives) or its rate at the
sample (exact rates).
"""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros.core.jit import njit
from arnnedvsc_ros.core.plants import dmr_kernel as dk
from arnnedvsc_ros.core.plants.dmr import period_constants
from arnnedvsc_ros.core.plants.dmr_params import DMRParams


@njit
def shoot(c: dk.PlantParams, substeps: int, h: float, u: np.ndarray, starts: np.ndarray,
          stops: np.ndarray, x0: np.ndarray, mean_rate: bool, rates: np.ndarray,
          ends: np.ndarray, states: np.ndarray) -> None:
    """Segment j runs from sample ``starts[j]`` (state ``x0[j]``) to ``stops[j]``; ``u[k]``
    is held over period k -> k+1. Writes the model's wheel rates at samples
    ``starts[j] + 1 .. stops[j]`` into ``rates`` (and the states there into ``states``) and
    each segment's end state into ``ends``."""
    st = np.zeros(dk.STATE_SIZE)
    nseg = x0.shape[0]
    half, r = c.half, c.r
    for j in range(nseg):
        st[:] = 0.0
        st[dk.V], st[dk.W], st[dk.IL], st[dk.IR] = x0[j, 0], x0[j, 1], x0[j, 2], x0[j, 3]
        st[dk.MODE_V] = 2.0
        st[dk.MODE_W] = 2.0
        for k in range(starts[j], stops[j]):
            al, ar = st[dk.ANG_L], st[dk.ANG_R]
            dk.dmr_period(st, c, u[k, 0], u[k, 1], 0.0, 0.0, substeps)
            if mean_rate:
                rates[k + 1, 0] = (st[dk.ANG_L] - al) / h
                rates[k + 1, 1] = (st[dk.ANG_R] - ar) / h
            else:
                rates[k + 1, 0] = (st[dk.V] + half * st[dk.W]) / r
                rates[k + 1, 1] = (st[dk.V] - half * st[dk.W]) / r
            states[k + 1, 0], states[k + 1, 1] = st[dk.V], st[dk.W]
            states[k + 1, 2], states[k + 1, 3] = st[dk.IL], st[dk.IR]
        ends[j, 0], ends[j, 1], ends[j, 2], ends[j, 3] = st[dk.V], st[dk.W], st[dk.IL], \
            st[dk.IR]


def simulate_segments(p: DMRParams, h: float, substeps: int, u: np.ndarray,
                      starts: np.ndarray, stops: np.ndarray, x0: np.ndarray, mean_rate: bool
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(rates (n, 2), segment end states (nseg, 4)); rates outside the segments are 0."""
    rates = np.zeros((len(u), 2))
    ends = np.zeros((len(x0), 4))
    shoot(period_constants(p, h, substeps), substeps, h, np.ascontiguousarray(u, float),
          np.asarray(starts, np.int64), np.asarray(stops, np.int64),
          np.ascontiguousarray(x0, float), mean_rate, rates, ends, _SCRATCH.get(len(u)))
    return rates, ends


def free_run(p: DMRParams, h: float, substeps: int, u: np.ndarray, mean_rate: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """One run over the whole of ``u`` from rest: (rates, the state [v, w, i_l, i_r] at
    every sample)."""
    n = len(u)
    rates, states = np.zeros((n, 2)), np.zeros((n, 4))
    shoot(period_constants(p, h, substeps), substeps, h, np.ascontiguousarray(u, float),
          np.array([0]), np.array([n - 1]), np.zeros((1, 4)), mean_rate, rates,
          np.zeros((1, 4)), states)
    return rates, states


class _Scratch:
    """A reused states buffer for the fit's many calls that do not read it."""

    def __init__(self) -> None:
        self.buf = np.zeros((0, 4))

    def get(self, n: int) -> np.ndarray:
        if self.buf.shape[0] < n:
            self.buf = np.zeros((n, 4))
        return self.buf


_SCRATCH = _Scratch()
