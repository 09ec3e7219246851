"""A recorded experiment as the fit needs it: voltages and wheel rates on the sample grid.

Read with the analysis' own reader (:func:`~arnnedvsc_ros.analysis.load.load_run`); the
checks that make a bag unusable for identification raise :class:`IdentifyError` in one line:
no voltages, voltages the driver clipped (beyond the supply), a saturated controller, wheel
rates that stay pinned at their extreme while the voltage moves (a clipped sensor).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import params


class IdentifyError(ValueError):
    """A recording or a request the identification cannot use; the message is one line."""


@dataclass
class Experiment:
    """One recording: ``u[k]`` the command answering sample k, ``rates[k]`` the measured
    wheel rates [phi_l, phi_r] at k, ``values`` the parameters it ran with (or defaults)."""

    name: str
    h: float
    u: np.ndarray
    rates: np.ndarray
    values: dict[str, Any]
    recorded: bool  # the bag carried its parameter set
    ros: bool = False  # recorded by the ROS nodes (their timing), not offline
    delay_samples: int | None = None  # given (--delay); else from the recorded timing
    stamps: np.ndarray | None = None  # of the samples [ns]

    @property
    def delay(self) -> int:
        """Samples between a measurement and the period its answer acts over."""
        if self.delay_samples is not None:
            return self.delay_samples
        return params.compute_delay_of(self.values, ros=self.ros)

    def applied(self) -> np.ndarray:
        """The voltage held over period k -> k+1 (``delay`` samples after its answer)."""
        d = self.delay
        out = np.zeros_like(self.u)
        out[d:] = self.u[:len(self.u) - d]
        return out

    @property
    def mean_rate(self) -> bool:
        """Encoder rates are count differences (the mean over the period); exact rates are
        the rate at the sample (a recording with no parameters: encoders assumed)."""
        return not self.recorded or self.values.get("plant.encoder_counts", 0) > 0


def _rates_of(y: np.ndarray, values: dict[str, Any]) -> np.ndarray:
    r, sep = values["dmr.wheel_radius"], values["dmr.wheel_separation"]
    return np.column_stack([(y[:, 0] + 0.5 * sep * y[:, 1]) / r,
                            (y[:, 0] - 0.5 * sep * y[:, 1]) / r])


def check_clipping(name: str, u: np.ndarray, rates: np.ndarray, values: dict[str, Any],
                   recorded: bool, saturated: np.ndarray | None) -> None:
    """Refuse an experiment whose voltages or rates were clipped (see the module docstring)."""
    if recorded:
        supply = values["plant.supply_voltage"]
        over = np.flatnonzero(np.abs(u).max(axis=1) > supply * (1.0 + 1e-9))
        if over.size:
            k = int(over[0])
            raise IdentifyError(
                f"{name}: saturated experiment: {over.size} commands exceed "
                f"plant.supply_voltage = {supply:g} V (first at t = {k * values['sample_time']:.3f}"
                f" s, {np.abs(u[k]).max():.3g} V); the driver clipped them, so the motors did "
                "not get the recorded voltages: rerun with excitation.max_voltage below the "
                "supply")
    if saturated is not None and saturated.size and np.mean(saturated) > 0.01:
        raise IdentifyError(f"{name}: saturated experiment: the controller saturated in "
                            f"{100 * np.mean(saturated):.1f} % of the samples; identify from "
                            "an open-loop excitation (config/excitation.yaml) below the limit")
    for i, side in enumerate(("left", "right")):
        a = np.abs(rates[:, i])
        top = a.max()
        if top <= 0.0:
            continue
        pinned = a >= top * (1.0 - 1e-12)
        # the longest run of samples at the extreme, and how much the voltage moved in it
        edges = np.flatnonzero(np.diff(np.concatenate([[0], pinned.astype(int), [0]])))
        for s, e in zip(edges[::2], edges[1::2], strict=True):
            if e - s >= 40:
                span = np.ptp(u[s:e, i])
                if span > 0.05 * max(np.ptp(u[:, i]), 1e-12):
                    raise IdentifyError(
                        f"{name}: clipped experiment: the {side} wheel rate stays at "
                        f"{rates[s, i]:.4g} rad/s for {e - s} samples while its voltage "
                        f"moves by {span:.3g} V (a sensor or driver limit); lower "
                        "excitation.max_voltage or raise the limit")


def load_experiment(path: str | Path, config: str | Path | None = None) -> Experiment:
    """The experiment of the bag ``path``; ``config`` gives the parameters for a bag that
    carries none (its sample time, geometry and the starting constants)."""
    from arnnedvsc_ros.analysis.load import load_run, resolve_topics
    from arnnedvsc_ros.bag.reader import bag_info
    from arnnedvsc_ros.topics import CONTROLLER_STATE, MOTOR_VOLTAGES, WHEEL_STATES, paper_order

    path = Path(path)
    info = bag_info(path)
    counts = {t.name: t.count for t in info.topics}
    _, found = resolve_topics({t.name: t.type for t in info.topics}, None, path)
    if counts.get(found.get(MOTOR_VOLTAGES, ""), 0) == 0 and \
            counts.get(found.get(CONTROLLER_STATE, ""), 0) == 0:
        raise IdentifyError(f"{path}: no voltages: the bag has no {MOTOR_VOLTAGES} (nor "
                            f"{CONTROLLER_STATE}) messages; identify fits the model to the "
                            "voltages the motors were given: record that topic")
    if counts.get(found.get(WHEEL_STATES, ""), 0) == 0:
        raise IdentifyError(f"{path}: no wheel rates: the bag has no {WHEEL_STATES} messages")
    run = load_run(path)
    recorded = run.values is not None
    values = dict(run.values) if recorded else params.load(config)
    if config is not None and recorded:
        values.update({k: v for k, v in params.load(config).items() if k.startswith("dmr.")})
    # the reader gives the wire's (REP-103) wheel order; the plant and dmr.* pairs number
    # the wheels the paper's way
    u = applied_by_driver(paper_order(np.asarray(run.u, float)), run.answered, values)
    rates = _rates_of(np.asarray(run.y, float), values)
    if not np.isfinite(u).all() or not np.isfinite(rates).all():
        raise IdentifyError(f"{path}: non-finite voltages or rates in the bag")
    check_clipping(str(path), u, rates, values, recorded, run.saturated)
    return Experiment(path.name, float(values["sample_time"]), u, rates, values, recorded,
                      ros=run.source == "ros", stamps=np.asarray(run.stamps, np.int64))


def applied_by_driver(u: np.ndarray, answered: np.ndarray | None,
                      values: dict[str, Any]) -> np.ndarray:
    """The voltage the motor driver held for each sample: the answer, or with none the last
    one until ``plant.command_timeout``, then 0 V (the reader already holds the last)."""
    if answered is None or answered.all():
        return u
    out = u.copy()
    limit = round(values["plant.command_timeout"] / values["sample_time"])
    run = 0
    for k in np.flatnonzero(~answered):
        run = run + 1 if k > 0 and not answered[k - 1] else 1
        if run > limit:
            out[k] = 0.0
    return out


def contiguous(e: Experiment, shortest: float = 1.0) -> list[Experiment]:
    """``e`` cut where its sample stamps jump (samples missing from the bag: a model run
    across the gap would see voltages out of time); pieces under ``shortest`` s dropped."""
    if e.stamps is None or len(e.stamps) < 2:
        return [e]
    gap = np.flatnonzero(np.diff(e.stamps) > 1.5e9 * e.h)
    if not gap.size:
        return [e]
    bounds = [0, *(gap + 1).tolist(), len(e.u)]
    out = []
    for i, (a, b) in enumerate(itertools.pairwise(bounds)):
        if (b - a) * e.h >= shortest:
            out.append(Experiment(f"{e.name}#{i}", e.h, e.u[a:b], e.rates[a:b], e.values,
                                  e.recorded, e.ros, e.delay_samples, e.stamps[a:b]))
    return out
