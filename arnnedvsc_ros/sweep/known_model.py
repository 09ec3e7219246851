"""The robot controller given the true robot's constants: what exact knowledge of them gives.

A constant model-error scenario (``plant.scenario: mismatch``: mass, inertia, friction or
resistance scaled from the start) changes the true robot only. Its *known-model* twin gives
the controller's nominal model those same true constants (``dmr.*``) and runs the plant
without the scenario, so the true robot is the same and the model error the network was
meant to learn is gone. With learning off,

    err(learning off) / err(known model, learning off)

says how much of the learning-off controller's error the scenario's constants make. It is no
bound on learning: the network also learns what no constant describes (the breakaway from
stick), and on the robustness page it beats the known model by far.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.core.simulation.scenarios import Scenario, true_params


def is_constant_mismatch(values: Mapping[str, Any]) -> bool:
    """A scenario whose true robot differs from the model by constants fixed from the start."""
    return values["plant.scenario"] == "mismatch"


def known_model_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with the controller's model set to the true robot's constants and the plant
    run without the scenario (validated). Only for :func:`is_constant_mismatch` runs."""
    if not is_constant_mismatch(values):
        raise ValueError(f"plant.scenario {values['plant.scenario']!r}: the known-model twin "
                         "is defined for the constant mismatch scenario only")
    truth = true_params(DMRParams.from_values(values), Scenario.from_values(values))
    out = dict(values)
    for f in dataclasses.fields(DMRParams):
        v = getattr(truth, f.name)
        out[f"dmr.{f.name}"] = list(v) if isinstance(v, tuple) else v
    out["plant.scenario"] = "nominal"
    return params.validate(out)
