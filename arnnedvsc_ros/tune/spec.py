"""Tune specs: a sweep-like YAML file plus a search space and an objective.

A spec (see ``config/tune_robot.yaml``)::

    base: dmr_circle.yaml          # the preset the tuned values go into (relative to the spec)
    set: {sim.duration: 6.0}       # overrides for every run (also written into best.yaml)
    scenarios: {nominal: {}, mismatch: {}}   # as in a sweep spec
    seeds: 2                       # as in a sweep spec
    random: {reference.radius: {uniform: [2.5, 3.25]}}
    space: {dvsc.c1: {low: 0.5, high: 1.9}, arnn.eta[*]: {low: 0.01, high: 0.5, log: true}}
    objective: {weights: {rms_v_true: 1.0}, constraints: {saturation_fraction: {max: 0.01}}}
    prune: {keep_percentile: 75, startup_trials: 10, warmup_scenarios: 1}   # or false
    seed: 0                        # the sampler's seed

The runs of a trial are exactly a sweep's runs (``sweep.spec.expand``) with the sampled values
as the one parameter set, so scenarios, seeds and the per-seed draws mean what they mean in
a sweep, and every run is validated as a sweep run is.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.params import ParameterError, read_yaml_mapping
from arnnedvsc_ros.sweep.spec import expand, is_random, is_relative, relative, seeds_of, twin_task
from arnnedvsc_ros.tune.objective import Objective, parse_objective
from arnnedvsc_ros.tune.space import Dim, base_point, parse_space

SWEEP_KEYS = ("base", "set", "scenarios", "seeds", "random")
KEYS = (*SWEEP_KEYS, "space", "objective", "prune", "seed")
PRUNE_DEFAULTS = {"keep_percentile": 75.0, "startup_trials": 10, "warmup_scenarios": 1}


@dataclass
class TuneSpec:
    """A parsed, validated spec."""

    path: Path
    digest: str                  # sha256 of the spec's text: a study belongs to one spec
    sweep: dict[str, Any]        # the sweep part (base resolved, one controller)
    space: list[Dim]
    objective: Objective
    prune: dict[str, float] | None
    seed: int
    base_values: dict[str, Any]  # base preset + set, validated
    base_preset: dict[str, Any]  # the base preset as read
    preset_names: list[str]      # what best.yaml holds: the base's, set's and tuned names

    def groups(self, overrides: Mapping[str, Any]) -> list[tuple[str, list[dict[str, Any]]]]:
        """A trial's runs as (scenario, tasks) in the spec's order. Raises ParameterError
        (naming the rule) when the sampled set breaks ``params.validate`` in any run."""
        # the base preset, read once, goes in as the lowest-precedence `set` (as in expand)
        doc = {k: v for k, v in self.sweep.items() if k != "base"}
        doc["set"] = {**self.base_preset, **(self.sweep.get("set") or {})}
        doc["sets"] = {"trial": dict(overrides)}
        out: dict[str, list[dict[str, Any]]] = {}
        for run in expand(doc):
            out.setdefault(run.scenario, []).append(run.task())
        return list(out.items())

    def preset(self, overrides: Mapping[str, Any]) -> dict[str, Any]:
        """The values best.yaml writes: base + set + the tuned values, validated."""
        values = params.validate({**self.base_values, **overrides})
        return {n: values[n] for n in params.BY_NAME if n in self.preset_names}

    def ablated_tasks(self, tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """The tasks with ``objective.ablation.set`` applied (validated), as their twins."""
        ab = self.objective.ablation
        out = []
        for t in tasks:
            try:
                values = params.validate({**t["values"], **ab.set})
            except ParameterError as exc:
                raise ParameterError(f"objective.ablation.set.{exc.name}", exc.value,
                                     exc.rule) from None
            out.append(twin_task(t, values, f"{t.get('controller')}+ablation"))
        return out

    @property
    def n_runs(self) -> int:
        return sum(len(t) for _, t in self.groups({}))


def _resolve_base(base: Any, spec_path: Path) -> str:
    for cand in (spec_path.parent / str(base), Path(str(base)),
                 Path(__file__).resolve().parents[2] / "config" / str(base)):
        if cand.is_file():
            return str(cand.resolve())
    raise ParameterError("base", base, "no such preset (looked beside the spec, in the working "
                         "directory and in the package's config/)")


def _prune(doc: Any) -> dict[str, float] | None:
    if doc is False:
        return None
    if doc is None or doc is True:
        return dict(PRUNE_DEFAULTS)
    if not isinstance(doc, Mapping) or set(doc) - set(PRUNE_DEFAULTS):
        raise ParameterError("prune", doc, f"false, or a mapping with {', '.join(PRUNE_DEFAULTS)}")
    out = dict(PRUNE_DEFAULTS)
    for k, v in doc.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or v < 0 or \
                (k == "keep_percentile" and not 0 < v <= 100):
            raise ParameterError(f"prune.{k}", v, "a number >= 0 (keep_percentile in (0, 100])")
        out[k] = v
    return out


def load_tune_spec(path: str | Path, seed: int | None = None) -> TuneSpec:
    """Read and check a spec completely: a bad one is refused here, before any trial.
    ``seed`` (``--seed``) replaces the spec's ``seed``."""
    path = Path(path)
    doc = read_yaml_mapping(path, "SPEC", "tune spec", "a mapping")
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise ParameterError("SPEC", unknown, f"unknown keys; a tune spec takes {', '.join(KEYS)}")
    if not doc.get("base"):
        raise ParameterError("base", doc.get("base"), "a tune needs a base preset")
    sweep = {k: doc[k] for k in SWEEP_KEYS if k in doc}
    sweep["base"] = _resolve_base(doc["base"], path)
    seeds_of(sweep)  # a bad seeds entry is refused here
    common = sweep.get("set") or {}
    if not isinstance(common, Mapping):
        raise ParameterError("set", common, "must be a mapping of parameter: value")
    base_preset = params.read_preset(sweep["base"])
    fixed = {n: relative(f"set.{n}", v, base_preset) if is_relative(v) else v
             for n, v in common.items() if not is_random(v)}
    base_values = params.validate({**base_preset, **fixed})
    sweep["controllers"] = {base_values["controller.type"]: {}}
    space = parse_space(doc.get("space"))
    _refuse_clashes(space, sweep)
    seed = doc.get("seed", 0) if seed is None else seed
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError("seed", seed, "the sampler's seed: an integer >= 0")
    base_point(space, base_values)  # trial 0 is the base preset exactly, or no tune
    names = set(base_preset) | set(common) | {d.name for d in space}
    spec = TuneSpec(path, hashlib.sha256(path.read_bytes()).hexdigest(), sweep, space,
                    parse_objective(_follow_robot(doc.get("objective"), base_values)),
                    _prune(doc.get("prune")), seed,
                    base_values, base_preset, sorted(names))
    groups = spec.groups({})  # every run of the base set must be valid: scenarios, draws, seeds
    ab = spec.objective.ablation
    if ab is not None:
        names = [g for g, _ in groups]
        missing = [x for x in ab.scenarios if x not in names]
        if missing:
            raise ParameterError("objective.ablation.scenarios", missing,
                                 f"not scenarios of this spec ({', '.join(names)})")
        for name in ab.set:
            if name not in params.BY_NAME:
                raise ParameterError(f"objective.ablation.set.{name}", ab.set[name],
                                     "unknown parameter")
        spec.ablated_tasks(groups[0][1])
    return spec


