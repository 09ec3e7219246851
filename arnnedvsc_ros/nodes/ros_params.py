"""ROS parameters of a node, declared from the one schema in :mod:`arnnedvsc_ros.params`.

``declare(node, name)`` declares every parameter ``params.for_node(name)`` lists, with a
ParameterDescriptor (type, description with the unit, range, read-only), reads them back and
validates the whole set; ``LiveParameters`` then checks each live change against the whole
law (``params.validate``) before it is accepted.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from arnnedvsc_ros import params
from arnnedvsc_ros.params import ParameterError

_PTYPE = {
    params.DOUBLE: ParameterType.PARAMETER_DOUBLE,
    params.INT: ParameterType.PARAMETER_INTEGER,
    params.STR: ParameterType.PARAMETER_STRING,
    params.BOOL: ParameterType.PARAMETER_BOOL,
    params.DOUBLES: ParameterType.PARAMETER_DOUBLE_ARRAY,
}
_RCLPY_TYPE = {
    params.DOUBLE: Parameter.Type.DOUBLE,
    params.INT: Parameter.Type.INTEGER,
    params.DOUBLES: Parameter.Type.DOUBLE_ARRAY,
}


def descriptor(p: params.Param) -> ParameterDescriptor:
    """The ROS descriptor of one schema entry (what ``ros2 param describe`` shows)."""
    unit = f" [{p.unit}]" if p.unit else ""
    d = ParameterDescriptor(name=p.name, type=_PTYPE[p.type], description=p.description + unit,
                            read_only=p.read_only)
    scalar = p.type in (params.DOUBLE, params.INT)
    # rclpy enforces a range only on scalars and only as a closed interval; open bounds,
    # one-sided bounds, per-element bounds of arrays and choices are told in text (and
    # enforced by params.validate in the set-parameters callback).
    if scalar and p.lo is not None and p.hi is not None:
        if p.type == params.DOUBLE:
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                         to_value=float(p.hi), step=0.0)]
        else:
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=1)]
    notes = []
    rng = p.range_text()
    if rng and (p.choices or not scalar or p.lo is None or p.hi is None or p.lo_open
                or p.hi_open):
        notes.append(f"one of {rng}" if p.choices else
                     f"{'each element ' if not scalar else ''}in {rng}")
    if p.length is not None:
        notes.append(f"exactly {p.length} elements")
    notes.append("whole set validated (params.validate)")
    d.additional_constraints = "; ".join(notes)
    return d


def _to_ros(p: params.Param, value: Any) -> Any:
    if p.type == params.DOUBLES:
        return [float(x) for x in value]
    return value


def _from_ros(value: Any) -> Any:
    # rclpy hands arrays back as array.array; the schema wants lists
    if hasattr(value, "tolist") and not isinstance(value, str | bytes):
        return value.tolist()
    return value


def _widen_integer_overrides(node: Node, plist: tuple[params.Param, ...]) -> None:
    """YAML ``c3: 400`` for a double parameter: accept it as 400.0, as ``params.validate`` does.

    rclpy would otherwise reject the integer at declaration with a type error.
    """
    overrides = getattr(node, "_parameter_overrides", None)
    if not isinstance(overrides, dict):
        return
    for p in plist:
        ov = overrides.get(p.name)
        if ov is None:
            continue
        if p.type == params.DOUBLE and ov.type_ == Parameter.Type.INTEGER:
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE, float(ov.value))
        elif p.type == params.DOUBLES and ov.type_ == Parameter.Type.INTEGER_ARRAY:
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE_ARRAY,
                                          [float(x) for x in ov.value])


def declare(node: Node, node_name: str) -> dict[str, Any]:
    """Declare ``node_name``'s parameters on ``node``; return the validated full values dict.

    Raises :class:`ParameterError` (naming parameter, value and rule) if any value from the
    command line or the params file is of the wrong type, out of range, or breaks a rule
    between parameters. Call this before creating any publisher.
    """
    plist = params.for_node(node_name)
    _widen_integer_overrides(node, plist)
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    for p in plist:
        try:
            node.declare_parameter(p.name, _to_ros(p, p.default), descriptor(p))
        except (InvalidParameterTypeException, InvalidParameterValueException,
                ParameterException) as exc:
            given = overrides.get(p.name)
            value = _from_ros(given.value) if given is not None else "?"
            raise ParameterError(p.name, value, f"must be of type {p.type}"
                                 + (f" in {p.range_text()}" if p.range_text() else "")
                                 + f" ({type(exc).__name__})") from None
    values = {p.name: _from_ros(node.get_parameter(p.name).value) for p in plist}
    return params.validate(values)


class LiveParameters:
    """Validates every live change against the whole parameter set, then hands it on.

    ``apply(values, changed)`` is called with the new full values dict and the changed names
    after a change passed ``params.validate``; if it raises ``ParameterError`` the change is
    rejected with that reason. The node keeps ``self.values`` current.
    """

    def __init__(self, node: Node, values: dict[str, Any],
                 apply: Callable[[dict[str, Any], set[str]], None] | None = None) -> None:
        self.node = node
        self.values = dict(values)
        self._apply = apply
        self.rejected = 0
        self.accepted = 0
        node.add_on_set_parameters_callback(self._on_set)

    def _on_set(self, changes: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        changed: set[str] = set()
        for prm in changes:
            if prm.name not in params.BY_NAME:
                continue  # use_sim_time and other ROS-owned parameters
            candidate[prm.name] = _from_ros(prm.value)
            changed.add(prm.name)
        if not changed:
            return SetParametersResult(successful=True)
        try:
            clean = params.validate(candidate)
            if self._apply is not None:
                self._apply(clean, changed)
        except ParameterError as exc:
            self.rejected += 1
            self.node.get_logger().warning(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.values = clean
        self.accepted += 1
        self.node.get_logger().info(
            "parameter change applied: " + ", ".join(f"{n}={clean[n]}" for n in sorted(changed)))
        return SetParametersResult(successful=True)


def require_dmr(values: Mapping[str, Any], who: str) -> None:
    """The ROS nodes simulate and control the DMR; the NARMA examples run offline only."""
    if values["plant.model"] != "dmr":
        raise ParameterError("plant.model", values["plant.model"],
                             f"the ROS {who} runs the DMR only (NARMA examples: arnnedvsc sim)")
