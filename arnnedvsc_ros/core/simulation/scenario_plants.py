"""The plants that run a scenario of core/simulation/scenarios.py: :class:`ScenarioDMRPlant` (a
:class:`DMRPlant` under a DMR scenario, compiled in ``scenario_kernel``),
:class:`ScaledNarmaPlant` (NARMA Examples 1-2 with their uncertainty scaled) and
:func:`build_scenario_plant` (the one a parameter set describes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from arnnedvsc_ros.core.plants import scenario_kernel as sk
from arnnedvsc_ros.core.plants.dmr import DMRPlant, NoiseStream, period_constants
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.plants.narma import Example1Nominal, NarmaPlant, true_parts
from arnnedvsc_ros.core.simulation.scenarios import (
    DMR_SCENARIOS,
    NARMA_SCENARIOS,
    SLIP_SPLIT,
    Scenario,
    scale_friction,
    true_params,
)


class ScenarioDMRPlant(NoiseStream):
    """A :class:`DMRPlant` under a scenario: it changes the inner plant's constants,
    disturbance and state at the right steps and measures with noise/odometry (the compiled
    ``scenario_kernel.scenario_step`` over this object's arrays).

    Anything not defined here (``pose``, ``state``, ``v``, ``h``, ...) is the inner plant's.
    ``set_params`` takes the *nominal* constants (as the ROS plant node passes them on a live
    ``dmr.*`` change) and applies the scenario on top.
    """

    n = 2

    def __init__(self, nominal: DMRParams, scenario: Scenario, h: float = 0.0025,
                 substeps: int = 25, noise_std: Sequence[float] = (0.0, 0.0),
                 rng: np.random.Generator | int | None = None,
                 initial_pose: Sequence[float] = (0.0, 0.0, math.pi / 2),
                 encoder_counts: int = 0) -> None:
        if scenario.kind not in DMR_SCENARIOS:
            raise ValueError(f"plant.scenario {scenario.kind!r} is not a DMR scenario "
                             f"({', '.join(DMR_SCENARIOS)})")
        self.scenario = scenario
        self.h = float(h)
        self._split = SLIP_SPLIT if scenario.kind == "slip" else 1
        inner_sub = max(1, round(int(substeps) / self._split))
        self.inner = DMRPlant(true_params(nominal, scenario), h=self.h / self._split,
                              substeps=inner_sub, initial_pose=initial_pose)
        self.nominal = nominal
        self._rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        self._noise = np.zeros((0, 2))
        self._noise_i = 0
        self.k_floor = round(scenario.floor_time / self.h)
        self.k_payload = round(scenario.payload_time / self.h)
        self.encoder_counts = int(encoder_counts)
        # the timing scenario's losses: a stream of its own (drawn only in that scenario, so
        # every other scenario's noise stream is what it was)
        self._loss_rng = (np.random.default_rng(self._rng.integers(2**63))
                          if scenario.kind == "timing" else None)
        self.k_dist = round(scenario.disturbance_start / self.h)
        self.n_dist = round(scenario.disturbance_length / self.h)
        self._ss = sk.scenario_state()
        self.base_noise_std = (float(noise_std[0]), float(noise_std[1]))
        self._pack(self.nominal)
        self.reset()

    def _pack(self, nominal: DMRParams) -> None:
        """The scenario's constants and the inner plant's period constants before and after
        the floor change / payload step (what the kernel reads)."""
        sc, inner = self.scenario, self.inner
        p = true_params(nominal, sc)
        kl, kr = p.force_gains()
        self._sp = sk.ScenarioParams(
            kind=DMR_SCENARIOS.index(sc.kind), k_floor=float(self.k_floor),
            k_payload=float(self.k_payload), k_dist=float(self.k_dist),
            n_dist=float(self.n_dist), dist_f=float(sc.disturbance_force),
            dist_t=float(sc.disturbance_torque), traction=float(sc.traction_force),
            split=int(self._split), inner_sub=int(inner.substeps),
            counts_n=float(self.encoder_counts), noise_std=np.array(self.noise_std, float),
            loss=float(sc.command_loss), h=float(self.h), r=float(p.wheel_radius),
            sep=float(p.wheel_separation), kl=float(kl), kr=float(kr),
            res=np.array(p.resistance, float).reshape(2),
            emf=np.array([p.back_emf[0] * p.gear_ratio[0], p.back_emf[1] * p.gear_ratio[1]],
                         float),
            r_m=float(nominal.wheel_radius), sep_m=float(nominal.wheel_separation))
        after = self.k_floor if sc.kind == "floor_change" else self.k_payload
        self._c0 = period_constants(p, inner.h, inner.substeps)
        self._c1 = period_constants(self._params_at_nominal(nominal, after), inner.h,
                                    inner.substeps)

    # --- forwarded state ----------------------------------------------------------------------
    def __getattr__(self, name: str) -> Any:
        if name == "inner":  # not yet set (during __init__ or unpickling)
            raise AttributeError(name)
        return getattr(self.inner, name)

    @property
    def k(self) -> int:
        """Periods stepped since ``reset``."""
        return int(self._ss.k[0])

    @property
    def params(self) -> DMRParams:
        """The true constants in force now."""
        return self._params_at(self.k - 1)

    @property
    def noise_std(self) -> tuple[float, float]:
        """The measurement noise std in force: ``plant.noise_std`` (+ the scenario's)."""
        sv, sw = self.base_noise_std
        if self.scenario.kind == "noise":
            nv, nw = self.scenario.noise_std
            return (math.hypot(sv, nv), math.hypot(sw, nw))
        return (sv, sw)

    @noise_std.setter
    def noise_std(self, value: Sequence[float]) -> None:
        self.base_noise_std = (float(value[0]), float(value[1]))
        if hasattr(self, "_sp"):
            self._sp.noise_std[:] = self.noise_std

    @property
    def slipping(self) -> tuple[bool, bool]:
        return (bool(self._ss.slipping[0]), bool(self._ss.slipping[1]))

    @property
    def _phi(self) -> tuple[float, float]:
        return (float(self._ss.phi[0]), float(self._ss.phi[1]))

    @property
    def _held(self) -> tuple[float, float]:
        """timing: the command the driver holds."""
        return (float(self._ss.held[0]), float(self._ss.held[1]))

    # --- configuration ------------------------------------------------------------------------
    def set_params(self, nominal: DMRParams) -> None:
        """New nominal constants; the scenario (and a floor change already passed) applies."""
        self.nominal = nominal
        self.inner.set_params(self._params_at(self.k))
        self._pack(nominal)

    def _params_at_nominal(self, nominal: DMRParams, k: int) -> DMRParams:
        sc = self.scenario
        p = true_params(nominal, sc)
        if sc.kind == "floor_change" and k >= self.k_floor:
            p = scale_friction(p, sc.floor_friction_scale)
        if sc.kind == "payload" and k >= self.k_payload:
            p = replace(p, mass=p.mass + sc.payload_mass)
        return p

    def _params_at(self, k: int) -> DMRParams:
        """The true constants over the period starting at step k."""
        return self._params_at_nominal(self.nominal, k)

    def set_state(self, state: Sequence[float], pose: Sequence[float] | None = None) -> None:
        self.inner.set_state(state, pose)

    def set_disturbance(self, force: float = 0.0, torque: float = 0.0) -> None:
        """An extra external disturbance on top of the scenario's (held until changed)."""
        self._ss.extra[:] = (float(force), float(torque))

    # --- Plant protocol -----------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        for field in self._ss:
            field[:] = 0.0
        self.inner.set_params(true_params(self.nominal, self.scenario))
        self.inner.reset()
        # timing: the commands on their way (oldest first), each one arriving
        self._fifo = np.zeros((self.scenario.extra_delay, 3))
        self._fifo[:, 2] = 1.0
        self.true_y: list[tuple[float, float]] = [(self.inner.v, self.inner.w)]
        return self._measure()

    def disturbance_at(self, k: int) -> tuple[float, float]:
        """The scenario's external [force, torque] over the period starting at step k."""
        sc = self.scenario
        if sc.kind == "disturbance" and self.k_dist <= k < self.k_dist + self.n_dist:
            return (sc.disturbance_force, sc.disturbance_torque)
        return (0.0, 0.0)

    def kernel_args(self) -> tuple:
        """(ScenarioParams, ScenarioState, st, c0, c1, fifo): what ``scenario_step`` reads
        and steps in place."""
        return (self._sp, self._ss, self.inner._st, self._c0, self._c1, self._fifo)

    def loss_ahead(self, count: int) -> np.ndarray:
        """The timing scenario's next ``count`` loss draws (consumed; zeros otherwise)."""
        if self._loss_rng is None:
            return np.zeros(count)
        return self._loss_rng.random(count)

    def step(self, u: Sequence[float]) -> np.ndarray:
        """Hold ``u`` over one period under the scenario; return the measured Y(k+1)."""
        draw = float(self._loss_rng.random()) if self._loss_rng is not None else 0.0
        df, dt = self.disturbance_at(self.k)  # what the inner plant receives (for a reader)
        self.inner.disturbance = (df + self._ss.extra[0], dt + self._ss.extra[1])
        z = self._draw()
        y, true_y = np.empty(2), np.empty(2)
        sk.scenario_step(*self.kernel_args(), float(u[0]), float(u[1]), draw, z[0], z[1], y,
                         true_y)
        self.true_y.append((float(true_y[0]), float(true_y[1])))
        return y

    def _draw(self) -> np.ndarray:
        """The noise pair of the next measurement (none drawn without noise)."""
        sv, sw = self.noise_std
        return np.zeros(2) if sv == 0.0 and sw == 0.0 else self.next_noise()

    # --- measurement --------------------------------------------------------------------------
    @property
    def wheel_rate_l(self) -> float:
        """Left wheel (encoder) rate [rad/s]: the rolling rate, the spin rate in slip, or the
        rate derived from the encoder counts."""
        if self.scenario.kind == "slip" or self.encoder_counts:
            return self._phi[0]
        return self.inner.wheel_rate_l

    @property
    def wheel_rate_r(self) -> float:
        if self.scenario.kind == "slip" or self.encoder_counts:
            return self._phi[1]
        return self.inner.wheel_rate_r

    @property
    def wheel_angles(self) -> tuple[float, float]:
        """The measured wheel angles: the encoder's (quantised) or the true rolling ones."""
        if self.encoder_counts:
            q = 2.0 * math.pi / self.encoder_counts
            return (self._ss.counts[0] * q, self._ss.counts[1] * q)
        return (self.inner.wheel_angle_l, self.inner.wheel_angle_r)

    def _measure(self) -> np.ndarray:
        z = self._draw()
        y = np.empty(2)
        sk.scenario_measure(self._sp, self._ss, self.inner._st, z[0], z[1], y)
        return y


class ScaledNarmaPlant(NarmaPlant):
    """Example 1 or 2 with its uncertainty scaled: Y = F1bar + F2bar U + s (dF1 + dF2 U + Omega).

    s = ``uncertainty_scale``: 0 is the controller's nominal model exactly, 1 the paper's
    plant (identical to :class:`NarmaPlant`), 2 twice the paper's uncertainty.
    """

    def __init__(self, example: int = 1, d: int = 2, input_lag: int | None = None,
                 initial_output: Sequence[float] = (0.0, 0.0), scale: float = 1.0) -> None:
        self.scale = float(scale)
        self._nom = Example1Nominal()
        super().__init__(example, d, input_lag, initial_output)

    def _output(self, k: int) -> np.ndarray:
        y_past, u_past = self.regressor(k)
        u = self._U(k - self.d)
        F1, F2, omega = true_parts(self.example, y_past, u_past, k)
        F1n, F2n = self._nom.evaluate(y_past, u_past)
        nominal = F1n + F2n @ u
        return nominal + self.scale * ((F1 + F2 @ u + omega) - nominal)

    def reset(self) -> np.ndarray:
        y = super().reset()
        self.true_y = [tuple(y)]
        return y

    def step(self, u: Sequence[float]) -> np.ndarray:
        y = super().step(u)
        self.true_y.append(tuple(y))
        return y


def build_scenario_plant(values: Mapping[str, Any], plant: Any) -> Any:
    """The plant a parameter set describes: ``plant`` itself for ``nominal``, else the
    scenario's wrapper built with the same construction parameters."""
    sc = Scenario.from_values(values)
    counts = int(values.get("plant.encoder_counts", 0))
    if sc.kind == "nominal" and not counts:
        return plant
    if isinstance(plant, NarmaPlant):
        if sc.kind != "uncertainty":
            raise ValueError(f"plant.scenario {sc.kind!r} is for the DMR; the NARMA examples "
                             f"take {', '.join(NARMA_SCENARIOS)}")
        return ScaledNarmaPlant(plant.example, plant.d, plant.input_lag,
                                plant.initial_output, scale=sc.uncertainty_scale)
    if sc.kind == "uncertainty":
        raise ValueError("plant.scenario 'uncertainty' is for the NARMA examples; the DMR's "
                         "model uncertainty is 'mismatch'")
    if counts and isinstance(plant, NarmaPlant):
        raise ValueError("plant.encoder_counts is for the DMR")
    return ScenarioDMRPlant(plant.params, sc, h=plant.h, substeps=plant.substeps,
                            noise_std=plant.noise_std, rng=plant._rng,
                            initial_pose=plant.initial_pose, encoder_counts=counts)
