"""The hardware mode's friction feedforward and command slew (core/loops/breakaway.py), checked
by hand from Table I's constants (the slip law (40) written out here, the steady currents of
(33)-(36)), not by the code's own output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arnnedvsc_ros.core.loops.breakaway import FrictionFeedforward, slew
from arnnedvsc_ros.core.plants.dmr_params import DMRParams

P = DMRParams()  # the paper's DMR (Table I)
MODEL_BAND = (0.944521, 0.944521)  # robot.friction_band of the robot preset on it


def slip_torque(w: float) -> float:
    """(40) for the torque, w > 0: f_s+ - delta+ (1 - e^{-w/x_s}) + C w."""
    return 4.66 - 1.96 * (1.0 - math.exp(-w / 0.1)) + 0.5 * w


def test_the_missing_torque_inside_the_model_band_by_hand():
    """At w = 0.5 rad/s the model's friction is the straight line through 0 meeting the slip
    law at the band's edge; the feedforward supplies the slip law minus that line, as the
    wheels' steady currents R i with i = +-(T / (L/2)) / (2 N K_t / r)."""
    ff = FrictionFeedforward(P, MODEL_BAND, band=0.2, gain=1.0)
    line = slip_torque(0.944521) / 0.944521 * 0.5
    torque = slip_torque(0.5) - line
    assert ff.missing(np.array([0.0, 0.5]))[1] == pytest.approx(torque, rel=1e-9)
    i = torque / 0.125 / (2.0 * 30 * 0.03 / 0.08)
    # core order: the paper's "left" wheel is the outer one of a positive turn
    assert ff.voltages(np.array([0.0, 0.5])) == pytest.approx([1.0 * i, -1.0 * i], rel=1e-9)
    half = FrictionFeedforward(P, MODEL_BAND, band=0.2, gain=0.5)
    assert half.voltages(np.array([0.0, 0.5])) == pytest.approx([0.5 * i, -0.5 * i], rel=1e-9)


def test_nothing_outside_the_model_band_and_the_force_alike():
    """Beyond robot.friction_band the model has the slip law itself: nothing is missing."""
    ff = FrictionFeedforward(P, MODEL_BAND, band=0.2, gain=1.0)
    for yd in ([1.2, 1.5], [-1.0, -2.0], [0.95, -0.95]):
        assert ff.missing(np.array(yd)) == pytest.approx((0.0, 0.0), abs=1e-12)
    # the force at v = 0.5 m/s: f_s+ 4.53, delta+ 2.07, C 0.47, x_s 0.1 (Table I)
    def slip_force(v):
        return 4.53 - 2.07 * (1.0 - math.exp(-v / 0.1)) + 0.47 * v
    want = slip_force(0.5) - slip_force(0.944521) / 0.944521 * 0.5
    assert ff.missing(np.array([0.5, 0.0]))[0] == pytest.approx(want, rel=1e-9)


def test_a_reversal_crosses_zero_in_steps_within_8_percent_of_the_supply():
    """The preset's angular limit (0.5 rad/s^2 at 10 ms) takes w from +0.3 to -0.3: the
    feedforward flips sign (the breakaway's direction) within +-band x stick band of 0, and
    no step between samples exceeds 8 % of 24 V. Bound by hand: the narrow band's slope
    slip(0.05) / 0.05 = 78 N m per rad/s, times 0.005 rad/s a sample, through the currents."""
    ff = FrictionFeedforward(P, MODEL_BAND, band=0.2, gain=1.0)
    w = np.arange(0.3, -0.3, -0.005)
    u = np.array([ff.voltages(np.array([0.0, x])) for x in w])
    torque = np.array([ff.missing(np.array([0.0, x]))[1] for x in w])
    assert np.all(torque[w > 0.05] > 0.0) and np.all(torque[w < -0.05] < 0.0)
    steps = np.abs(np.diff(u, axis=0)).max()
    bound = slip_torque(0.05) / 0.05 * 0.005 / 0.125 / (2.0 * 30 * 0.03 / 0.08) * 1.0
    assert steps <= bound * 1.0001 and steps <= 0.08 * 24.0, (steps, bound)


def test_slew_bounds_every_step_and_reaches_the_target():
    last = np.zeros(2)
    seen = []
    for target in ([5.0, -7.0], [5.0, -7.0], [5.0, -7.0], [5.0, -7.0], [4.0, 0.0]):
        u = slew(np.array(target), last, 1.92)
        seen.append(np.abs(u - last).max())
        last = u
    assert max(seen) <= 1.92 + 1e-12
    assert last == pytest.approx([4.0, -5.08])  # -7 reached after 4 steps, then +1.92 a step
    assert slew(np.array([9.0, -9.0]), np.zeros(2), 0.0) == pytest.approx([9.0, -9.0])
