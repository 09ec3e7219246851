"""The trajectory node's burst: a window of reference rows in one compiled call, the same
numbers as the per-sample evaluation and as the circle's closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arnnedvsc_ros.core.references.reference import Circle, FigureEight, Line, NarmaReference

H = 0.0025


@pytest.mark.parametrize("ref", [Circle(3.0, 0.496, 1.0), Line(0.8, 0.5),
                                 FigureEight(2.0, 0.2, 1.0)], ids=["circle", "line", "eight"])
@pytest.mark.parametrize("k0", [0, 37, 12345])
def test_a_window_is_the_samples_one_by_one(ref, k0):
    rows = ref.window(k0, 50, H)
    assert rows.shape == (50, 5)
    for j in range(50):
        t = (k0 + j) * H
        assert rows[j, :2].tolist() == ref.output(t).tolist()
        assert tuple(rows[j, 2:]) == ref.pose(t)
    # the table is the window from k = 0
    assert np.array_equal(ref.table(k0 + 50, H)[k0:], rows)


def test_the_circle_window_past_the_ramp_is_the_closed_form():
    """Past the ramp (T = 1 s): phi = omega (t - T/2), v_d = r omega, w_d = omega, and the
    pose on the paper's circle x = -r + r cos phi, y = r sin phi, heading phi + pi/2."""
    r, om, T = 3.0, 0.496, 1.0
    k0 = 1000
    rows = Circle(r, om, T).window(k0, 400, H)
    t = (k0 + np.arange(400)) * H
    phi = om * (t - T / 2)
    np.testing.assert_allclose(rows[:, 0], r * om, rtol=1e-12)
    np.testing.assert_allclose(rows[:, 1], om, rtol=1e-12)
    np.testing.assert_allclose(rows[:, 2], -r + r * np.cos(phi), atol=1e-12)
    np.testing.assert_allclose(rows[:, 3], r * np.sin(phi), atol=1e-12)
    heading = np.angle(np.exp(1j * (phi + math.pi / 2)))
    np.testing.assert_allclose(np.angle(np.exp(1j * (rows[:, 4] - heading))), 0, atol=1e-12)


def test_the_narma_window_has_outputs_and_no_pose():
    ref = NarmaReference(1.0)
    rows = ref.window(240, 20, 1.0)
    assert [r[1] for r in rows.tolist()] == [0.4] * 10 + [-0.4] * 10  # y_d2 switches at 250
    assert np.isnan(rows[:, 2:]).all()
