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


class Reference(Protocol):
    def output(self, t: float) -> np.ndarray:
        """Y_d(t)."""
        ...

    def pose(self, t: float) -> tuple[float, float, float]:
        """The desired (x, y, theta) at time t (NaN where the reference has no pose)."""
        ...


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


class PathReference:
    """A planar path travelled from rest. Subclasses give c(phi), c'(phi), c''(phi)."""

    def __init__(self, rate: float, ramp_time: float,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.rate, self.ramp_time = rate, ramp_time
        self.start = start_pose
        d = self.d1(0.0)
        self._rot = start_pose[2] - math.atan2(d[1], d[0])

    def curve(self, phi: float) -> tuple[float, float]:
        raise NotImplementedError

    def d1(self, phi: float) -> tuple[float, float]:
        raise NotImplementedError

    def d2(self, phi: float) -> tuple[float, float]:
        raise NotImplementedError

    def phase(self, t: float) -> tuple[float, float]:
        """(phi(t), phi_dot(t))."""
        s, integral = ramp(t, self.ramp_time)
        return self.rate * integral, self.rate * s

    def output(self, t: float) -> np.ndarray:
        phi, phid = self.phase(t)
        dx, dy = self.d1(phi)
        ddx, ddy = self.d2(phi)
        speed2 = dx * dx + dy * dy
        speed = math.sqrt(speed2)
        v = speed * phid
        w = (dx * ddy - dy * ddx) / speed2 * phid
        return np.array([v, w])

    def pose(self, t: float) -> tuple[float, float, float]:
        phi, _ = self.phase(t)
        cx, cy = self.curve(phi)
        dx, dy = self.d1(phi)
        c, s = math.cos(self._rot), math.sin(self._rot)
        x0, y0, _ = self.start
        theta = math.atan2(dy, dx) + self._rot
        return (x0 + c * cx - s * cy, y0 + s * cx + c * cy,
                math.atan2(math.sin(theta), math.cos(theta)))

    def path(self, duration: float, points: int = 400) -> np.ndarray:
        """(points, 3) poses along the path over [0, duration], for display."""
        return np.array([self.pose(t) for t in np.linspace(0.0, duration, points)])


class Circle(PathReference):
    """The paper's circle: radius r1, angular rate r2, counter-clockwise from the start pose."""

    def __init__(self, radius: float = 3.0, omega: float = 0.496, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.radius = radius
        super().__init__(omega, ramp_time, start_pose)

    def curve(self, phi: float) -> tuple[float, float]:
        return self.radius * math.sin(phi), self.radius * (1.0 - math.cos(phi))

    def d1(self, phi: float) -> tuple[float, float]:
        return self.radius * math.cos(phi), self.radius * math.sin(phi)

    def d2(self, phi: float) -> tuple[float, float]:
        return -self.radius * math.sin(phi), self.radius * math.cos(phi)


class Line(PathReference):
    """A straight line along the start heading at ``speed``."""

    def __init__(self, speed: float = 1.0, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        super().__init__(speed, ramp_time, start_pose)

    def curve(self, phi: float) -> tuple[float, float]:
        return phi, 0.0

    def d1(self, phi: float) -> tuple[float, float]:
        return 1.0, 0.0

    def d2(self, phi: float) -> tuple[float, float]:
        return 0.0, 0.0


class FigureEight(PathReference):
    """Lemniscate of Gerono c(phi) = a (sin phi, sin phi cos phi), phase rate ``omega``."""

    def __init__(self, size: float = 3.0, omega: float = 0.2, ramp_time: float = 0.0,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)) -> None:
        self.size = size
        super().__init__(omega, ramp_time, start_pose)

    def curve(self, phi: float) -> tuple[float, float]:
        return self.size * math.sin(phi), self.size * math.sin(phi) * math.cos(phi)

    def d1(self, phi: float) -> tuple[float, float]:
        return self.size * math.cos(phi), self.size * math.cos(2.0 * phi)

    def d2(self, phi: float) -> tuple[float, float]:
        return -self.size * math.sin(phi), -2.0 * self.size * math.sin(2.0 * phi)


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
