"""References Y_d(t) and the desired pose: DMR paths with a smooth ramp from rest, and the
NARMA examples' signals.

A DMR path is a curve c(phi) in a local frame (starting at the origin, heading 0) travelled
with phase rate phi_dot(t) = rate * s(t), where s ramps from 0 to 1 over ``ramp_time``
(s(t) = (1 - cos(pi t / T)) / 2, C^1; T = 0 is the paper's step). Then
v_d = |c'(phi)| phi_dot and w_d = kappa(phi) v_d, and the pose is c(phi) moved to the start
pose. For the circle, v_d = r1 r2 s(t) and w_d = r2 s(t), so v_d / w_d = r1 always and the
path is the paper's circle x_d = -3 + 3 cos(phi), y_d = 3 sin(phi) for any ramp.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from arnnedvsc_ros.core.jit import njit

CIRCLE, LINE, FIGURE_EIGHT = 0, 1, 2


class Reference(Protocol):
    def output(self, t: float) -> np.ndarray:
        """Y_d(t)."""
        ...

    def pose(self, t: float) -> tuple[float, float, float]:
        """The desired (x, y, theta) at time t (NaN where the reference has no pose)."""
        ...


@njit
def ramp(t: float, T: float) -> tuple[float, float]:
    """(s(t), integral_0^t s): the cosine ramp from 0 to 1 over [0, T]."""
    if t <= 0.0:
        return 0.0, 0.0
    if T <= 0.0:
        return 1.0, t
    if t >= T:
        return 1.0, T / 2.0 + (t - T)
    return (0.5 * (1.0 - math.cos(math.pi * t / T)),
            0.5 * t - T / (2.0 * math.pi) * math.sin(math.pi * t / T))


@njit
def curve_terms(shape: int, a: float, phi: float
                ) -> tuple[float, float, float, float, float, float]:
    """c(phi), c'(phi), c''(phi) of the circle (a = radius), the line, or the lemniscate of
    Gerono (a = size), as (cx, cy, dx, dy, ddx, ddy)."""
    if shape == CIRCLE:
        s, c = math.sin(phi), math.cos(phi)
        return a * s, a * (1.0 - c), a * c, a * s, -a * s, a * c
    if shape == LINE:
        return phi, 0.0, 1.0, 0.0, 0.0, 0.0
    s = math.sin(phi)
    return (a * s, a * s * math.cos(phi), a * math.cos(phi), a * math.cos(2.0 * phi),
            -a * s, -2.0 * a * math.sin(2.0 * phi))


@njit
def path_sample(shape: int, a: float, rate: float, ramp_time: float, rot: float, x0: float,
                y0: float, t: float, out: np.ndarray) -> None:
    """[v_d, w_d, x_d, y_d, theta_d] at time t into ``out``."""
    s, integral = ramp(t, ramp_time)
    phi, phid = rate * integral, rate * s
    cx, cy, dx, dy, ddx, ddy = curve_terms(shape, a, phi)
    speed2 = dx * dx + dy * dy
    out[0] = math.sqrt(speed2) * phid
    out[1] = (dx * ddy - dy * ddx) / speed2 * phid
    c, sn = math.cos(rot), math.sin(rot)
    theta = math.atan2(dy, dx) + rot
    out[2] = x0 + c * cx - sn * cy
    out[3] = y0 + sn * cx + c * cy
    out[4] = math.atan2(math.sin(theta), math.cos(theta))


@njit
def path_window(shape: int, a: float, rate: float, ramp_time: float, rot: float, x0: float,
                y0: float, k0: int, h: float, out: np.ndarray) -> None:
    """``path_sample`` at t = k h, k = k0 + j, for every row j of ``out`` (rows, 5)."""
    for j in range(out.shape[0]):
        path_sample(shape, a, rate, ramp_time, rot, x0, y0, (k0 + j) * h, out[j])


class PathReference:
    """A planar path travelled from rest: the shape ``shape`` (CIRCLE, LINE, FIGURE_EIGHT) of
    size ``size``, evaluated by the compiled :func:`path_sample`."""

    shape = LINE
    size = 0.0

    def __init__(self, rate: float, ramp_time: float,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.rate, self.ramp_time = rate, ramp_time
        self.start = start_pose
        d = self.d1(0.0)
        self._rot = start_pose[2] - math.atan2(d[1], d[0])
        self._buf = np.zeros(5)

    def _terms(self, phi: float) -> tuple[float, ...]:
        return curve_terms(self.shape, float(self.size), float(phi))

    def curve(self, phi: float) -> tuple[float, float]:
        return self._terms(phi)[0:2]

    def d1(self, phi: float) -> tuple[float, float]:
        return self._terms(phi)[2:4]

    def d2(self, phi: float) -> tuple[float, float]:
        return self._terms(phi)[4:6]

    def phase(self, t: float) -> tuple[float, float]:
        """(phi(t), phi_dot(t))."""
        s, integral = ramp(float(t), float(self.ramp_time))
        return self.rate * integral, self.rate * s

    def _sample(self, t: float) -> np.ndarray:
        path_sample(self.shape, float(self.size), float(self.rate), float(self.ramp_time),
                    self._rot, float(self.start[0]), float(self.start[1]), float(t), self._buf)
        return self._buf

    def output(self, t: float) -> np.ndarray:
        return self._sample(t)[0:2].copy()

    def pose(self, t: float) -> tuple[float, float, float]:
        b = self._sample(t)
        return (float(b[2]), float(b[3]), float(b[4]))

    def table(self, steps: int, h: float) -> np.ndarray:
        """(steps, 5): [v_d, w_d, x_d, y_d, theta_d] at t = k h, k = 0..steps-1."""
        return self.window(0, steps, h)

    def window(self, k0: int, n: int, h: float) -> np.ndarray:
        """(n, 5): the rows of :meth:`table` for k = k0..k0+n-1, the same numbers (t = k h)."""
        out = np.zeros((n, 5))
        path_window(self.shape, float(self.size), float(self.rate), float(self.ramp_time),
                    self._rot, float(self.start[0]), float(self.start[1]), int(k0), float(h),
                    out)
        return out

    def path(self, duration: float, points: int = 400) -> np.ndarray:
        """(points, 3) poses along the path over [0, duration], for display."""
        return np.array([self.pose(t) for t in np.linspace(0.0, duration, points)])


class Circle(PathReference):
    """The paper's circle: radius r1, angular rate r2, counter-clockwise from the start pose."""

    shape = CIRCLE

    def __init__(self, radius: float = 3.0, omega: float = 0.496, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.radius = self.size = radius
        super().__init__(omega, ramp_time, start_pose)


class Line(PathReference):
    """A straight line along the start heading at ``speed``."""

    shape = LINE

    def __init__(self, speed: float = 1.0, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        super().__init__(speed, ramp_time, start_pose)


class FigureEight(PathReference):
    """Lemniscate of Gerono c(phi) = a (sin phi, sin phi cos phi), phase rate ``omega``."""

    shape = FIGURE_EIGHT

    def __init__(self, size: float = 3.0, omega: float = 0.2, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.size = size
        super().__init__(omega, ramp_time, start_pose)


class NarmaReference:
    """The reference chosen for Examples 1-2 (the paper gives none): k = t / h.

    y_d1 = 0.5 sin(2 pi k / 200) + 0.3 [k >= 500]; y_d2 = 0.4 for k < 250, -0.4 for
    250 <= k < 600, then 0.2 sin(2 pi k / 150). Steps and sinusoids, and the disturbance
    switch at k = 350 falls on a constant stretch of y_d2, so its effect is visible.
    """

    def __init__(self, h: float = 1.0) -> None:
        self.h = h

    def output(self, t: float) -> np.ndarray:
        k = round(t / self.h)
        y1 = 0.5 * math.sin(2.0 * math.pi * k / 200.0) + (0.3 if k >= 500 else 0.0)
        if k < 250:
            y2 = 0.4
        elif k < 600:
            y2 = -0.4
        else:
            y2 = 0.2 * math.sin(2.0 * math.pi * k / 150.0)
        return np.array([y1, y2])

    def pose(self, t: float) -> tuple[float, float, float]:
        return (math.nan, math.nan, math.nan)

    def window(self, k0: int, n: int, h: float) -> np.ndarray:
        """(n, 5): [y_d1, y_d2, nan, nan, nan] at t = k h, k = k0..k0+n-1."""
        out = np.full((n, 5), math.nan)
        for j in range(n):
            out[j, :2] = self.output((k0 + j) * h)
        return out


class ReferencePace:
    """Where a timed path is read while the robot is held (``controller.hold_recovery``).

    Sample k reads the reference at tau(k), tau(k+1) = tau(k) + sigma(k) h: the path's own
    time while sigma = 1. While the robot is held at 0 V, sigma = clip(v / v_d(tau), 0, 1),
    the robot's own pace along the path (v measured), so the desired point stays where the
    braked robot is instead of running away; afterwards sigma climbs back to 1 at
    h / resume_time a sample. A path read at pace sigma has the rates sigma Y_d(tau) (the
    chain rule; the term in d sigma / dt is left out, it is small for a slow resume).
    """

    def __init__(self, h: float, resume_time: float, max_lag: float = math.inf) -> None:
        self.h, self.resume_time = h, resume_time
        self.max_lag = max_lag  # a reader that keeps only so much of the past: the path skips
        self.lag = 0.0  # t - tau [s]: how far the path's reading lags the clock
        self.sigma = 1.0

    def advance(self, held: bool, v: float, v_d: float) -> None:
        """One sample: ``held`` (the robot got 0 V over it), the measured speed ``v`` and the
        path's own v_d at the current reading."""
        if held:
            self.sigma = min(1.0, max(0.0, v / v_d)) if abs(v_d) > 1e-9 else 0.0
        elif self.sigma < 1.0:
            self.sigma = 1.0 if self.resume_time <= 0.0 else \
                min(1.0, self.sigma + self.h / self.resume_time)
        self.lag = min(self.lag + (1.0 - self.sigma) * self.h, self.max_lag)

    def times(self, t: float, count: int) -> np.ndarray:
        """The reference times of the rows Y_d(k..k+count-1) at clock time t = k h."""
        return t - self.lag + self.sigma * self.h * np.arange(count)

    def rows(self, reference: Reference, t: float, count: int) -> np.ndarray:
        """sigma Y_d at :meth:`times` (count, 2)."""
        return self.sigma * np.array([reference.output(s) for s in self.times(t, count)])
