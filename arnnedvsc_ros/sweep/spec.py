"""Sweep specs: a YAML file that expands into a list of fully specified runs.

A spec (see ``config/sweep_small.yaml``)::

    base: dmr_circle.yaml          # ros__parameters preset, relative to the spec file
    set: {sim.duration: 15.0}      # overrides for every run
    controllers: [arnnedvsc, dvsc, pi]      # or {name: {overrides}}; controller.type = name
                                   # {name: {preset: dmr_robot.yaml, ...}}: the controller's
                                   # parameters of that preset (those only it uses), then
                                   # the overrides
    scenarios:                     # {name: {overrides}}; plant.scenario = name unless set
      nominal: {}
      disturbance: {scenario.disturbance_start: {uniform: [5.0, 9.0]}}
    grid: {dvsc.beta: [0.005, 0.01]}   # parameter sets: the cartesian product (optional)
    sets: {tuned: {arnn.ns1: 2.0}}     # named parameter sets (optional; added to the grid's)
    seeds: 20                      # 0..19, or a list of seeds
    random: {reference.radius: {uniform: [2.5, 3.25]}}   # Monte-Carlo, per seed

Every run is scenario x controller x parameter set x seed. A value written as a one-key
mapping ``{uniform: [a, b]}``, ``{normal: [mean, std]}``, ``{loguniform: [a, b]}`` or
``{choice: [x, y, ...]}`` is drawn per seed, from a generator seeded by (seed, the parameter's
name): the same seed draws the same value for every controller and scenario (paired
comparisons), in any process, in any order. The run's ``seed`` parameter is the seed too
(RNN initial weights, noise stream).

Sizes that follow the robot: ``{of: NAME, times: x}`` is x times the run's value of the
parameter NAME (``{of: dmr.mass, times: 0.5}``: a payload of half the robot's mass),
``{per: NAME, times: x}`` is x divided by it, and a distribution with ``of: NAME`` draws a
multiple of it (``{uniform: [0.8, 1.1], of: reference.radius}``: 0.8-1.1 x the preset's
radius). NAME's value is the run's own before any draw or relative value (for a parameter
that is itself drawn, the value below the draw: the base's or ``set``'s), element by element
for an array.

Precedence, lowest first: base preset, ``set``, ``random``, the scenario's, the
controller's, the parameter set's. Each run's key is a hash of its full validated
parameter set, so a changed spec reruns exactly the runs it changed.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arnnedvsc_ros import limits, params
from arnnedvsc_ros.core.loops.robot_scales import CONSTANTS as ROBOT_CONSTANTS
from arnnedvsc_ros.params import ParameterError, read_yaml_mapping

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice")
KEYS = ("base", "set", "controllers", "scenarios", "grid", "sets", "seeds", "random")
RECORD_VERSION = 1  # bump when what a run computes changes: every key changes with it


@dataclass
class RunSpec:
    """One run: its labels and its full validated parameter set."""

    scenario: str
    controller: str
    set: str
    seed: int
    values: dict[str, Any]
    drawn: dict[str, Any] = field(default_factory=dict)
    key: str = ""

    def task(self) -> dict[str, Any]:
        """What a worker needs (plain JSON types: picklable and shippable to Dask)."""
        return {"key": self.key, "scenario": self.scenario, "controller": self.controller,
                "set": self.set, "seed": self.seed, "values": self.values,
                "drawn": self.drawn}


def twin_task(task: Mapping[str, Any], values: Mapping[str, Any],
              controller: str) -> dict[str, Any]:
    """``task`` run with other (validated) ``values``, labelled ``controller``, under its own
    run key: an ablation's or a known-model twin."""
    return {**task, "controller": controller, "values": dict(values), "key": run_key(values)}


