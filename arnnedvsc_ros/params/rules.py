"""The rules between parameters, and :func:`validate`, which checks a whole set.

A single parameter's type and range are checked by its :class:`~.param.Param`; what needs
several (the surface's stability, Theorem 1's gamma, n_s1 > n_s2 > S*, the friction signs,
which scenario fits which plant) is here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from arnnedvsc_ros.core.law.dvsc import gamma_of, s_star
from arnnedvsc_ros.core.law.surface import schur_roots
from arnnedvsc_ros.core.loops.robot_scales import DERIVED
from arnnedvsc_ros.limits import brief
from arnnedvsc_ros.params.gains import derived_of, overridden
from arnnedvsc_ros.params.param import ParameterError
from arnnedvsc_ros.params.schema import BY_NAME, defaults


def validate(values: Mapping[str, Any], changed: Iterable[str] | None = None
             ) -> dict[str, Any]:
    """Check every parameter and every rule between them; return the cleaned full set.

    ``values`` may be partial: missing names take their defaults. Unknown names are an error.
    Raises :class:`ParameterError` naming the parameter, its value and the rule broken; a rule
    between parameters is told on the first of ``changed`` it involves (default: the names
    given), so a live change of ``arnn.ns1`` is refused naming ``arnn.ns1``.
    """
    for name in values:
        if name not in BY_NAME:
            raise ParameterError(name, values[name], "unknown parameter (see docs/parameters.md)")
    v = defaults()
    for name, value in values.items():
        v[name] = BY_NAME[name].check(value)
    try:
        _check_rules(v)
    except ParameterError as exc:
        raise exc.naming(list(values) if changed is None else list(changed)) from None
    return v


# Offline runs preallocate every sample (core/simulation/simulate.py): bound the count, so a typo
# such
# as sample_time 1e-9 is refused in one line instead of a MemoryError.
MAX_STEPS = 4_000_000  # 2.8 h at 400 Hz, about 1 GB of offline trace


def _check_rules(v: Mapping[str, Any]) -> None:
    for i, (t1, t2) in enumerate(zip(v["surface.t1"], v["surface.t2"], strict=True)):
        if t1 == 0.0:
            raise ParameterError("surface.t1", v["surface.t1"], "T1 must be nonsingular (no 0)")
        if abs(t2 / t1) >= 1.0:
            raise ParameterError("surface.t2", v["surface.t2"],
                                 f"|t2/t1| < 1 is required (element {i}: {abs(t2 / t1):.4g})",
                                 {"surface.t1": v["surface.t1"]})
    for i, (h1, h2) in enumerate(zip(v["surface.h1"], v["surface.h2"], strict=True)):
        r = float(np.max(np.abs(schur_roots(h1, h2))))
        if r >= 1.0:
            raise ParameterError("surface.h1", v["surface.h1"],
                                 f"H must be Schur stable: roots of z^2 - h1 z - h2 inside the "
                                 f"unit circle (element {i}: largest |root| {r:.4g})",
                                 {"surface.h2": v["surface.h2"]})
    a, mu = v["dvsc.alpha"], v["dvsc.mu"]
    if not 0.0 < gamma_of(a, mu) < 1.0:
        raise ParameterError("dvsc.mu", mu, f"0 < gamma < 1 needs mu < (1-alpha)^2/(1+alpha)^2 "
                             f"= {(1 - a) ** 2 / (1 + a) ** 2:.6g}", {"dvsc.alpha": a})
    sd = s_star(a, mu, v["arnn.beta_tilde"])
    if not v["arnn.ns1"] > v["arnn.ns2"] > sd:
        raise ParameterError("arnn.ns2", v["arnn.ns2"],
                             f"n_s1 > n_s2 > S* is required (S* = {sd:.6g})",
                             {"arnn.ns1": v["arnn.ns1"], "arnn.beta_tilde": v["arnn.beta_tilde"],
                              "dvsc.alpha": a, "dvsc.mu": mu})
    for name in ("dmr.force_coulomb", "dmr.torque_coulomb"):
        pos, neg = v[name]
        if not pos > 0.0 > neg:
            raise ParameterError(name, v[name], "needs [positive, negative] breakaway values")
    for name, coul in (("dmr.force_stribeck", "dmr.force_coulomb"),
                       ("dmr.torque_stribeck", "dmr.torque_coulomb")):
        for i in range(2):
            drop, fs = v[name][i], v[coul][i]
            if drop * fs < 0.0 or abs(drop) > abs(fs):
                raise ParameterError(name, v[name], f"element {i} must have the sign of {coul} "
                                     "and a magnitude at most its magnitude", {coul: v[coul]})
    narma = v["plant.model"] != "dmr"
    if narma and v["plant.scenario"] not in ("nominal", "uncertainty"):
        raise ParameterError("plant.scenario", v["plant.scenario"], "the NARMA examples take "
                             "nominal|uncertainty (the other scenarios are the DMR's)",
                             {"plant.model": v["plant.model"]})
    if not narma and v["plant.scenario"] == "uncertainty":
        raise ParameterError("plant.scenario", "uncertainty", "is for the NARMA examples; the "
                             "DMR's model uncertainty is 'mismatch'", {"plant.model": "dmr"})
    if v["controller.mode"] == "paper" and v["timing.compute_delay"] == 1:
        raise ParameterError("timing.compute_delay", v["timing.compute_delay"],
                             "paper mode computes U(k+1-d) for an immediate plant step: needs 0",
                             {"controller.mode": "paper"})
    if v["robot.input_hold"] and v["plant.model"] != "dmr":
        raise ParameterError("robot.input_hold", v["robot.input_hold"], "is for the DMR's "
                             "nominal model (plant.model dmr); the NARMA examples take 0",
                             {"plant.model": v["plant.model"]})
    if v["robot.learning_law"] == "innovation" and v["robot.feedback"] != "model":
        raise ParameterError("robot.learning_law", "innovation", "learns the model error of "
                             "the internal model: needs robot.feedback model",
                             {"robot.feedback": v["robot.feedback"]})
    if v["controller.mode"] == "paper" and v["plant.model"] == "dmr":
        raise ParameterError("controller.mode", "paper", "paper mode needs a NARMA plant "
                             "(plant.model example1|example2); a physical plant runs causal",
                             {"plant.model": "dmr"})
    wheels = set(v["left_wheel_names"]) | set(v["right_wheel_names"])
    if set(v["left_wheel_names"]) & set(v["right_wheel_names"]):
        raise ParameterError("right_wheel_names", v["right_wheel_names"], "a joint cannot be "
                             "on both sides", {"left_wheel_names": v["left_wheel_names"]})
    stray = [j for j in v["hardware.command_joints"] if j not in wheels]
    if stray:
        raise ParameterError("hardware.command_joints", v["hardware.command_joints"],
                             f"{', '.join(stray)} is not one of left_wheel_names or "
                             "right_wheel_names", {"left_wheel_names": v["left_wheel_names"],
                                                   "right_wheel_names": v["right_wheel_names"]})
    if v["robot.gains"] == "derived":
        _check_derived(v)
    steps = v["sim.duration"] / v["sample_time"]
    if v["sim.duration"] > 0 and steps > MAX_STEPS:
        raise ParameterError("sim.duration", v["sim.duration"],
                             f"sim.duration / sample_time = {steps:.4g} samples; at most "
                             f"{MAX_STEPS:g} per run", {"sample_time": v["sample_time"]})


def _check_derived(v: Mapping[str, Any]) -> None:
    """robot.gains derived: the DMR's constants, and each derived setting within its range
    (blamed on its relative parameter)."""
    if v["plant.model"] != "dmr":
        raise ParameterError("robot.gains", "derived", "derives the gains from the DMR's "
                             "constants: needs plant.model dmr", {"plant.model": v["plant.model"]})
    keep = set(overridden(v))
    for name, value in derived_of(v).items():
        if name in keep:
            continue
        try:
            BY_NAME[name].check(value)
        except ParameterError as exc:
            rel = DERIVED[name]
            raise ParameterError(rel, v[rel], f"gives {name} = {brief(value)} on this robot's "
                                 f"constants, which {exc.rule}", {"robot.gains": "derived"}
                                 ) from None
