"""Which quantities the data determine, and the rule for those it does not.

Rule (stated in docs/identification.md): a quantity whose 95 % interval (1.96 standard
errors) is wider than ``RULE_WIDTH`` of its value is not identified by the data: it keeps
its starting value (the preset's, or ``--fix``) and is fitted no more. One that every
experiment must show (``Quantity.core``: the motor constants, the inertia, the Coulomb
friction) and that the data do not see at all (wider than ``BLIND_WIDTH``) means the
experiment lacked what shows it: the identification stops with a one-line error that names
it. (A small robot's Coulomb friction can be seen only weakly, +-46 % on the TurtleBot3
class, whose motors' back-EMF damping hides it: kept, not an error.) Pairs whose estimates
correlate beyond ``SEPARATION`` are reported as
constants the data can hardly separate.

The structural ones, which no experiment of voltages and rates separates, are fixed before
the fit and said in the report (:data:`STRUCTURAL`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arnnedvsc_ros.identify.fit import FitResult

RULE_WIDTH = 0.25
BLIND_WIDTH = 1.0
SEPARATION = 0.95
Z95 = 1.96

STRUCTURAL = (
    "R, K_t and L scale together with the unmeasured currents: only K_t N/R and L/R are "
    "identified; dmr.resistance is kept (measure it across the motor terminals) and "
    "K_t, L follow from it",
    "K_b and N only as K_b N: dmr.gear_ratio is kept (the gearbox's ratio)",
    "every force scales with the mass the wheels move, M + N^2 J_m / r^2 per motor (M, I, "
    "friction, K_t/R): dmr.mass (weigh the robot) and dmr.rotor_inertia (the motor "
    "datasheet's J_m) are kept",
    "the stick bands and Stribeck velocities are kept (their effect is below a 60 s "
    "experiment's resolution)",
    "the viscous force C_v adds to the motors' damping like a change of K_b N: only the yaw "
    "excess C_w - (L/2)^2 C_v is identified; dmr.force_viscous is kept",
    "Coulomb friction as the sliding level at speed (breakaway less Stribeck drop): a drop "
    "kept by the rule leaves the sliding level right and moves the breakaway",
)


@dataclass
class Verdict:
    unseen_core: list[tuple[str, float, str]]  # (name, relative 95 % width, what shows it)
    unseen_soft: list[tuple[str, float]]
    pairs: list[tuple[str, str, float]]


def relative_width(r: FitResult) -> np.ndarray:
    """The 95 % half-width of each estimate over its magnitude (inf where 0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        w = Z95 * r.std / np.abs(r.estimate)
    return np.where(np.isfinite(w), w, np.inf)


def judge(r: FitResult) -> Verdict:
    w = relative_width(r)
    with np.errstate(divide="ignore", invalid="ignore"):  # against Quantity.scale, if any
        blind = [Z95 * s / abs(q.scale(r.params)) if q.scale else x
                 for q, s, x in zip(r.quantities, r.std, w, strict=True)]
    blind = [float(b) if np.isfinite(b) else np.inf for b in blind]
    core = sorted(((q.name, b, q.what_shows_it) for q, b in
                   zip(r.quantities, blind, strict=True) if q.core and b > BLIND_WIDTH),
                  key=lambda c: -c[1])  # the least seen first
    soft = [(q.name, float(x)) for q, x, b in zip(r.quantities, w, blind, strict=True)
            if x > RULE_WIDTH and not (q.core and b > BLIND_WIDTH)]
    pairs = []
    n = len(r.quantities)
    for i in range(n):
        for j in range(i + 1, n):
            if abs(r.corr[i, j]) > SEPARATION:
                pairs.append((r.quantities[i].name, r.quantities[j].name, float(r.corr[i, j])))
    return Verdict(core, soft, pairs)
