"""The DMR's physical constants (Table I; the ``dmr.*`` parameters) and what follows from
them alone: gains, mass matrix, friction laws (the model is core/plants/dmr.py's docstring).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .friction import FrictionLaw

Pair = tuple[float, float]
# No robot's supply comes near this: a state beyond what it could drive is a runaway
RUNAWAY_VOLTAGE = 1.0e4


def pair(x: Any) -> Pair:
    """Two floats from any pair-like value (a list, a tuple, an array)."""
    a, b = (float(v) for v in x)
    return (a, b)


@dataclass(frozen=True)
class DMRParams:
    """Physical constants of the DMR (Table I; the ``dmr.*`` parameters). Pairs are (left,
    right) for motors and (+, -) for friction constants."""

    mass: float = 20.0
    inertia: float = 0.5
    wheel_separation: float = 0.25
    wheel_radius: float = 0.08
    inductance: Pair = (0.082, 0.082)
    resistance: Pair = (1.0, 1.0)
    back_emf: Pair = (0.03, 0.03)
    torque_constant: Pair = (0.03, 0.03)
    gear_ratio: Pair = (30.0, 30.0)
    force_coulomb: Pair = (4.53, -4.26)
    force_stribeck: Pair = (2.07, -1.76)
    force_viscous: float = 0.47
    torque_coulomb: Pair = (4.66, -4.38)
    torque_stribeck: Pair = (1.96, -1.78)
    torque_viscous: float = 0.5
    stick_band: Pair = (0.25, 0.25)  # (v band, w band)
    stribeck_velocity: Pair = (0.1, 0.1)  # (x1 for v, x2 for w)
    rotor_inertia: Pair = (0.0, 0.0)  # J_m of each motor at its shaft (module docstring)

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "wheel_separation", "wheel_radius"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        for name in ("inductance", "resistance", "back_emf", "torque_constant", "gear_ratio"):
            if not all(x > 0.0 for x in getattr(self, name)):
                raise ValueError(f"dmr.{name} must be > 0, got {getattr(self, name)}")
        if not all(x >= 0.0 for x in self.rotor_inertia):
            raise ValueError(f"dmr.rotor_inertia must be >= 0, got {self.rotor_inertia}")
        self.force_law()  # validates the friction constants
        self.torque_law()

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> DMRParams:
        """Build from the flat ``dmr.*`` parameter names of params.py (others are ignored;
        missing names keep the Table I defaults)."""
        kw: dict[str, Any] = {}
        for name, field in cls.__dataclass_fields__.items():
            key = f"dmr.{name}"
            if key in values:
                kw[name] = pair(values[key]) if field.type == "Pair" else float(values[key])
        return cls(**kw)

    def force_law(self) -> FrictionLaw:
        """Friction force law (38)-(40) against v."""
        return FrictionLaw(self.force_coulomb[0], self.force_coulomb[1], self.force_stribeck[0],
                           self.force_stribeck[1], self.force_viscous,
                           self.stribeck_velocity[0], self.stick_band[0])

    def torque_law(self) -> FrictionLaw:
        """Friction torque law (38)-(40) against w."""
        return FrictionLaw(self.torque_coulomb[0], self.torque_coulomb[1],
                           self.torque_stribeck[0], self.torque_stribeck[1], self.torque_viscous,
                           self.stribeck_velocity[1], self.stick_band[1])

    def runaway_bounds(self) -> np.ndarray:
        """(v_max, w_max, i_max) of the divergence check (``dmr_kernel.runaway_of``): the
        no-load speeds at RUNAWAY_VOLTAGE (wheel rate V / (K_b N)) and twice its stall current
        V / R (a reversal at full speed), far beyond any supply a robot carries."""
        emf = min(k * n for k, n in zip(self.back_emf, self.gear_ratio, strict=True))
        v = RUNAWAY_VOLTAGE * self.wheel_radius / emf
        return np.array([v, 2.0 * v / self.wheel_separation,
                         2.0 * RUNAWAY_VOLTAGE / min(self.resistance)])

    def force_gains(self) -> Pair:
        """Wheel-force per ampere N K_t / r of (left, right)."""
        r = self.wheel_radius
        return (self.gear_ratio[0] * self.torque_constant[0] / r,
                self.gear_ratio[1] * self.torque_constant[1] / r)

    def emf_gains(self) -> Pair:
        """Back-EMF per unit wheel speed K_b N / r of (left, right), (35)-(36)."""
        return (self.back_emf[0] * self.gear_ratio[0] / self.wheel_radius,
                self.back_emf[1] * self.gear_ratio[1] / self.wheel_radius)

    def mass_matrix(self) -> np.ndarray:
        """The body's mass matrix on [v', w'] with the reflected rotor inertias (module
        docstring); diag(M, I) exactly when ``rotor_inertia`` is 0."""
        r2 = self.wheel_radius * self.wheel_radius
        ml = self.rotor_inertia[0] * self.gear_ratio[0] ** 2 / r2
        mr = self.rotor_inertia[1] * self.gear_ratio[1] ** 2 / r2
        half = 0.5 * self.wheel_separation
        return np.array([[self.mass + ml + mr, half * (ml - mr)],
                         [half * (ml - mr), self.inertia + half * half * (ml + mr)]])

    def body_acceleration(self, force: float, torque: float) -> tuple[float, float]:
        """[v', w'] under a net force and torque: the mass matrix solved (force / M,
        torque / I without rotor inertia)."""
        m = self.mass_matrix()
        if m[0, 1] == 0.0:
            return force / m[0, 0], torque / m[1, 1]
        a = np.linalg.solve(m, [force, torque])
        return float(a[0]), float(a[1])
