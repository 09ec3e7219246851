"""The search space of a tune: which parameters (or array elements) vary, and over what.

A SPEC's ``space`` maps a key to a range::

    dvsc.c1: {low: 0.5, high: 1.9}               # a double, uniform
    dvsc.c3: {low: 10.0, high: 2000.0, log: true} # a double, log-uniform
    arnn.neurons: {low: 2, high: 12}              # an integer parameter: an integer range
    dvsc.gain_form: {choices: [shifted, literal]} # any parameter: a list of choices
    arnn.eta[1]: {low: 0.01, high: 0.5}           # one element of an array parameter
    surface.h1[*]: {low: 0.0, high: 0.9}          # every element of an array, tied

Every range is checked against the schema (``params.SCHEMA``) before anything runs, so a
sampled value is always inside the parameter's own bounds; rules *between* parameters are
left to ``params.validate`` on each sampled set (a set that breaks one is pruned).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.core.loops.robot_scales import DERIVED
from arnnedvsc_ros.params import ParameterError

_KEY = re.compile(r"^(?P<name>[A-Za-z_][\w.]*)(\[(?P<index>\d+|\*)\])?$")
_RANGE_KEYS = {"low", "high", "log", "step"}


@dataclass(frozen=True)
class Dim:
    """One searched dimension: ``key`` as written in the SPEC (also the Optuna name)."""

    key: str
    name: str                  # the schema parameter
    index: int | None = None   # the array element, or None (scalar, or every element tied)
    tied: bool = False         # ``[*]``: one value for every element
    kind: str = "float"        # float | int | choice
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    step: int | None = None
    choices: tuple[Any, ...] = ()

    def suggest(self, trial: Any) -> Any:
        """Draw this dimension's value from an Optuna trial."""
        if self.kind == "choice":
            return trial.suggest_categorical(self.key, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.key, int(self.low), int(self.high),
                                     step=self.step or 1, log=self.log)
        return trial.suggest_float(self.key, self.low, self.high, log=self.log)


def _err(key: str, spec: Any, rule: str) -> ParameterError:
    return ParameterError(f"space.{key}", spec, rule)


def _check_value(p: params.Param, key: str, spec: Any, value: Any, what: str) -> None:
    """``value`` (a scalar; for arrays: one element) must pass the schema's own check."""
    probe = [value] * (p.length or 1) if p.type == params.DOUBLES else value
    try:
        p.check(probe)
    except ParameterError as exc:
        raise _err(key, spec, f"{what} {value!r} is not a valid {p.name} ({exc.rule})") from None


def parse_dim(key: str, spec: Any) -> Dim:
    """One ``space`` entry, checked against the schema."""
    m = _KEY.match(str(key))
    if not m:
        raise _err(key, spec, "a key is NAME, NAME[i] or NAME[*]")
    name, idx = m["name"], m["index"]
    p = params.BY_NAME.get(name)
    if p is None:
        raise _err(key, spec, f"unknown parameter '{name}' (see docs/parameters.md)")
    if p.type == params.DOUBLES and idx is None:
        raise _err(key, spec, f"{name} is an array: tune one element ({name}[0]) or all of "
                   f"them tied ({name}[*])")
    if p.type != params.DOUBLES and idx is not None:
        raise _err(key, spec, f"{name} is not an array: drop the [{idx}]")
    index = None if idx in (None, "*") else int(idx)
    if index is not None and p.length is not None and index >= p.length:
        raise _err(key, spec, f"{name} has {p.length} elements: index 0..{p.length - 1}")
    if not isinstance(spec, Mapping):
        raise _err(key, spec, "needs {low, high[, log]} or {choices: [...]}")
    base = {"key": str(key), "name": name, "index": index, "tied": idx == "*"}
    if "choices" in spec:
        return _choice_dim(p, str(key), spec, base)
    return _range_dim(p, str(key), spec, base)


def _choice_dim(p: params.Param, key: str, spec: Mapping[str, Any], base: dict) -> Dim:
    if set(spec) != {"choices"}:
        raise _err(key, spec, "{choices: [...]} takes no other keys")
    opts = spec["choices"]
    if not isinstance(opts, list) or not opts:
        raise _err(key, spec, "choices must be a non-empty list")
    for c in opts:
        if not isinstance(c, bool | int | float | str):
            raise _err(key, spec, f"choice {c!r} must be a number, a string or a bool")
        _check_value(p, key, spec, c, "choice")
    return Dim(kind="choice", choices=tuple(opts), **base)