def _follow_robot(doc: Any, values: Mapping[str, Any]) -> Any:
    """The objective with each relative weight or bound (``{of|per: NAME, times: x}``, see
    sweep/spec.py) as the number it stands for on the base robot."""
    if not isinstance(doc, Mapping):
        return doc
    out = dict(doc)
    weights = doc.get("weights")
    if isinstance(weights, Mapping):
        out["weights"] = {m: relative(f"objective.weights.{m}", w, values)
                          if is_relative(w) else w for m, w in weights.items()}
    cons = doc.get("constraints")
    if isinstance(cons, Mapping):
        out["constraints"] = {
            m: {k: relative(f"objective.constraints.{m}.{k}", b, values) if is_relative(b)
                else b for k, b in c.items()} if isinstance(c, Mapping) else c
            for m, c in cons.items()}
    return out


def _refuse_clashes(space: list[Dim], sweep: Mapping[str, Any]) -> None:
    """A searched parameter must not also be set per scenario or drawn per seed: the trial's
    value would silently win over (or lose to) the scenario's."""
    scen = sweep.get("scenarios") or {}
    owners: dict[str, str] = {}
    if isinstance(scen, Mapping):
        for sc, over in scen.items():
            for n in over or {}:
                owners.setdefault(n, f"scenario {sc}")
    for n in sweep.get("random") or {}:
        owners.setdefault(n, "random")
    for d in space:
        if d.name in owners:
            raise ParameterError(f"space.{d.key}", d.name, f"is also set by {owners[d.name]}; "
                                 "a searched parameter must not be")


__all__ = ["KEYS", "TuneSpec", "load_tune_spec"]
