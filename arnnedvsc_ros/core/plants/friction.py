"""Stribeck/Coulomb/viscous friction with a stick band, (38)-(40) of the paper.

One law serves the force (against v) and, with its own constants, the torque (against w).
The constants are *signed* as in Table I: ``coulomb = (f_s+, f_s-)`` with f_s+ > 0 > f_s-,
``stribeck = (delta+, delta-)`` with the sign of the matching Coulomb value.

Slip law (40), the physically right reading of the printed "+-[...]":

    x > 0:  f = f_s+ - delta+ (1 - exp(-|x|/x_s)) + C x
    x < 0:  f = f_s- - delta- (1 - exp(-|x|/x_s)) + C x

so friction always opposes motion and its magnitude falls from |f_s| at rest to
|f_s| - |delta| at speed (plus the viscous part). Multiplying the bracket by "-" for x < 0
with the signed constants, as equations.md writes it, would make friction push along the
motion; we do not do that.

Stick (39) inside the band |x| <= delta_band: the friction balances the applied force up to
breakaway, ``clip(applied, f_s-, f_s+)`` (Karnopp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class FrictionLaw:
    """Signed constants of one friction law (force or torque), Table I."""

    coulomb_pos: float  # f_s+ > 0, breakaway in the + direction
    coulomb_neg: float  # f_s- < 0
    stribeck_pos: float  # delta+ (same sign as f_s+)
    stribeck_neg: float  # delta- (same sign as f_s-)
    viscous: float  # C >= 0
    stribeck_velocity: float  # x_s > 0
    stick_band: float  # delta_band >= 0

    def __post_init__(self) -> None:
        if not self.coulomb_pos > 0.0 > self.coulomb_neg:
            raise ValueError(f"friction: needs coulomb_pos > 0 > coulomb_neg, got "
                             f"({self.coulomb_pos}, {self.coulomb_neg})")
        if self.stribeck_velocity <= 0.0:
            raise ValueError(f"friction: stribeck_velocity must be > 0, got "
                             f"{self.stribeck_velocity}")
        if self.stick_band < 0.0:
            raise ValueError(f"friction: stick_band must be >= 0, got {self.stick_band}")

    def slip(self, x: float) -> float:
        """Slip friction (40) at velocity x; x = 0 counts as the + side (the value at 0+)."""
        return slip_friction(x, self)

    def nominal(self, x: float) -> float:
        """Slip law everywhere with sign(0) = 0: what a model without the forces can use."""
        return nominal_friction(x, self)

    def stick(self, applied: float) -> float:
        """Stiction (39): the applied force clipped to the breakaway range [f_s-, f_s+]."""
        return stick_friction(applied, self)

    def total(self, x: float, applied: float) -> float:
        """(38): slip law outside the stick band, stiction inside it."""
        return karnopp_friction(x, applied, self)


def slip_friction(x: float, law: FrictionLaw) -> float:
    """Slip friction (40), opposing motion; see the module docstring for the sign reading."""
    decay = 1.0 - math.exp(-abs(x) / law.stribeck_velocity)
    if x >= 0.0:
        return law.coulomb_pos - law.stribeck_pos * decay + law.viscous * x
    return law.coulomb_neg - law.stribeck_neg * decay + law.viscous * x


def nominal_friction(x: float, law: FrictionLaw) -> float:
    """Slip law (40) for the nominal model (42): 0 at x = 0 exactly (sign(0) = 0).

    The nominal model has no applied force (it cannot see the currents), so it has no stick
    band; this is the only friction the controller knows.
    """
    if x == 0.0:
        return 0.0
    return slip_friction(x, law)


def stick_friction(applied: float, law: FrictionLaw) -> float:
    """Stiction (39): ``clip(applied, f_s-, f_s+)``."""
    if applied > law.coulomb_pos:
        return law.coulomb_pos
    if applied < law.coulomb_neg:
        return law.coulomb_neg
    return applied


def karnopp_friction(x: float, applied: float, law: FrictionLaw) -> float:
    """(38): stiction (39) when ``|x| <= stick_band``, slip (40) otherwise."""
    if abs(x) <= law.stick_band:
        return stick_friction(applied, law)
    return slip_friction(x, law)
