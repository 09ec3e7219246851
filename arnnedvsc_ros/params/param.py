"""What a parameter is: its node names, types, the record of one parameter and its check.

Every reader coerces a value by :meth:`Param.check` and reports a broken rule as a
:class:`ParameterError` that names the parameter, its value and the rule.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from arnnedvsc_ros.limits import brief

# Which processes use a parameter. "sim" is the offline simulator (it reads all).
PLANT, TRAJ, CTRL, REC = "plant_simulator", "trajectory", "controller", "recorder"
# the real robot's nodes (docs/real-robot.md); the robot controller also uses CTRL's
# parameters and the fake robot PLANT's (``USES``)
ROBOT, ODOMETRY, FAKE, WATCHDOG = "robot_controller", "odometry", "fake_robot", "command_watchdog"
ALL_NODES = frozenset({PLANT, TRAJ, CTRL, REC, ROBOT, ODOMETRY, FAKE, WATCHDOG})
USES = {ROBOT: frozenset({CTRL, ROBOT}), FAKE: frozenset({PLANT, FAKE})}

DOUBLE, INT, STR, BOOL, DOUBLES = "double", "integer", "string", "bool", "double_array"
STRS = "string_array"


class ParameterError(ValueError):
    """A parameter value breaks a rule. The message names the parameter, its value and the rule.

    ``partners`` are the other parameters of a rule between several (``n_s1 > n_s2 > S*``):
    :func:`validate` re-words the error on the one of them that was set (``changed``).
    """

    def __init__(self, name: str, value: Any, rule: str,
                 partners: Mapping[str, Any] | None = None) -> None:
        self.name, self.value, self.rule = name, value, rule
        self.partners = dict(partners or {})
        with_ = ", ".join(f"{n} = {v!r}" for n, v in self.partners.items())
        super().__init__(f"parameter '{name}' = {brief(value)}: {rule}"
                         + (f" (with {with_})" if with_ else ""))

    def naming(self, changed: Iterable[str]) -> ParameterError:
        """The same broken rule, told on the first of ``changed`` it involves, with its
        partners' values (a change of ``arnn.ns1`` is refused naming ``arnn.ns1``)."""
        if self.name in changed:
            return self
        involved = {self.name: self.value, **self.partners}
        for name in changed:
            if name in self.partners:
                return ParameterError(name, self.partners[name], self.rule,
                                      {n: v for n, v in involved.items() if n != name})
        return self


@dataclass(frozen=True)
class Param:
    """One parameter. ``lo``/``hi`` bound each element; ``*_open`` makes the bound strict."""

    name: str
    type: str
    default: Any
    unit: str
    description: str
    nodes: frozenset[str]
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = False

    def range_text(self) -> str:
        """The allowed values as a short human string, e.g. ``(0, 1]`` or ``causal|paper``."""
        if self.choices:
            return "|".join(self.choices)
        if self.lo is None and self.hi is None:
            return ""
        fmt = (lambda x: str(int(x))) if self.type == INT else (lambda x: f"{x:g}")
        lo = "-inf" if self.lo is None else fmt(self.lo)
        hi = "inf" if self.hi is None else fmt(self.hi)
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}" + (
            ")" if self.hi_open or self.hi is None else "]"
        )

    def check(self, value: Any) -> Any:
        """Coerce ``value`` to this parameter's type and check its range; return the clean value."""
        v = _coerce(self, value)
        elems = v if self.type == DOUBLES else [v] if self.type in (DOUBLE, INT) else []
        if self.type == DOUBLES and self.length is not None and len(v) != self.length:
            raise ParameterError(self.name, value, f"needs exactly {self.length} numbers")
        for x in elems:
            if not math.isfinite(x):
                raise ParameterError(self.name, value, "must be finite")
            if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
                raise ParameterError(self.name, value, f"must lie in {self.range_text()}")
            if self.hi is not None and (x > self.hi or (self.hi_open and x == self.hi)):
                raise ParameterError(self.name, value, f"must lie in {self.range_text()}")
        if self.choices and v not in self.choices:
            raise ParameterError(self.name, value, f"must be one of {self.range_text()}")
        return v


def _is_number(x: Any) -> bool:
    """An int or a float, never a bool or a string: the one rule for every reader.

    ROS takes an integer for a double parameter (``ros_params`` widens it) but no string and
    no double for an integer, so offline takes the same: ``substeps: 25.0`` and
    ``c3: '400.0'`` are refused by ``sim`` and by every node alike.
    """
    return isinstance(x, int | float | np.integer | np.floating) and not isinstance(
        x, bool | np.bool_)


def _coerce(p: Param, value: Any) -> Any:
    try:
        if p.type == DOUBLE:
            if not _is_number(value):
                raise TypeError
            return float(value)
        if p.type == INT:
            if not _is_number(value) or isinstance(value, float | np.floating):
                raise TypeError
            return int(value)
        if p.type == BOOL:
            if not isinstance(value, bool | np.bool_):
                raise TypeError
            return bool(value)
        if p.type == STR:
            if not isinstance(value, str):
                raise TypeError
            return value
        if p.type == STRS:
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise TypeError
            items = list(value)
            if not items or not all(isinstance(x, str) and x for x in items):
                raise TypeError
            return items
        if p.type == DOUBLES:
            if isinstance(value, str | bytes) or not isinstance(value, Iterable):
                raise TypeError
            items = list(value)
            if not all(_is_number(x) for x in items):
                raise TypeError
            return [float(x) for x in items]
    except (TypeError, ValueError):
        raise ParameterError(p.name, value, f"must be of type {p.type}") from None
    raise AssertionError(p.type)
