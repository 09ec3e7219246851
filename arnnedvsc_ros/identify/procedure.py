"""The identification, start to end: fit, judge, fix what the data cannot see, fit again.

``--fix`` takes ``dmr.*`` names (a known constant: it is set and every quantity built from
it is kept) or a quantity's own name (``torque_gain[0]=0.85``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from arnnedvsc_ros import params
from arnnedvsc_ros.core.plants.dmr_params import DMRParams
from arnnedvsc_ros.identify.blas import one_thread
from arnnedvsc_ros.identify.data import Experiment, IdentifyError
from arnnedvsc_ros.identify.fit import FitResult, fit
from arnnedvsc_ros.identify.identifiability import RULE_WIDTH, Verdict, judge
from arnnedvsc_ros.identify.quantities import Quantity, all_quantities, fields_of, with_values

# a dmr.* field -> the quantities built from it (fixing the field keeps them); a fixed
# breakaway keeps that friction law as given (sliding level and drop)
FIELD_QUANTITIES = {"back_emf": ("back_emf_gear",), "torque_constant": ("torque_gain",),
                    "inductance": ("electrical_time",), "inertia": ("inertia",),
                    "force_coulomb": ("force_sliding", "force_stribeck"),
                    "torque_coulomb": ("torque_sliding", "torque_stribeck"),
                    "torque_viscous": ("torque_viscous_excess",)}


@dataclass
class Identification:
    result: FitResult
    base: DMRParams
    verdict: Verdict
    kept: list[tuple[str, str]] = field(default_factory=list)  # (quantity, why)
    fixed: dict[str, Any] = field(default_factory=dict)


def _base_name(q: Quantity) -> str:
    return q.name.split("[")[0]


def split_fixes(fixes: dict[str, Any], start: dict[str, Any]) -> tuple[DMRParams, set[str],
                                                                       dict[str, float]]:
    """(the base constants with the dmr.* fixes applied, the quantity names they keep, the
    quantities fixed by name)."""
    names = {q.name for q in all_quantities()}
    dmr = {k: v for k, v in fixes.items() if k.startswith("dmr.")}
    by_name: dict[str, float] = {}
    for k, v in fixes.items():
        if k.startswith("dmr."):
            continue
        if k not in names:
            raise params.ParameterError(k, v, "--fix takes a dmr.* parameter or one of: "
                                        + ", ".join(sorted(names)))
        if not isinstance(v, int | float) or isinstance(v, bool):
            raise params.ParameterError(k, v, "--fix of a quantity takes one number")
        by_name[k] = float(v)
    values = params.validate({**{k: v for k, v in start.items() if k.startswith("dmr.")},
                              **dmr})
    base = DMRParams.from_values(values)
    kept: set[str] = set()
    for k in dmr:
        fname = k[len("dmr."):]
        qbase = FIELD_QUANTITIES.get(fname, (fname,))
        kept |= {q.name for q in all_quantities() if _base_name(q) in qbase}
    return base, kept, by_name


def identify(experiments: list[Experiment], start: dict[str, Any], fixes: dict[str, Any],
             segment_time: float = 1.0, substeps: int = 5, max_nfev: int = 60
             ) -> Identification:
    """Identify the constants from ``experiments``, starting from the ``dmr.*`` of ``start``."""
    with one_thread():
        return _identify(experiments, start, fixes, segment_time, substeps, max_nfev)


def _identify(experiments: list[Experiment], start: dict[str, Any], fixes: dict[str, Any],
              segment_time: float, substeps: int, max_nfev: int) -> Identification:
    base, kept_names, by_name = split_fixes(fixes, start)
    quantities = [q for q in all_quantities() if q.name not in kept_names
                  and q.name not in by_name]
    if by_name:
        fixed_q = [q for q in all_quantities() if q.name in by_name]
        base = with_values(base, fixed_q, [by_name[q.name] for q in fixed_q])
    if not quantities:
        raise IdentifyError("--fix: every quantity is fixed; nothing to identify")
    kept: list[tuple[str, str]] = []
    result = fit(experiments, base, quantities, segment_time, substeps, max_nfev)
    verdict = judge(result)
    # the rule first (a quantity the data do not see widens the intervals of those it
    # trades with), then the verdict on what is left
    for _ in range(3):
        if not verdict.unseen_soft:
            break
        soft = {n for n, _ in verdict.unseen_soft}
        # a core quantity seen only weakly (a small Coulomb friction) keeps the value the fit
        # found, not the guess: put back to a start 75 % off, it moved the friction it trades
        # with by 20 % (the 60 kg robot's backward turn, seed 6)
        weak = [(i, q) for i, q in enumerate(result.quantities) if q.core and q.name in soft]
        base = with_values(base, [q for _, q in weak], [result.estimate[i] for i, _ in weak])
        weak_names = {q.name for _, q in weak}
        kept += [(n, f"not seen by the data (95 % interval +-{_pct(w)} > "
                     f"+-{RULE_WIDTH:.0%}): kept at "
                     + ("the fitted value, not claimed" if n in weak_names
                        else "the starting value"))
                 for n, w in verdict.unseen_soft]
        quantities = [q for q in quantities if q.name not in soft]
        result = fit(experiments, base, quantities, segment_time, substeps, max_nfev,
                     warm=result)
        verdict = judge(result)
    if verdict.unseen_core:
        name, width, shows = verdict.unseen_core[0]
        others = [n for n, _, _ in verdict.unseen_core[1:]]
        more = f" (nor {', '.join(others)})" if others else ""
        raise IdentifyError(
            f"too little excitation: the data cannot see {name} (95 % interval "
            f"+-{_pct(width)} of its value){more}; it needs {shows}: run the whole "
            "excitation (config/excitation.yaml) or --fix it")
    fixed = {k: v for k, v in fixes.items()}
    return Identification(result, base, verdict, kept, fixed)


def _pct(x: float) -> str:
    return "inf" if not np.isfinite(x) else f"{100 * x:.0f} %"


def starting_fields(ident: Identification) -> dict[str, Any]:
    return fields_of(ident.base)
