"""The cmd_vel limits (core/loops/speed_limiter.py): each limit holds step by step, the target is
reached and never passed, braking ends inside its bound; the numbers come from the limits
themselves (a ramp of slope a reaches v at v/a), not from the code."""

import numpy as np
import pytest

from arnnedvsc_ros.core.loops.speed_limiter import AxisLimits, SpeedLimiter, limit_step

DT = 0.01


def run(lim: AxisLimits, targets, v0: float = 0.0) -> np.ndarray:
    s = SpeedLimiter(lim, AxisLimits())
    s.reset(v0, 0.0)
    return np.array([s.step(t, 0.0, DT)[0] for t in targets])


def test_acceleration_ramp_reaches_the_target_at_v_over_a_and_stays():
    v = run(AxisLimits(max_acceleration=0.5), [1.0] * 300)
    assert np.all(np.diff(np.r_[0.0, v]) <= 0.5 * DT + 1e-12)
    assert v[198] < 1.0 and v[199] == pytest.approx(1.0)  # 1 m/s at 0.5 m/s^2: 2 s
    assert np.all(v <= 1.0) and np.all(v[199:] == 1.0)


def test_deceleration_limits_braking_and_ends_at_zero_without_overshoot():
    v = run(AxisLimits(max_acceleration=0.1, max_deceleration=2.0), [0.0] * 100, v0=1.0)
    dv = np.diff(np.r_[1.0, v])
    assert np.all(dv <= 0.0) and np.all(dv >= -2.0 * DT - 1e-12)
    assert v[48] > 0.0 and v[49] == 0.0 and np.all(v[49:] == 0.0)  # 1 m/s at 2 m/s^2: 0.5 s


def test_reversal_brakes_at_the_deceleration_then_accelerates_at_the_acceleration():
    v = run(AxisLimits(max_acceleration=0.5, max_deceleration=2.0), [-1.0] * 400, v0=1.0)
    prev = np.r_[1.0, v[:-1]]
    dv = v - prev
    braking = prev > 0
    assert np.all(-dv[braking] <= 2.0 * DT + 1e-12)
    assert np.all(-dv[~braking] <= 0.5 * DT + 1e-12)
    assert v[-1] == pytest.approx(-1.0) and v.min() >= -1.0


def test_velocity_limit_clips_the_target():
    assert run(AxisLimits(max_velocity=0.3), [1.0, -5.0])[-1] == -0.3


def test_jerk_limit_bounds_the_change_of_acceleration_and_braking_time_bound_holds():
    lim = AxisLimits(max_acceleration=1.0, max_deceleration=1.0, max_jerk=5.0)
    v = run(lim, [1.0] * 300 + [0.0] * 300)
    a = np.diff(np.r_[0.0, 0.0, v]) / DT
    jerk = np.abs(np.diff(a)) / DT
    # the ramp up and down at j exactly; the discrete ease-in into the target (the bound
    # sqrt(2 j |gap|) taken per step) up to 20 % more, and 2 j in its very last step
    land = [int(np.argmax(v >= 1.0)), 300 + int(np.argmax(v[300:] <= 0.0))]
    easing = np.zeros(len(jerk), bool)
    for k in land:
        easing[k - 20:k + 1] = True
    assert np.all(jerk[~easing] <= 5.0 + 1e-6)
    assert np.sort(jerk[easing])[-3] <= 1.2 * 5.0 and jerk.max() <= 2 * 5.0
    assert np.abs(a).max() <= 1.0 + 1e-9
    # the acceleration eases out: what is left at the landing (and drops to 0 there) is a
    # small part of the limit, not all of it (1 m/s^2 without the ease-in)
    assert max(abs(a[k]) for k in land) <= 0.2 and max(abs(a[k + 1]) for k in land) <= 0.2
    stop = np.argmax(v[300:] == 0.0) * DT
    assert 0 < stop <= lim.braking_time(1.0) + DT  # 1/1 + 1/5 = 1.2 s


def test_preview_is_the_next_steps_and_leaves_the_state():
    s = SpeedLimiter(AxisLimits(max_acceleration=1.0, max_jerk=20.0),
                     AxisLimits(max_acceleration=2.0))
    s.step(0.5, 0.5, DT)
    ahead = s.preview(0.8, -1.0, DT, 5)
    got = [s.step(0.8, -1.0, DT) for _ in range(5)]
    assert ahead == got


def test_no_limits_pass_the_target_through():
    assert limit_step(0.7, 0.0, 0.0, DT, AxisLimits()) == 0.7
