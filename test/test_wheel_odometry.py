"""Wheel odometry (core/loops/wheel_odometry.py) against geometry: constant wheel rates drive a
circle of radius v/w whose points are known in closed form; exact arc integration lands on
them in one step or in many; a varying profile agrees with a fine independent integration."""

import math

import numpy as np
import pytest

from arnnedvsc_ros.core.loops.wheel_odometry import WheelGeometry, WheelOdometry

G = WheelGeometry(radius=0.1, separation=0.5)


def circle_point(v, w, t, th0=0.0):
    """Closed form of a constant-twist motion from (0, 0, th0)."""
    R = v / w
    return (R * (math.sin(th0 + w * t) - math.sin(th0)),
            -R * (math.cos(th0 + w * t) - math.cos(th0)), th0 + w * t)


@pytest.mark.parametrize("steps", [1, 7, 400])
def test_constant_rates_land_on_the_circle_whatever_the_step(steps):
    v, w, T = 0.6, 0.4, 5.0
    left, right = (v - 0.25 * w) / 0.1, (v + 0.25 * w) / 0.1  # REP-103: right is outer
    odo = WheelOdometry(G, (0.0, 0.0, 0.3))
    for _ in range(steps):
        odo.update_rates(left, right, T / steps)
    assert odo.pose == pytest.approx(circle_point(v, w, T, 0.3), abs=1e-12)
    assert (odo.v, odo.w) == pytest.approx((v, w))


def test_angles_and_rates_agree_and_a_left_turn_is_positive():
    a, b = WheelOdometry(G), WheelOdometry(G)
    a.update_angles(0.0, 0.0, 0.0)
    phi = np.zeros(2)
    for k in range(100):
        rates = np.array([1.0 + 0.01 * k, 2.0])
        phi += rates * 0.01
        a.update_angles(phi[0], phi[1], 0.01)
        b.update_rates(rates[0], rates[1], 0.01)
    assert a.pose == pytest.approx(b.pose, abs=1e-12)
    assert a.heading > 0 and a.y > 0  # the right wheel faster: a turn to the left


def test_varying_rates_match_a_fine_euler_integration():
    odo = WheelOdometry(G)
    x = y = th = 0.0
    for k in range(400):  # 4 s at 100 Hz, rates held per update
        left, right = 3.0 + math.sin(0.02 * k), 4.0 - math.cos(0.03 * k)
        odo.update_rates(left, right, 0.01)
        v, w = 0.05 * (left + right), 0.1 * (right - left) / 0.5
        for _ in range(1000):
            x += v * 1e-5 * math.cos(th)
            y += v * 1e-5 * math.sin(th)
            th += w * 1e-5
    assert odo.pose == pytest.approx((x, y, th), abs=1e-4)


def test_multipliers_scale_the_geometry():
    odo = WheelOdometry(WheelGeometry(0.1, 0.5, separation_multiplier=2.0))
    odo.update_rates(-1.0, 1.0, 1.0)  # a turn on the spot
    assert odo.heading == pytest.approx(0.2 / 1.0)
    assert (odo.x, odo.y) == pytest.approx((0.0, 0.0))
