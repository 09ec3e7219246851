"""An open-loop excitation experiment for identifying the DMR (``controller.type: excitation``).

The "controller" ignores the reference and plays a fixed sequence of wheel voltages
[u_l, u_r], designed so that every constant of the model (33)-(40) shows in the wheel rates
(``arnnedvsc identify`` fits them):

1. slow ramps of both wheels forward and back (quasi-static: friction against speed, the
   Coulomb and Stribeck values), up to a few Stribeck velocities of the robot (:func:`ramp_peaks`);
2. steps of both wheels at several levels, each way (back-EMF, motor gain, mass);
3. a slow turn in place (opposite ramps: torque friction against yaw rate), likewise;
4. opposite wheel steps (yaw inertia, the motors' torque difference);
5. one wheel alone, each side (separates the left and right motor constants);
6. optionally a chirp of both wheels (the electrical time constant, if it shows at h).

The sequence fills ``excitation.max_duration`` (phases scaled in time), every level is a
fraction of ``excitation.max_voltage``; after it, 0 V. Safety (each ends the experiment
at 0 V for good, the reason kept in :attr:`Excitation.stop_reason`): a measured wheel rim
speed |v +- L w / 2| above ``excitation.max_speed``, or the time past the end. Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.core.law.dvsc import ControlOutput

# (phase name, seconds of a 60 s experiment); scaled to excitation.max_duration
PHASES = (("ramps", 16.0), ("steps", 15.0), ("turn", 10.0), ("opposite_steps", 8.0),
          ("one_wheel", 6.0), ("chirp", 5.0))
RAMP_PEAK = 0.8  # of max_voltage: the ramps' highest level when no robot is given
# the ramps rise to the voltage of this many Stribeck velocities or stick bands, the wider (the
# robot's guess): past the drop and the stick, where the friction's sliding level shows with
# little of the drop or of the damping's uncertainty in it; the steps cover the speeds above
RAMP_STRIBECK_MULTIPLE = 8.0
RAMP_PEAK_RANGE = (0.25, 0.8)  # of max_voltage
STEP_LEVELS = (0.3, 0.6, 0.9, -0.3, -0.6, -0.9)
OPPOSITE_LEVELS = (0.45, 0.9, -0.45, -0.9)
ONE_WHEEL_LEVEL = 0.7
CHIRP = (0.5, 0.4, 8.0)  # (amplitude of max_voltage, start Hz, end Hz)


@dataclass(frozen=True)
class ExcitationConfig:
    """The excitation.* parameters, the sample time and the wheel separation."""

    max_voltage: float
    max_speed: float
    max_duration: float
    chirp: bool
    h: float
    wheel_separation: float
    ramp_peak: float = RAMP_PEAK  # of max_voltage: the slow ramps' and the slow turn's


def ramp_peaks(max_voltage: float, back_emf_gear: float, wheel_radius: float,
               wheel_separation: float, stribeck_velocity: tuple[float, float],
               stick_band: tuple[float, float]) -> float:
    """The ramps' peak (a fraction of ``max_voltage``): the voltage that holds the robot
    (back-EMF K_b N, the guessed constants) at RAMP_STRIBECK_MULTIPLE Stribeck velocities
    (or stick bands, the wider) of the force law straight and of the torque law in a turn,
    the higher of the two (a turn whose rims stay inside the force law's band put the paper
    DMR's force friction 20-38 % off), within RAMP_PEAK_RANGE."""
    wide = [max(s, b) for s, b in zip(stribeck_velocity, stick_band, strict=True)]
    rim = max(wide[0], wide[1] * 0.5 * wheel_separation) * RAMP_STRIBECK_MULTIPLE
    lo, hi = RAMP_PEAK_RANGE
    return min(max(back_emf_gear * rim / wheel_radius / max_voltage, lo), hi)


def _triangle(t: np.ndarray, period: float, peak: float) -> np.ndarray:
    """0 -> peak -> 0 over ``period`` (then 0)."""
    x = np.clip(t / period, 0.0, 1.0)
    return peak * (1.0 - np.abs(2.0 * x - 1.0))


def _steps(t: np.ndarray, length: float, levels: tuple[float, ...]) -> np.ndarray:
    """Each level held for the first 60 % of its slot of ``length / len(levels)``, then 0."""
    slot = length / len(levels)
    i = np.minimum((t // slot).astype(int), len(levels) - 1)
    on = (t - i * slot) < 0.6 * slot
    return np.where(on, np.asarray(levels)[i], 0.0)


def phase_voltages(name: str, t: np.ndarray, length: float, chirp: bool,
                   ramp_peak: float = RAMP_PEAK) -> np.ndarray:
    """(n, 2) voltages, as fractions of max_voltage, of one phase at local times ``t``."""
    zero = np.zeros_like(t)
    if name == "ramps":
        half = 0.5 * length
        s = _triangle(t, half, ramp_peak) - _triangle(t - half, half, ramp_peak)
        return np.column_stack([s, s])
    if name == "steps":
        s = _steps(t, length, STEP_LEVELS)
        return np.column_stack([s, s])
    if name == "turn":
        half = 0.5 * length
        s = _triangle(t, half, ramp_peak) - _triangle(t - half, half, ramp_peak)
        return np.column_stack([s, -s])
    if name == "opposite_steps":
        s = _steps(t, length, OPPOSITE_LEVELS)
        return np.column_stack([s, -s])
    if name == "one_wheel":
        s = _steps(t, length, (ONE_WHEEL_LEVEL, -ONE_WHEEL_LEVEL, ONE_WHEEL_LEVEL,
                               -ONE_WHEEL_LEVEL))
        quarter = t < 0.5 * length
        return np.column_stack([np.where(quarter, s, 0.0), np.where(quarter, 0.0, s)])
    if name == "chirp":
        if not chirp:
            return np.column_stack([zero, zero])
        a, f0, f1 = CHIRP
        rate = (f1 - f0) / length
        s = a * np.sin(2.0 * math.pi * (f0 * t + 0.5 * rate * t * t))
        return np.column_stack([s, s])
    raise ValueError(f"unknown excitation phase {name!r}")


def sequence(cfg: ExcitationConfig) -> tuple[np.ndarray, list[tuple[str, float, float]]]:
    """The whole experiment: (steps, 2) voltages at k h and its phases (name, start, end) [s]."""
    steps = math.floor(cfg.max_duration / cfg.h + 1e-9)
    t = np.arange(steps) * cfg.h
    scale = cfg.max_duration / sum(s for _, s in PHASES)
    u = np.zeros((steps, 2))
    phases = []
    start = 0.0
    for name, seconds in PHASES:
        length = seconds * scale
        sel = (t >= start) & (t < start + length)
        u[sel] = phase_voltages(name, t[sel] - start, length, cfg.chirp, cfg.ramp_peak)
        phases.append((name, start, start + length))
        start += length
    return u * cfg.max_voltage, phases


class Excitation:
    """The experiment as a controller: ``step(y, yd)`` returns the next voltages (``yd`` is
    not used). Same interface as the laws (``sample_offsets``, ``reset``, ``gains`` and
    ``model`` attributes a node may assign)."""

    n = 2

    def __init__(self, cfg: ExcitationConfig) -> None:
        if not cfg.max_voltage > 0.0 or not cfg.max_speed > 0.0 or not cfg.max_duration > 0.0:
            raise ValueError("excitation: max_voltage, max_speed and max_duration must be > 0")
        self.cfg = cfg
        self.table, self.phases = sequence(cfg)
        self.gains = None  # a node's live change assigns these; the sequence ignores them
        self.model = None
        self.compute_delay = 0
        self.reset()

    def reset(self) -> None:
        """Back to the start of the sequence (a new run of the plant)."""
        self.k = 0
        self.stop_reason: str | None = None
        self.stop_time: float | None = None

    def sample_offsets(self) -> int:
        return 0

    def _stop(self, why: str) -> None:
        if self.stop_reason is None:
            self.stop_reason, self.stop_time = why, self.k * self.cfg.h

    def step(self, y: np.ndarray, yd: np.ndarray) -> ControlOutput:
        """One sample: ``y`` the measured [v, w]; the command for the coming period."""
        v, w = float(y[0]), float(y[1])
        rim = max(abs(v + 0.5 * self.cfg.wheel_separation * w),
                  abs(v - 0.5 * self.cfg.wheel_separation * w))
        if not math.isfinite(rim) or rim > self.cfg.max_speed:
            self._stop(f"excitation.max_speed: wheel rim speed {rim:.3g} m/s > "
                       f"{self.cfg.max_speed:g} m/s at t = {self.k * self.cfg.h:.3f} s")
        if self.k >= len(self.table):
            self._stop("excitation.max_duration reached")
        u = np.zeros(2) if self.stop_reason is not None else self.table[self.k].copy()
        self.k += 1
        zero = np.zeros(2)
        return ControlOutput(u=u, u_eq=u.copy(), u_sw=zero, s=zero.copy(), s_norm=0.0, xi=0.0)