def _range_dim(p: params.Param, key: str, spec: Mapping[str, Any], base: dict) -> Dim:
    unknown = sorted(set(spec) - _RANGE_KEYS)
    if unknown or "low" not in spec or "high" not in spec:
        raise _err(key, spec, "a range is {low, high[, log][, step]} (or {choices: [...]})")
    if p.type not in (params.DOUBLE, params.INT, params.DOUBLES):
        raise _err(key, spec, f"{p.name} is a {p.type}: give {{choices: [...]}}")
    is_int = p.type == params.INT
    low, high, log = spec["low"], spec["high"], spec.get("log", False)
    for what, x in (("low", low), ("high", high)):
        if isinstance(x, bool) or not isinstance(x, int | float) or (is_int and not
                                                                      float(x).is_integer()):
            raise _err(key, spec, f"{what} must be {'an integer' if is_int else 'a number'}")
    if not isinstance(log, bool):
        raise _err(key, spec, "log must be true or false")
    if not low < high:
        raise _err(key, spec, f"low < high is required (got {low} and {high})")
    if log and low <= 0:
        raise _err(key, spec, "a log range needs low > 0")
    step = spec.get("step")
    if step is not None and (not is_int or not isinstance(step, int) or step < 1 or log):
        raise _err(key, spec, "step is for linear integer ranges: an integer >= 1")
    for what, x in (("low", low), ("high", high)):
        _check_value(p, key, spec, int(x) if is_int else float(x), what)
    return Dim(kind="int" if is_int else "float", low=float(low), high=float(high), log=log,
               step=step, **base)


def parse_space(doc: Any) -> list[Dim]:
    """The whole ``space``: at least one dimension, no element searched twice."""
    if not isinstance(doc, Mapping) or not doc:
        raise ParameterError("space", doc, "the search space is empty: give at least one "
                             "parameter with {low, high} or {choices: [...]}")
    dims = [parse_dim(k, v) for k, v in doc.items()]
    seen: dict[tuple[str, int | None], str] = {}
    for d in dims:
        p = params.BY_NAME[d.name]
        cells = [(d.name, i) for i in range(p.length or 0)] if d.tied else [(d.name, d.index)]
        for c in cells:
            if c in seen:
                raise _err(d.key, doc[d.key], f"overlaps {seen[c]}: search each element once")
            seen[c] = d.key
    return dims


def overrides_of(dims: list[Dim], sampled: Mapping[str, Any], base: Mapping[str, Any]
                 ) -> dict[str, Any]:
    """The parameter values a sampled point sets (array elements merged into ``base``'s
    arrays); ``sampled`` maps each dimension's key to its value."""
    out: dict[str, Any] = {}
    for d in dims:
        value = sampled[d.key]
        if d.tied:
            out[d.name] = [value] * len(base[d.name])
        elif d.index is not None:
            arr = list(out.get(d.name, base[d.name]))
            arr[d.index] = value
            out[d.name] = arr
        else:
            out[d.name] = value
    return out


def base_point(dims: list[Dim], base: Mapping[str, Any]) -> dict[str, Any]:
    """The base preset's own values as a point of the space: the first trial of a study, so
    that a tune never ends worse than its base on its own runs. A base value the space cannot
    hold (outside its range, not among its choices, off an integer step, or a tied array
    whose elements differ) is refused with a ParameterError naming it: the tune would
    otherwise start from a point that is not the base."""
    point: dict[str, Any] = {}
    for d in dims:
        if base.get("robot.gains") == "derived" and d.name in DERIVED:
            raise _err(d.key, d.name, f"the base preset derives {d.name} from the robot's "
                       f"constants (robot.gains derived): tune {DERIVED[d.name]} instead")
        value = base[d.name]
        if d.tied:
            if len(set(value)) != 1:
                raise _err(d.key, value, f"the base preset's {d.name} has different elements "
                           f"{value}: tie them only where they are equal, or tune "
                           f"{d.name}[0], [1], ... one by one")
            value = value[0]
        elif d.index is not None:
            value = value[d.index]
        if d.kind == "choice":
            if value not in d.choices:
                raise _err(d.key, list(d.choices), f"the base preset's value {value!r} is not "
                           "among the choices; add it (trial 0 is the base preset)")
            point[d.key] = value
            continue
        if not d.low <= value <= d.high:
            raise _err(d.key, f"[{d.low:g}, {d.high:g}]", f"the base preset's value {value:g} "
                       "lies outside the range; widen it to include the base (trial 0 is the "
                       "base preset)")
        if d.kind == "int" and d.step and (int(value) - int(d.low)) % d.step:
            raise _err(d.key, f"step {d.step}", f"the base preset's value {value} is off the "
                       f"range's steps from {d.low:g}")
        point[d.key] = int(value) if d.kind == "int" else float(value)
    return point
