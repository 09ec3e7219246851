"""What the fit estimates: the identifiable combinations of the DMR's ``dmr.*`` constants.

The wheel rates answer the voltages through the model (33)-(40), whose response depends on
the constants only through these combinations (the currents are not measured):

* ``back_emf_gear``        K_b N per motor [V s/rad]: volts per rad/s of wheel rate;
* ``torque_gain``          K_t N / R per motor [N m/V]: wheel torque per volt at stall;
* ``electrical_time``      L / R per motor [s];
* ``inertia``;
* ``force_sliding``, ``torque_sliding`` +/-: the friction at speed, breakaway less Stribeck
  drop (|f_s| - |delta|), which every run past the Stribeck velocity shows; and the drops
  ``force_stribeck``, ``torque_stribeck`` +/-, which show only starting from rest: a drop
  kept at a wrong value then moves the breakaway, not the sliding level;
* ``torque_viscous_excess``, C_w - (L/2)^2 C_v: the viscous frictions add to the motors'
  damping (K_t N/R)(K_b N)/r^2 of each wheel, so the rates see the damping matrix of [v, w]
  (three numbers: vv, ww, vw) and not its four sources (K_b N of each motor, C_v, C_w); a
  change of both motors' K_b N that adds dD to the vv entry adds (L/2)^2 dD to the ww one,
  so C_v alone is never seen (an L/R far below h does not separate it). ``dmr.force_viscous``
  is kept and C_w written as the excess plus (L/2)^2 C_v.

Scaling the currents (R, L, K_t by c together) or every force (M, I, friction, K_t / R by k)
leaves the response unchanged, so R, K_t, L and N cannot be told apart from voltages and
rates, and the force scale needs a known mass: the body's ``dmr.mass`` (weigh the robot)
plus the rotors' N^2 J_m / r^2 (``dmr.rotor_inertia``, the motor datasheet's J_m), which
the wheels see as one. The fit keeps ``dmr.mass``, ``dmr.rotor_inertia``,
``dmr.resistance``, ``dmr.gear_ratio``, ``dmr.wheel_radius``,
``dmr.wheel_separation``, the stick bands and the Stribeck velocities as given (the preset's,
or ``--fix``), and writes K_b = (K_b N) / N, K_t = (K_t N / R) R / N, L = (L / R) R.

Each quantity has a name (``torque_gain[0]``), a reader from :class:`DMRParams` and a writer
into a dict of its fields; the set grows by name when the model grows (``rotor_inertia``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from arnnedvsc_ros.core.plants.dmr_params import DMRParams


@dataclass(frozen=True)
class Quantity:
    """One estimated number: ``name``, its unit, how to read it and write it."""

    name: str
    unit: str
    read: Callable[[DMRParams], float]
    write: Callable[[dict[str, Any], float], None]
    core: bool  # a constant every experiment must show (else: too little excitation)
    what_shows_it: str
    # the size "not seen at all" is judged against (default: the estimate itself)
    scale: Callable[[DMRParams], float] | None = None


def _pair_set(fields: dict[str, Any], name: str, i: int, value: float) -> None:
    pair = list(fields[name])
    pair[i] = value
    fields[name] = tuple(pair)


def _motor(i: int) -> list[Quantity]:
    side = "left" if i == 0 else "right"

    def kbn_w(f: dict, x: float) -> None:
        _pair_set(f, "back_emf", i, x / f["gear_ratio"][i])

    def ktr_w(f: dict, x: float) -> None:
        _pair_set(f, "torque_constant", i, x * f["resistance"][i] / f["gear_ratio"][i])

    def tau_w(f: dict, x: float) -> None:
        _pair_set(f, "inductance", i, x * f["resistance"][i])

    return [
        Quantity(f"back_emf_gear[{i}]", "V s/rad", lambda p: p.back_emf[i] * p.gear_ratio[i],
                 kbn_w, True, f"the {side} wheel's steady speeds at several voltages (steps)"),
        Quantity(f"torque_gain[{i}]", "N m/V",
                 lambda p: p.torque_constant[i] * p.gear_ratio[i] / p.resistance[i], ktr_w,
                 True, f"the {side} wheel's accelerations (steps)"),
        Quantity(f"electrical_time[{i}]", "s", lambda p: p.inductance[i] / p.resistance[i],
                 tau_w, False, "fast voltage changes (steps, chirp) at a sample rate above "
                 "R / L"),
    ]


def _scalar(name: str, unit: str, core: bool, shows: str) -> Quantity:
    def w(f: dict, x: float) -> None:
        f[name] = x
    return Quantity(name, unit, lambda p: float(getattr(p, name)), w, core, shows)


def _sliding(axis: str, i: int, unit: str, shows: str) -> Quantity:
    """The friction at speed, |f_s| - |delta| (the breakaway less the Stribeck drop): what a
    run at speed shows; the writer keeps the drop (the breakaway follows)."""
    sign = 1.0 if i == 0 else -1.0
    coul, drop = f"{axis}_coulomb", f"{axis}_stribeck"

    def w(f: dict, x: float) -> None:
        _pair_set(f, coul, i, sign * (x + abs(f[drop][i])))
    # not seen at all is judged against the breakaway: a drop of 0.9 of it leaves a sliding
    # level of a tenth, whose wide relative interval is no sign of a missing phase
    return Quantity(f"{axis}_sliding[{i}]", unit,
                    lambda p: abs(getattr(p, coul)[i]) - abs(getattr(p, drop)[i]), w, True,
                    shows, lambda p: abs(getattr(p, coul)[i]))


def _drop(axis: str, i: int, unit: str, shows: str) -> Quantity:
    """The Stribeck drop delta; the writer keeps the sliding level (the breakaway moves)."""
    sign = 1.0 if i == 0 else -1.0
    coul, drop = f"{axis}_coulomb", f"{axis}_stribeck"

    def w(f: dict, x: float) -> None:
        sliding = abs(f[coul][i]) - abs(f[drop][i])
        _pair_set(f, coul, i, sign * (sliding + x))
        _pair_set(f, drop, i, sign * x)
    return Quantity(f"{drop}[{i}]", unit, lambda p: abs(getattr(p, drop)[i]), w, False, shows)


def _yaw_viscous() -> Quantity:
    """C_w - (L/2)^2 C_v: the yaw damping that the straight-line damping does not explain
    (the writer keeps the fixed force_viscous C_v)."""
    def w(f: dict, x: float) -> None:
        f["torque_viscous"] = x + (0.5 * f["wheel_separation"]) ** 2 * f["force_viscous"]
    return Quantity("torque_viscous_excess", "N m s",
                    lambda p: p.torque_viscous - (0.5 * p.wheel_separation) ** 2
                    * p.force_viscous, w, False, "a fast turn in place")


def all_quantities() -> list[Quantity]:
    """Every quantity the fit can estimate (magnitudes: negative-side friction is > 0 here)."""
    q = _motor(0) + _motor(1)
    q.append(_scalar("inertia", "kg m^2", True, "opposite wheel steps (a turn)"))
    # dmr.rotor_inertia is kept with the mass (the module docstring)
    for axis, unit, shows in (("force", "N", "slow ramps of both wheels"),
                              ("torque", "N m", "a slow turn in place")):
        for i, side in ((0, "forward" if axis == "force" else "counter-clockwise"),
                        (1, "backward" if axis == "force" else "clockwise")):
            q.append(_sliding(axis, i, unit, f"{shows} ({side})"))
        for i in (0, 1):
            q.append(_drop(axis, i, unit, f"{shows}, starting from rest"))
    # viscous friction adds to the motors' own damping: only C_w - (L/2)^2 C_v is seen
    # (the module docstring); dmr.force_viscous is kept
    q.append(_yaw_viscous())
    return q


def fields_of(p: DMRParams) -> dict[str, Any]:
    """The dataclass fields of ``p`` as a dict."""
    return {name: getattr(p, name) for name in p.__dataclass_fields__}


def with_values(base: DMRParams, quantities: list[Quantity], x) -> DMRParams:
    """``base`` with the quantities set to ``x`` (fixed constants first: the writers of K_t
    and L read R and N from the result)."""
    f = fields_of(base)
    for q, value in zip(quantities, x, strict=True):
        q.write(f, float(value))
    # the Stribeck drop cannot exceed the Coulomb value (params' rule)
    for name, coul in (("force_stribeck", "force_coulomb"), ("torque_stribeck",
                                                             "torque_coulomb")):
        f[name] = tuple(max(min(d, c), 0.0) if c > 0 else min(max(d, c), 0.0)
                        for d, c in zip(f[name], f[coul], strict=True))
    return DMRParams(**f)


def dmr_values(p: DMRParams) -> dict[str, Any]:
    """The ``dmr.*`` parameter values of ``p`` (pairs as lists), for a preset."""
    out: dict[str, Any] = {}
    for name, value in fields_of(p).items():
        out[f"dmr.{name}"] = [float(v) for v in value] if isinstance(value, tuple) \
            else float(value)
    return out
