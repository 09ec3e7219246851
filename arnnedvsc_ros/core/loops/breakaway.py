"""The hardware mode's friction feedforward (``hardware.friction_feedforward``) and its
command slew limit (``hardware.max_voltage_step``); docs/design-notes.md, "the hardware mode".

Why the feedforward. The law's model has no stick band: inside ``robot.friction_band`` its
friction is a straight line through 0 (the jump at rest made the one-step inverse bang). A
real wheel pair sticks until the applied torque exceeds the breakaway (Coulomb) level, so at
a reversal of w through 0 the robot stood still for 1.2 s while the law's feedback built the
missing ~3 V of wheel difference up at ~3 V/s (teleop +0.5 -> -0.3 rad/s: settled 0.88 s
after the limited command arrived). The feedforward adds, outside the law and its model,
the voltage of the friction the model lacks at the reference rate: the slip law (40) with
a narrow band (``friction_feedforward_band`` x the stick band, so it crosses 0 in a few
samples, not in one step) minus the model's banded law, as the steady currents R i of
that force and torque (``dmr_model.steady_state`` at rest). It is read ``lead`` ahead on the
reference: the current lags the voltage by L/R. The law's histories keep its own output, so
its model error sees only what the feedforward did not supply.

Why the slew limit. The law's inverse over d samples answers a sudden change of its previewed
reference (a new cmd_vel target: the limiter's preview assumed the old one held) and a
restart after a joint-state timeout (the robot coasted at 0 V) with a voltage step: 2.4 V
with the zero-order-hold model at 100 Hz, 4.5-10 V on a restart. Each published command
moves at most ``max_voltage_step`` from the last one; a stop (0 for a timeout, a failure or
rest) is never delayed.
"""

from __future__ import annotations

import numpy as np

from arnnedvsc_ros.core.plants.dmr_model import steady_state
from arnnedvsc_ros.core.plants.dmr_nominal import slip_constants
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.plants.nominal_kernel import slip_law


class FrictionFeedforward:
    """Voltages (core order) of the friction the model lacks at reference rates [v, w]."""

    def __init__(self, p: DMRParams, model_band: tuple[float, float], band: float,
                 gain: float) -> None:
        laws = (p.force_law(), p.torque_law())
        self.p, self.gain = p, float(gain)
        self._model = [slip_constants(law, 1.0, float(b)) for law, b in zip(laws, model_band,
                                                                             strict=True)]
        self._true = [slip_constants(law, 1.0, band * s) for law, s in zip(laws, p.stick_band,
                                                                           strict=True)]

    def missing(self, yd: np.ndarray) -> tuple[float, float]:
        """(force [N], torque [N m]) the model's friction lacks at the rates ``yd``."""
        return tuple(float(slip_law(float(yd[j]), self._true[j])
                           - slip_law(float(yd[j]), self._model[j])) for j in range(2))

    def voltages(self, yd: np.ndarray) -> np.ndarray:
        force, torque = self.missing(yd)
        ul, ur, _, _ = steady_state(self.p, 0.0, 0.0, self.gain * force, self.gain * torque)
        return np.array([ul, ur])


def slew(u: np.ndarray, last: np.ndarray, max_step: float) -> np.ndarray:
    """``u`` moved at most ``max_step`` per channel from ``last`` (0: unlimited)."""
    if max_step <= 0.0:
        return u
    return last + np.clip(u - last, -max_step, max_step)
