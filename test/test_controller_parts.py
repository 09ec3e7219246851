"""The controller node's parts without rclpy: reference buffer, plausibility filter, hold/zero
policy, and the live-parameter mapping through the factory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arnnedvsc_ros import factory, params
from arnnedvsc_ros.nodes.hold_policy import HoldPolicy
from arnnedvsc_ros.nodes.input_filter import InputFilter
from arnnedvsc_ros.nodes.reference_buffer import ReferenceBuffer

H = 0.0025
STEP = 2_500_000


def _filled(n: int = 20) -> ReferenceBuffer:
    buf = ReferenceBuffer(H, capacity=1000)
    for k in range(n):
        assert buf.add(k * STEP, float(k), -float(k))
    return buf


def test_buffer_rows_on_the_grid_are_the_samples_and_between_them_a_straight_line():
    buf = _filled()
    assert buf.rows(3 * STEP, 4).tolist() == [[k, -k] for k in (3, 4, 5, 6)]
    assert buf.interpolated == 0
    # a quarter step in: the samples are linear in k, so the line gives k + 1/4 exactly
    got = buf.at([3 * STEP + STEP // 4, 7 * STEP + STEP // 2])
    assert got == pytest.approx(np.array([[3.25, -3.25], [7.5, -7.5]]))
    assert buf.interpolated == 1
    assert buf.rows(18 * STEP, 4) is None  # beyond the newest: no extrapolation
    assert buf.at([-1]) is None


def test_buffer_gaps_repeats_capacity_and_runs():
    buf = _filled()
    buf.values.pop(5 * STEP)
    buf.keys.remove(5 * STEP)  # a lost sample: interpolated across
    assert buf.rows(4 * STEP, 3)[1].tolist() == [5.0, -5.0]
    assert buf.add(4 * STEP, 40.0, 0.0) and buf.rows(4 * STEP, 1)[0, 0] == 40.0  # newest wins
    small = ReferenceBuffer(H, capacity=5)
    for k in range(8):
        small.add(k * STEP, k, k)
    assert len(small) == 5 and small.keys[0] == 3 * STEP
    assert not small.add(0, 1.0, 1.0)  # older than the whole buffer
    small.keep_from(6 * STEP)
    assert small.keys == [6 * STEP, 7 * STEP] and set(small.values) == set(small.keys)
    small.keep_from(None)
    assert len(small) == 0 and not small.values


def test_input_filter_bounds_and_joints():
    v = params.defaults()
    f = InputFilter(v)
    wheel = f.wheel_max
    l, r = v["left_wheel_names"][0], v["right_wheel_names"][0]
    y = f.state([r, l], [2.0, 1.0])  # by name, in any order
    rw, sep = v["dmr.wheel_radius"], v["dmr.wheel_separation"]
    assert y[0] == pytest.approx(rw * 1.5) and y[1] == pytest.approx(rw * 1.0 / sep)
    assert f.state([], [1.0, 2.0]) is not None  # two unnamed: REP-103 order
    assert f.state(["a", "b"], [1.0, 2.0]) is None
    assert f.state([l, r], [math.nan, 0.0]) is None
    assert f.state([l, r], [1.01 * wheel, 0.0]) is None
    assert f.state([l], [1.0]) is None
    assert f.reference_ok(0.5, 0.1) and not f.reference_ok(math.nan, 0.0)
    assert not f.reference_ok(1.01 * f.v_max, 0.0)
    f.update({**v, "controller.voltage_limit": v["controller.voltage_limit"] / 2})
    assert f.wheel_max == pytest.approx(wheel / 2)


def test_hold_policy_holds_then_zeroes_and_says_it_once():
    p = HoldPolicy(timeout_ns=50)
    last = np.array([3.0, -2.0])
    u, news = p.command(0, last)  # never a good sample: 0 V at once
    assert not u.any() and news
    p.good(100)
    u, news = p.command(140, last)
    assert u.tolist() == [3.0, -2.0] and not news and p.held == 1
    u, news = p.command(151, last)
    assert not u.any() and news and p.zeroed == 2
    assert not p.command(160, last)[1]  # said once
    p.good(200)
    assert p.command(260, last)[1]  # a good sample in between: news again
    assert p.stale(0, 51) and not p.stale(0, 50) and not p.stale(None, 10**9)


def test_live_parameters_go_through_the_factory_mapping():
    """A live change applied to a running law gives the law build_controller makes from the
    changed values: their next steps agree (the same state before, the same inputs)."""
    v = params.load("config/dmr_robot.yaml")
    new = {**v, "arnn.beta_tilde": 0.01, "surface.t2": [-0.8, -0.8], "arnn.ns1": 0.7,
           "dmr.mass": 24.0, "arnn.eta": [2e-5, 1e-4, 1e-4, 0.1]}
    live, fresh = factory.build_controller(v), factory.build_controller(new)
    factory.apply_live(live, new, {"arnn.beta_tilde", "surface.t2", "arnn.ns1", "dmr.mass",
                                   "arnn.eta"})
    ref = factory.build_reference(v).table(400, H)[:, :2]
    offs = live.sample_offsets()
    y = np.zeros(2)
    for k in range(300):
        a = live.step(y, ref[k:k + offs + 1])
        b = fresh.step(y, ref[k:k + offs + 1])
        assert np.array_equal(a.u, b.u), k
        y = 0.9 * y + 0.1 * ref[k]
