"""Whether a run diverged, and where: the one check ``sim``, the sweep and the tuner share.

The loops themselves stop a run whose controller output goes non-finite or whose plant state
runs away beyond what 10 kV could drive (``Trace.divergence``, core/simulation/simulate.py). This
adds
the robot's own bounds, on the trace. A run has diverged at the first sample k where

- any of the measured output Y(k), the true output, the command U(k), the surface S(k) or the
  true pose is not finite, or
- a speed |v| or |w| (measured or true) exceeds ``speed_bound`` (a rate no motor at its supply
  can reach: the callers pass :func:`arnnedvsc_ros.params.plausible_wheel_rate`'s 5 x the
  no-load speed), or
- a command exceeds ``voltage_bound`` (the law clips to its limit, so a larger |U| is a broken
  state, not a strong command).

The bounds are None where there is none to check (the NARMA examples have no motor).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from arnnedvsc_ros.core.simulation.simulate import Divergence


def divergence_line(d: Divergence) -> str:
    """'diverged at t = 0.41 s: |v| = 3.1e+05 m/s beyond the plausible 1.25 m/s'."""
    return f"diverged at t = {d.t:.4g} s: {d.what}"


def earliest(*found: Divergence | None) -> Divergence | None:
    """The earliest of the divergences found (by time), or None."""
    return min((d for d in found if d is not None), key=lambda d: d.t, default=None)


def _first(mask: np.ndarray) -> int:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else -1


def first_divergence(t: np.ndarray, signals: dict[str, np.ndarray],
                     speed_bound: tuple[float, float] | None = None,
                     voltage_bound: float | None = None,
                     labels: Mapping[str, Sequence[str]] | None = None) -> Divergence | None:
    """The earliest sample at which one of ``signals`` (name -> (steps, m) array, row k at
    t[k]) is non-finite or out of bounds; None if the run stayed finite and bounded.

    Names checked against a bound: ``y`` and ``y_true`` (columns v [m/s], w [rad/s]) against
    ``speed_bound``, ``u`` [V] against ``voltage_bound``; every signal against finiteness.
    ``labels`` names a signal's columns in the message (default ``name[col]``)."""
    t = np.asarray(t, float)
    labels = labels or {}

    def label(name: str, col: int) -> str:
        names = labels.get(name)
        return names[col] if names is not None and col < len(names) else f"{name}[{col}]"

    best: tuple[int, str] | None = None

    def offer(k: int, what: str) -> None:
        nonlocal best
        if k >= 0 and (best is None or k < best[0]):
            best = (k, what)

    units = ("m/s", "rad/s")
    for name, x in signals.items():
        a = np.asarray(x, float)
        a = a.reshape(len(a), -1)
        bad = ~np.isfinite(a)
        k = _first(bad.any(axis=1))
        if k >= 0:
            col = int(np.flatnonzero(bad[k])[0])
            offer(k, f"{label(name, col)} = {a[k, col]} (not finite)")
        if name in ("y", "y_true") and speed_bound is not None:
            for col, (bound, unit) in enumerate(zip(speed_bound, units, strict=True)):
                with np.errstate(invalid="ignore"):
                    k = _first(np.abs(a[:, col]) > bound)
                if k >= 0:
                    offer(k, f"|{label(name, col)}| = {abs(a[k, col]):.4g} {unit} beyond "
                             f"the plausible {bound:.4g} {unit}")
        if name == "u" and voltage_bound is not None and math.isfinite(voltage_bound):
            with np.errstate(invalid="ignore"):
                over = np.abs(a) > voltage_bound * (1.0 + 1e-9)
            k = _first(over.any(axis=1))
            if k >= 0:
                col = int(np.flatnonzero(over[k])[0])
                offer(k, f"|{label(name, col)}| = {abs(a[k, col]):.4g} V beyond the limit "
                         f"{voltage_bound:g} V")
    if best is None:
        return None
    k, what = best
    return Divergence(k, float(t[k]) if k < len(t) else math.nan, what)
