"""The values of one ``controller/state`` message (name = ``wire.STATE_LABELS``): the law's
internals, the command, the compute time, the measured and desired [v, w], held, and the
estimate; NaN where a sample has none (a held or zeroed one)."""

from __future__ import annotations

import math

from arnnedvsc_ros.nodes import wire


def state_values(out, u0: float, u1: float, compute_us: float, y, yd, held: bool,
                 est) -> list[float]:
    """controller/state's values in STATE_LABELS order; ``out`` the law's output or None,
    u0, u1 the command in wire order, ``est`` the law's estimate or None."""
    nan = math.nan
    if out is not None:
        s = out.s
        w = out.w_norms
        vals = [s[0], s[1], out.s_norm, out.sigma, out.xi, float(out.learning),
                w[0], w[1], w[2], w[3], u0, u1, *wire.wire_order(list(out.u_eq)),
                *wire.wire_order(list(out.u_sw)), float(out.saturated)]
    else:
        vals = [nan] * 10 + [u0, u1] + [nan] * 4 + [0.0]
    vals += [compute_us,
             y[0] if y is not None else nan, y[1] if y is not None else nan,
             yd[0] if yd is not None else nan, yd[1] if yd is not None else nan,
             float(held)]
    vals += [nan, nan] if est is None else [est[0], est[1]]
    return list(map(float, vals))
