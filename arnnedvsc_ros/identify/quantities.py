"""What the fit estimates: the identifiable combinations of the DMR's ``dmr.*`` constants.

The wheel rates answer the voltages through the model (33)-(40), whose response depends on
the constants only through these combinations (the currents are not measured):

* ``back_emf_gear``        K_b N per motor [V s/rad]: volts per rad/s of wheel rate;
* ``torque_gain``          K_t N / R per motor [N m/V]: wheel torque per volt at stall;
* ``electrical_time``      L / R per motor [s];
* ``inertia`` and the friction constants (force and torque: Coulomb +/-, Stribeck drop +/-,
  viscous), in the units of ``dmr.*``.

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


def _signed(name: str, i: int, unit: str, core: bool, shows: str) -> Quantity:
    sign = 1.0 if i == 0 else -1.0

    def w(f: dict, x: float) -> None:
        _pair_set(f, name, i, sign * x)
    return Quantity(f"{name}[{i}]", unit, lambda p: sign * getattr(p, name)[i], w, core, shows)


def all_quantities() -> list[Quantity]:
    """Every quantity the fit can estimate (magnitudes: negative-side friction is > 0 here)."""
    q = _motor(0) + _motor(1)
    q.append(_scalar("inertia", "kg m^2", True, "opposite wheel steps (a turn)"))
    # dmr.rotor_inertia is kept with the mass (the module docstring)
    for axis, unit, shows in (("force", "N", "slow ramps of both wheels"),
                              ("torque", "N m", "a slow turn in place")):
        for i, side in ((0, "forward" if axis == "force" else "counter-clockwise"),
                        (1, "backward" if axis == "force" else "clockwise")):
            q.append(_signed(f"{axis}_coulomb", i, unit, True, f"{shows} ({side})"))
        for i in (0, 1):
            q.append(_signed(f"{axis}_stribeck", i, unit, False, f"{shows}, slow and fast"))
        # viscous friction adds to the motors' own damping 2 (K_t N/R)(K_b N)/r^2, often
        # hundreds of times larger: not every robot shows it
        q.append(_scalar(f"{axis}_viscous", f"{unit} s", False, f"{shows} to high speed"))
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
