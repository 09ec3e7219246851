"""cmd_vel's rules (core/loops/cmd_vel.py), as diff_drive_controller states them: a zero stamp is
the arrival time, a stale command is ignored, a command older than the timeout brakes within
the deceleration limit, and the law's preview is what the limiter will give."""

import math

import pytest

from arnnedvsc_ros.core.loops.cmd_vel import CmdVelReference
from arnnedvsc_ros.core.loops.speed_limiter import AxisLimits

S = 1_000_000_000
DT = 0.01


def ref() -> CmdVelReference:
    return CmdVelReference(AxisLimits(max_acceleration=1.0, max_deceleration=2.0),
                           AxisLimits(max_acceleration=2.0, max_deceleration=4.0), 0.5)


def test_zero_stamp_is_now_and_a_stale_one_is_ignored():
    r = ref()
    assert r.command(0.5, 0.0, 0, 10 * S)
    assert r.stamp_ns == 10 * S
    assert not r.command(0.3, 0.0, 9 * S, 10 * S)  # 1 s old with a 0.5 s timeout
    assert not r.command(math.nan, 0.0, 10 * S, 10 * S)
    assert r.target == (0.5, 0.0) and r.ignored_stale == 1 and r.ignored_bad == 1


def test_timeout_brakes_inside_the_deceleration_limit_and_reaches_zero():
    r = ref()
    r.command(0.4, 1.0, 1 * S, 1 * S)
    now, out = 1 * S, []
    for _ in range(300):
        now += int(DT * S)
        out.append(r.step(now, DT))
    v = [o[0] for o in out]
    assert max(v) == pytest.approx(0.4)
    k_timeout = 50  # 0.5 s after the stamp
    assert all(b <= a for a, b in zip(v[k_timeout:], v[k_timeout + 1:], strict=False))
    drops = [a - b for a, b in zip(v[k_timeout:], v[k_timeout + 1:], strict=False)]
    assert max(drops) <= 2.0 * DT + 1e-12
    # braking 0.4 m/s at 2 m/s^2 takes 0.2 s: at rest by 0.5 + 0.2 s (+ one step)
    assert v[71] == 0.0 and r.timeouts == 1 and r.at_rest()


def test_rows_are_this_step_then_the_preview():
    r, s = ref(), ref()
    for x in (r, s):
        x.command(1.0, -1.0, S, S)
    rows = r.rows(S + int(DT * S), DT, 3)
    got = [s.step(S + int(DT * S), DT) for _ in range(4)]
    assert [tuple(x) for x in rows] == got
