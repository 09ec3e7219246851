"""The robot-specific gains of ``robot.gains: derived``, on a parameter set.

The formulas are core/loops/robot_scales.py's; here they meet the schema: which settings a set
gives explicitly (used as given) and which are derived from the robot's constants.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from arnnedvsc_ros.core.loops.robot_scales import DERIVED, RobotScales, derived_gains, robot_scales
from arnnedvsc_ros.params.schema import BY_NAME


def scales_of(values: Mapping[str, Any]) -> RobotScales:
    """The robot's scales (core/loops/robot_scales.py) from a parameter set: the supply is the
    controller's voltage limit (what the controller knows of it)."""
    return robot_scales(values["controller.voltage_limit"], values["dmr.back_emf"],
                        values["dmr.gear_ratio"], values["dmr.wheel_radius"],
                        values["dmr.wheel_separation"], values["dmr.stick_band"],
                        values["sample_time"])


def derived_of(values: Mapping[str, Any]) -> dict[str, Any]:
    """The settings ``robot.gains: derived`` computes (core/robot_scales.DERIVED) on this
    robot, whether or not the set uses them."""
    return derived_gains(scales_of(values), values)


def overridden(values: Mapping[str, Any]) -> list[str]:
    """The derived settings a ``robot.gains: derived`` set gives explicitly (a value other
    than the schema default): those are used as given (e.g. the learning-off ablation's
    arnn.gamma), not derived."""
    return [name for name in DERIVED if values[name] != BY_NAME[name].default]


def with_derived_gains(values: Mapping[str, Any]) -> Mapping[str, Any]:
    """``values`` with each derived setting computed from the robot's constants when
    ``robot.gains`` is ``derived`` (except those :func:`overridden` gives); ``values``
    itself when ``explicit``."""
    if values.get("robot.gains", "explicit") != "derived":
        return values
    keep = set(overridden(values))
    return {**values, **{k: x for k, x in derived_of(values).items() if k not in keep}}

