"""ROS parameters of a node, declared from the one schema in :mod:`arnnedvsc_ros.params`.

``declare(node, name)`` declares every parameter the node uses (``params.declared_by``),
with a ParameterDescriptor (type, description with the unit, range, read-only), reads them
back and validates the whole set, including the values given for the other nodes, so every
node refuses a bad preset alike; ``LiveParameters`` then checks each live change against the
whole law (``params.validate``) before it is accepted.

``LiveParameters`` also stands in front of rclpy's set_parameters services, because rclpy
accepts the empty name as a new parameter, refuses an unknown name with an empty list
("undeclared parameter(s): []"), names no parameter in a type error, refuses an integer for
a double and a read-only value set to what it already is (so ``ros2 param load`` of a
``ros2 param dump`` fails): here each of those is decided, named, logged and counted.
"""

from __future__ import annotations

import math
import time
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
from arnnedvsc_ros.limits import brief
from arnnedvsc_ros.params import ParameterError

# a client's refusals: at most this many log lines per window, all of them counted
REJECTIONS_PER_WINDOW = 5
REJECTION_WINDOW_S = 10.0
REASON_CHARS = 190  # of a refusal's reason, in the log and the reply

_PTYPE = {
    params.DOUBLE: ParameterType.PARAMETER_DOUBLE,
    params.INT: ParameterType.PARAMETER_INTEGER,
    params.STR: ParameterType.PARAMETER_STRING,
    params.BOOL: ParameterType.PARAMETER_BOOL,
    params.DOUBLES: ParameterType.PARAMETER_DOUBLE_ARRAY,
    params.STRS: ParameterType.PARAMETER_STRING_ARRAY,
}
_RCLPY_TYPE = {
    params.DOUBLE: Parameter.Type.DOUBLE,
    params.INT: Parameter.Type.INTEGER,
    params.DOUBLES: Parameter.Type.DOUBLE_ARRAY,
    params.STRS: Parameter.Type.STRING_ARRAY,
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


def _override_values(node: Node) -> dict[str, Any]:
    """The values the params file and ``-p`` gave this node for schema names."""
    overrides = getattr(node, "_parameter_overrides", {}) or {}
    return {n: _from_ros(p.value) for n, p in overrides.items() if n in params.BY_NAME}


def seconds_ns(seconds: float) -> int:
    """A timeout in integer nanoseconds; the schema bounds it, this keeps ``int()`` finite
    whatever reaches it."""
    return int(min(max(seconds, 0.0), 1e6) * 1e9)


def declare(node: Node, node_name: str) -> dict[str, Any]:
    """Declare ``node_name``'s parameters on ``node``; return the validated full values dict.

    Raises :class:`ParameterError` (naming parameter, value and rule) if any value from the
    command line or the params file is of the wrong type, out of range, or breaks a rule
    between parameters. Call this before creating any publisher.
    """
    given = _override_values(node)
    ctype = params.BY_NAME["controller.type"].check(
        given.get("controller.type", params.BY_NAME["controller.type"].default))
    plist = params.declared_by(node_name, ctype)
    _widen_integer_overrides(node, params.SCHEMA)
    given = _override_values(node)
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
    # the names of the other nodes too: a preset one node refuses, every node refuses
    return params.validate({**given, **values})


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
        self._window_start = -math.inf
        self._logged_in_window = 0
        self._unlogged = 0  # refusals since the last logged one that were not logged
        self._counted = False  # the refusal in flight was counted by _on_set already
        node.add_on_set_parameters_callback(self._on_set)
        self._guard_services()

    # --- in front of rclpy's set_parameters services -------------------------------------------
    def _guard_services(self) -> None:
        for srv in self.node.services:
            kind = srv.srv_name.rsplit("/", 1)[-1]
            if kind == "set_parameters":
                srv.callback = self._serve_set
            elif kind == "set_parameters_atomically":
                srv.callback = self._serve_set_atomically

    def _refuse(self, reason: str) -> SetParametersResult:
        reason = _bounded(reason)
        self._rejection(reason)
        return SetParametersResult(successful=False, reason=reason)

    def _rejection(self, reason: str) -> None:
        """Count a refusal; log it unless the log has had its burst lately (a client cannot
        flood the log: the next line says how many went unlogged)."""
        self.rejected += 1
        now = time.monotonic()
        if now - self._window_start >= REJECTION_WINDOW_S:
            self._window_start, self._logged_in_window = now, 0
        if self._logged_in_window >= REJECTIONS_PER_WINDOW:
            self._unlogged += 1
            return
        self._logged_in_window += 1
        more = (f" (and {self._unlogged} more not logged; {self.rejected} rejected in all)"
                if self._unlogged else "")
        self._unlogged = 0
        self.node.get_logger().warning(f"rejected parameter change: {_bounded(reason)}{more}")

    def _screen(self, msg) -> Parameter | SetParametersResult | None:
        """One requested parameter: the Parameter to set, a refusal, or None (nothing to do:
        a read-only value set to what it is)."""
        name = msg.name
        if not name:
            return self._refuse("parameter '': the empty name is not a parameter")
        if not self.node.has_parameter(name):
            p = params.BY_NAME.get(name)
            why = (f"not used by this node (used by {', '.join(sorted(p.nodes))})" if p
                   else "unknown parameter (see docs/parameters.md)")
            return self._refuse(f"parameter '{name}': {why} on "
                                f"{self.node.get_fully_qualified_name()}")
        prm = Parameter.from_parameter_msg(msg)
        p = params.BY_NAME.get(name)
        if p is None:  # use_sim_time and other ROS-owned parameters: rclpy decides, except
            # that a read-only one set to what it is (a loaded dump) is no change at all
            unchanged = prm.value == self.node.get_parameter(name).value
            return None if unchanged and self.node.describe_parameter(name).read_only else prm
        value = _from_ros(prm.value)
        try:
            clean = p.check(value)  # the schema's type rule: an integer is a double too
        except ParameterError as exc:
            return self._refuse(str(exc))
        if p.read_only:
            if clean == self.values.get(name):
                return None
            return self._refuse(f"parameter '{name}' = {brief(value)}: read-only (set at "
                                f"start-up; it is {brief(self.values.get(name))})")
        return Parameter(name, _RCLPY_TYPE.get(p.type, prm.type_), _to_ros(p, clean))

    def _set(self, plist: list[Parameter]) -> SetParametersResult:
        self._counted = False
        result = self.node.set_parameters_atomically(plist)
        if not result.successful and not self._counted:
            # refused by rclpy itself (e.g. use_sim_time of a wrong type)
            self._rejection(result.reason)
        self._counted = False
        if not result.successful:
            result.reason = _bounded(result.reason)
        return result

    def _serve_set(self, request, response):
        for msg in request.parameters:
            got = self._screen(msg)
            if got is None:
                response.results.append(SetParametersResult(successful=True))
            elif isinstance(got, SetParametersResult):
                response.results.append(got)
            else:
                response.results.append(self._set([got]))
        return response

    def _serve_set_atomically(self, request, response):
        plist = []
        for msg in request.parameters:
            got = self._screen(msg)
            if isinstance(got, SetParametersResult):
                response.result = got
                return response
            if got is not None:
                plist.append(got)
        response.result = self._set(plist) if plist else SetParametersResult(successful=True)
        return response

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
            clean = params.validate(candidate, changed=sorted(changed))
            if self._apply is not None:
                self._apply(clean, changed)
        except ParameterError as exc:
            self._counted = True
            self._rejection(str(exc))
            return SetParametersResult(successful=False, reason=_bounded(str(exc)))
        self.values = clean
        self.accepted += 1
        self.node.get_logger().info(
            "parameter change applied: " + ", ".join(f"{n}={clean[n]}" for n in sorted(changed)))
        return SetParametersResult(successful=True)


def _bounded(text: str, width: int = REASON_CHARS) -> str:
    """A refusal's reason cut to ``width`` characters (a name or value can be any size)."""
    text = " ".join(str(text).split())
    return text if len(text) <= width else text[:width - 3] + "..."


def require_dmr(values: Mapping[str, Any], who: str) -> None:
    """The ROS nodes simulate and control the DMR; the NARMA examples, and learning from the
    true rates, run offline only."""
    if values["plant.model"] != "dmr":
        raise ParameterError("plant.model", values["plant.model"],
                             f"the ROS {who} runs the DMR only (NARMA examples: arnnedvsc sim)")
    if values["robot.learning_source"] == "truth":  # a node has no true rates to give it
        raise ParameterError("robot.learning_source", "truth", f"the ROS {who} learns from "
                             "what it measures: measured|observer (truth is for sim/sweep)")
