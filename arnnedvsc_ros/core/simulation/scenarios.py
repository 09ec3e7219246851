"""Plant scenarios for the robustness study: what the *true* plant does differently.

A scenario changes only the simulated robot; the controller keeps its nominal model built
from the ``dmr.*`` parameters. ``plant.scenario`` selects one:

* ``nominal``: the DMR as the ``dmr.*`` parameters say (the plain :class:`DMRPlant`).
* ``mismatch``: from the start, each ``dmr.*`` constant of SCALED_CONSTANTS x its
  ``<name>_scale`` (mass, inertia, resistance, inductance, back_emf, torque_constant,
  gear_ratio, wheel_radius, wheel_separation, stick_band, stribeck_velocity, rotor_inertia;
  a pair both sides) and every friction constant (Coulomb, Stribeck drop, viscous; force and
  torque) x ``friction_scale``. Every scale defaults to 1 (no error), so a scenario names
  the errors it rehearses, any subset of them. The encoders turn wheel angles into rates
  with the model's wheel radius and separation, so a wheel-geometry error is an odometry
  error, as on a real robot.
* ``floor_change``: nominal until step k_f = round(``floor_time`` / h); from the period that
  starts at k_f h on, every friction constant x ``floor_friction_scale`` (a different floor).
* ``noise``: measurement noise DeltaX on [v, w], Gaussian, std ``noise_std`` (added in
  quadrature to ``plant.noise_std``); the controller sees the noisy Y, the robot moves on.
* ``disturbance``: an external force ``disturbance_force`` [N] and torque
  ``disturbance_torque`` [N m] on the body during the periods k in [k0, k0 + n),
  k0 = round(start / h), n = round(length / h); zero outside.
* ``slip``: wheel slip, a violation of the rolling (non-holonomic) constraint. Each wheel
  transmits at most ``traction_force`` [N] to the ground (mu x its normal load). The
  wheels' rotor inertia is neglected, as in (33)-(36), so a wheel that would push harder
  spins up at once until its back-EMF holds the current at the traction limit: the current
  is clamped to |i| <= F_max r / (N K_t) and the body receives exactly +-F_max from that
  wheel. While it slips the wheel turns at the rate its voltage balance gives with
  di/dt = 0, phi = (u - R i) / (K_b N), instead of the rolling rate (v +- L w / 2) / r.
  The measured Y is the wheel-encoder odometry [r (phi_l + phi_r) / 2, r (phi_l - phi_r) / L]
  (what a robot measures), so during slip the controller sees a velocity the body does not
  have; the pose (41) follows the body. The clamp is applied every h / ``SLIP_SPLIT`` (the
  period is split; the friction sub-steps are shared out, so the integration accuracy is
  the nominal plant's): between two clamps the force can exceed the limit by at most
  k_t (u_max / L) h / SLIP_SPLIT (about 1.6 N at 24 V).
* ``payload``: from step k_p = round(``payload_time`` / h) on, the body carries
  ``payload_mass`` more (a load at the centre: the yaw inertia is unchanged).
* ``timing``: the loop's timing faults. Every command acts ``extra_delay`` samples later than
  the controller's timing model says (a FIFO in the driver), and a fraction
  ``command_loss`` of the commands never arrives (the driver holds the last one it received;
  each loss an independent draw from the run's seeded stream).
* ``uncertainty`` (NARMA Examples 1-2 only): the true plant is the nominal model plus
  ``uncertainty_scale`` times the paper's uncertainty (Delta f of (30), Omega of (31) and,
  for Example 2, the terms of (32)): 0 is the exact nominal model, 1 the paper's plant
  (what ``nominal`` runs), 2 twice the paper's uncertainty.

Wheel encoders (``plant.encoder_counts`` N > 0, any DMR scenario): the measured wheel angles
are the true (rolling) angles quantised down to multiples of 2 pi / N, and the measured rates
are what a motor driver derives from them, the count difference over one period; the
measured Y is the body rates of those wheel rates (before any measurement noise).

Every scenario plant records the true (noise-free, body) output it returns a measurement
of in ``true_y`` (one row per ``reset``/``step``), so metrics can be computed on what the
robot did rather than on what was measured.

The scenarios are defined here; the plants that run them (:class:`ScenarioDMRPlant`,
:class:`ScaledNarmaPlant`, :func:`build_scenario_plant`) are core/simulation/scenario_plants.py.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from arnnedvsc_ros.core.plants.dmr_params import DMRParams

DMR_SCENARIOS = ("nominal", "mismatch", "floor_change", "noise", "disturbance", "slip",
                 "payload", "timing")
NARMA_SCENARIOS = ("nominal", "uncertainty")
SCENARIOS = (*DMR_SCENARIOS, "uncertainty")
SLIP_SPLIT = 5


@dataclass(frozen=True)
class Scenario:
    """The scenario and its sizes (the ``plant.scenario`` and ``scenario.*`` parameters)."""

    kind: str = "nominal"
    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    friction_scale: float = 1.0
    resistance_scale: float = 1.0
    inductance_scale: float = 1.0
    back_emf_scale: float = 1.0
    torque_constant_scale: float = 1.0
    gear_ratio_scale: float = 1.0
    wheel_radius_scale: float = 1.0
    wheel_separation_scale: float = 1.0
    stick_band_scale: float = 1.0
    stribeck_velocity_scale: float = 1.0
    rotor_inertia_scale: float = 1.0
    floor_time: float = 7.5
    floor_friction_scale: float = 2.0
    noise_std: tuple[float, float] = (0.005, 0.005)
    disturbance_start: float = 6.0
    disturbance_length: float = 1.0
    disturbance_force: float = 15.0
    disturbance_torque: float = 3.0
    traction_force: float = 30.0
    payload_mass: float = 10.0
    payload_time: float = 7.5
    extra_delay: int = 1
    command_loss: float = 0.05
    uncertainty_scale: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in SCENARIOS:
            raise ValueError(f"plant.scenario must be one of {SCENARIOS}, not {self.kind!r}")

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> Scenario:
        """From the flat parameter names (missing ``scenario.*`` keep the defaults)."""
        kw: dict[str, Any] = {"kind": values.get("plant.scenario", "nominal")}
        for name in cls.__dataclass_fields__:
            key = f"scenario.{name}"
            if key in values:
                val = values[key]
                kw[name] = (tuple(float(x) for x in val) if name == "noise_std"
                            else int(val) if name == "extra_delay" else float(val))
        return cls(**kw)


def scale_friction(p: DMRParams, factor: float) -> DMRParams:
    """Every friction constant (force and torque: Coulomb, Stribeck drop, viscous) x factor.

    The stick bands and Stribeck velocities are kinematic and stay."""
    f = float(factor)
    return replace(
        p,
        force_coulomb=(p.force_coulomb[0] * f, p.force_coulomb[1] * f),
        force_stribeck=(p.force_stribeck[0] * f, p.force_stribeck[1] * f),
        force_viscous=p.force_viscous * f,
        torque_coulomb=(p.torque_coulomb[0] * f, p.torque_coulomb[1] * f),
        torque_stribeck=(p.torque_stribeck[0] * f, p.torque_stribeck[1] * f),
        torque_viscous=p.torque_viscous * f)


# the dmr.* constants a mismatch scales one by one (scenario.<name>_scale; the friction
# constants together by scenario.friction_scale)
SCALED_CONSTANTS = ("mass", "inertia", "resistance", "inductance", "back_emf",
                    "torque_constant", "gear_ratio", "wheel_radius", "wheel_separation",
                    "stick_band", "stribeck_velocity", "rotor_inertia")


def true_params(nominal: DMRParams, sc: Scenario) -> DMRParams:
    """The true robot's constants at the start of a run of scenario ``sc``: under a mismatch
    each constant times its scale (1 leaves it exactly as it is)."""
    if sc.kind != "mismatch":
        return nominal
    changes = {}
    for name in SCALED_CONSTANTS:
        f = getattr(sc, f"{name}_scale")
        if f != 1.0:
            x = getattr(nominal, name)
            changes[name] = (x[0] * f, x[1] * f) if isinstance(x, tuple) else x * f
    p = replace(nominal, **changes)
    return scale_friction(p, sc.friction_scale) if sc.friction_scale != 1.0 else p


def steady_true_params(values: Mapping[str, Any]) -> DMRParams:
    """The true robot's constants of a run once its scenario has set in: :func:`true_params`,
    and a floor change's friction (a payload or a pulse changes no constant of a steady
    circle's balance: the payload needs no force at constant speed)."""
    sc = Scenario.from_values(values)
    p = true_params(DMRParams.from_values(values), sc)
    return scale_friction(p, sc.floor_friction_scale) if sc.kind == "floor_change" else p