def run_key(values: Mapping[str, Any]) -> str:
    """A hash of the full parameter set, the record version and the compiled kernels' sources
    (a changed law or plant kernel gives other numbers for the same parameters, so a stored
    run of the old one must not be reused)."""
    from arnnedvsc_ros.core.jit import fingerprint

    text = json.dumps({"v": RECORD_VERSION, "values": dict(values), "kernels": fingerprint()},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def is_random(value: Any) -> bool:
    """A distribution ``{uniform: [a, b]}`` (etc.), optionally relative (``of: NAME``)."""
    if not isinstance(value, Mapping):
        return False
    keys = set(value) - {"of"}
    return len(keys) == 1 and next(iter(keys)) in DISTRIBUTIONS


def is_relative(value: Any) -> bool:
    """``{of: NAME, times: x}`` or ``{per: NAME, times: x}``: a size that follows NAME."""
    return isinstance(value, Mapping) and set(value) in ({"of", "times"}, {"per", "times"})


# robot scales a size may follow besides the parameters (core/robot_scales.RobotScales)
SCALES = ("scale.top_speed", "scale.top_yaw_rate")


def _reference(where: str, spec: Mapping[str, Any], key: str, plain: Mapping[str, Any]) -> Any:
    """The value of the parameter ``spec[key]`` names, from ``plain`` (else its default), or
    of a robot scale (:data:`SCALES`: the no-load speeds of the robot ``plain`` describes)."""
    name = spec[key]
    if name in SCALES:
        robot = {n: plain.get(n, params.BY_NAME[n].default) for n in ROBOT_CONSTANTS}
        return float(getattr(params.scales_of(robot), str(name).removeprefix("scale.")))
    p = params.BY_NAME.get(str(name))
    if p is None:
        raise ParameterError(f"{where}.{key}", name, "unknown parameter (see docs/parameters.md)"
                             f" or robot scale ({', '.join(SCALES)})")
    ref = plain.get(p.name, p.default)
    if isinstance(ref, bool) or not isinstance(ref, int | float | list):
        raise ParameterError(f"{where}.{key}", name, "names a parameter without a number")
    return ref


def relative(where: str, spec: Mapping[str, Any], plain: Mapping[str, Any]) -> Any:
    """The number (or array) a relative value ``{of|per: NAME, times: x}`` stands for."""
    x = spec["times"]
    if isinstance(x, bool) or not isinstance(x, int | float):
        raise ParameterError(f"{where}.times", x, "a number")
    key = "of" if "of" in spec else "per"
    ref = np.asarray(_reference(where, spec, key, plain), dtype=float)
    if key == "per" and np.any(ref == 0.0):
        raise ParameterError(f"{where}.per", spec[key], "is 0: nothing to divide by")
    out = x * ref if key == "of" else x / ref
    return out.tolist() if np.ndim(out) else float(out)


def draw(name: str, spec: Mapping[str, Any], seed: int, plain: Mapping[str, Any] | None = None
         ) -> Any:
    """The value of a random parameter for ``seed`` (deterministic in (seed, name)); with
    ``of: NAME``, that many times NAME's value in ``plain``."""
    scale = None
    if "of" in spec:
        scale = np.asarray(_reference(f"random.{name}", spec, "of", plain or {}), dtype=float)
        spec = {k: v for k, v in spec.items() if k != "of"}
    (dist, args), = spec.items()
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    if dist == "choice":
        opts = list(args)
        return opts[int(rng.integers(len(opts)))]
    a, b = (np.asarray(x, dtype=float) for x in args)
    if dist == "uniform":
        out = rng.uniform(a, b)
    elif dist == "normal":
        out = rng.normal(a, b)
    else:
        out = np.exp(rng.uniform(np.log(a), np.log(b)))
    if scale is not None:
        out = out * scale
    return out.tolist() if np.ndim(out) else float(out)


def _mapping(doc: Mapping[str, Any], key: str) -> dict[str, Any]:
    val = doc.get(key) or {}
    if not isinstance(val, Mapping):
        raise ParameterError(f"sweep.{key}", val, "must be a mapping")
    return dict(val)


def _named(doc: Mapping[str, Any], key: str, default: list[str]) -> dict[str, dict[str, Any]]:
    val = doc.get(key, default)
    if isinstance(val, list | tuple):
        return {str(n): {} for n in val}
    if isinstance(val, Mapping):
        return {str(n): dict(o or {}) for n, o in val.items()}
    raise ParameterError(f"sweep.{key}", val, "must be a list of names or a mapping")


def parameter_sets(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The grid's cartesian product plus the named sets; {'default': {}} if neither."""
    grid = _mapping(doc, "grid")
    out: dict[str, dict[str, Any]] = {}
    if grid:
        names = list(grid)
        lists = [v if isinstance(v, list) else [v] for v in grid.values()]
        _within(limits.check_runs, "sweep.grid", f"{len(names)} parameters",
                math.prod(len(v) for v in lists))
        for combo in itertools.product(*lists):
            label = ",".join(f"{n}={json.dumps(c)}" for n, c in zip(names, combo, strict=True))
            out[label] = dict(zip(names, combo, strict=True))
    for name, over in _named(doc, "sets", []).items():
        out[name] = over
    return out or {"default": {}}


def seeds_of(doc: Mapping[str, Any]) -> list[int]:
    s = doc.get("seeds", 1)
    if isinstance(s, int) and not isinstance(s, bool):
        if s < 1:
            raise ParameterError("sweep.seeds", s, "needs at least 1 seed")
        _within(limits.check_seeds, "sweep.seeds", s, s)
        return list(range(s))
    if isinstance(s, list) and s and all(isinstance(x, int) for x in s):
        return [int(x) for x in s]
    raise ParameterError("sweep.seeds", s, "a count >= 1 or a list of integers")


def _within(check, name: str, value: Any, count: int) -> None:
    """A :mod:`~arnnedvsc_ros.limits` check as the ParameterError of ``name``."""
    try:
        check(count)
    except limits.LimitError as exc:
        raise ParameterError(name, value, str(exc)) from None


def _resolve_preset(path: Path, name: str, value: Any) -> str:
    """A preset named in a spec, resolved against the spec's folder, the cwd, then config/."""
    rel = Path(str(value))
    for cand in (path.parent / rel, rel, path.parent.parent / "config" / rel):
        if cand.is_file():
            return str(cand.resolve())
    raise ParameterError(name, value, "no such preset")


def controller_part(preset: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters of a preset that only the controller node uses (its law and loop):
    what a controller of a sweep takes from ``preset:``, leaving the plant, the reference
    and the timing to the spec."""
    ctrl = frozenset({params.CTRL})
    return {n: v for n, v in preset.items()
            if n in params.BY_NAME and params.BY_NAME[n].nodes == ctrl}


def load_spec(path: str | Path) -> dict[str, Any]:
    """Read a spec file; ``base`` (and a controller's ``preset``) is resolved against the
    spec's folder (then the cwd, then config/)."""
    path = Path(path)
    doc = read_yaml_mapping(path, "SPEC", "sweep spec", "a mapping")
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise ParameterError("SPEC", unknown, f"unknown keys; a spec takes {', '.join(KEYS)}")
    doc = dict(doc)
    if doc.get("base"):
        doc["base"] = _resolve_preset(path, "sweep.base", doc["base"])
    if isinstance(doc.get("controllers"), Mapping):
        ctls = {}
        for name, over in doc["controllers"].items():
            over = dict(over or {})
            if "preset" in over:
                over["preset"] = _resolve_preset(path, f"sweep.controllers.{name}.preset",
                                                 over["preset"])
            ctls[name] = over
        doc["controllers"] = ctls
    return doc


def expand(doc: Mapping[str, Any]) -> list[RunSpec]:
    """Every run of a spec, validated, in a fixed order (scenario, controller, set, seed)."""
    base = params.read_preset(doc["base"]) if doc.get("base") else {}
    common = _mapping(doc, "set")
    rand = _mapping(doc, "random")
    scenarios = _named(doc, "scenarios", ["nominal"])
    controllers = _named(doc, "controllers", ["arnnedvsc"])
    psets = parameter_sets(doc)
    seeds = seeds_of(doc)
    _within(limits.check_runs, "SPEC", "scenarios x controllers x sets x seeds",
            len(scenarios) * len(controllers) * len(psets) * len(seeds))
    runs: list[RunSpec] = []
    for (sc, sc_over), (ct, ct_over), (ps, ps_over), seed in itertools.product(
            scenarios.items(), controllers.items(), psets.items(), seeds):
        merged: dict[str, Any] = dict(base)
        merged.update(common)
        merged.update(rand)
        merged["seed"] = seed
        if "plant.scenario" not in sc_over:
            merged["plant.scenario"] = sc
        merged.update(sc_over)
        if "preset" in ct_over:
            ct_over = {**controller_part(params.read_preset(ct_over["preset"])),
                       **{n: v for n, v in ct_over.items() if n != "preset"}}
        if "controller.type" not in ct_over:
            merged["controller.type"] = ct
        merged.update(ct_over)
        merged.update(ps_over)
        # what a relative size refers to: the run's values below any draw or relative value
        plain: dict[str, Any] = {}
        for layer in (base, common, {"seed": seed}, sc_over, ct_over, ps_over):
            plain.update({n: v for n, v in layer.items()
                          if not (is_random(v) or is_relative(v))})
        drawn = {n: draw(n, v, seed, plain) for n, v in merged.items() if is_random(v)}
        merged.update(drawn)
        merged.update({n: relative(n, v, plain) for n, v in merged.items() if is_relative(v)})
        try:
            values = params.validate(merged)
        except ParameterError as exc:
            raise ParameterError(exc.name, exc.value, f"{exc.rule} (sweep run scenario={sc}, "
                                 f"controller={ct}, set={ps}, seed={seed})") from None
        runs.append(RunSpec(sc, ct, ps, seed, values, drawn, run_key(values)))
    return runs
