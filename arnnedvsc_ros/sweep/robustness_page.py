"""The robustness page: its tables, from the study's medians, filled into the page's template.

The prose is the template's (``docs/templates/robustness.md.in``) and the descriptions of the
scenarios, controllers and robots are ``docs/templates/robustness.yaml``'s; this module only
turns medians into table rows and verdicts, so no measured number sits in code. The targets'
thresholds are issue 8's (the paper robot's study) and issue 17's (the gallery's).
"""

from __future__ import annotations

import math
import string
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from arnnedvsc_ros.sweep.robustness import KNOWN, NO_LEARNING

Summary = Mapping[str, Mapping[str, Mapping[str, Any]]]  # scenario -> controller -> medians
ROBOT = "robot"
OTHERS = ("paper", "dvsc", "pi")  # the paper study's controllers the robot preset is compared with
SLOW = ("robot_slow_feedback", "robot_slow_feedback_no_learning")  # the feedback ablation
MODEL_ERROR_KINDS = ("mismatch", "floor_change", "payload")  # plant.scenario of a model error


def fmt(x: Any, nd: int = 3) -> str:
    """A number in ``nd`` significant digits ('–' for NaN or a non-number)."""
    if not isinstance(x, float | int) or not math.isfinite(x):
        return "–"
    if x != 0 and (abs(x) < 10 ** -nd or abs(x) >= 1e4):
        return f"{x:.1e}"
    return f"{x:.{nd}g}"


def ratio(a: float, b: float) -> float:
    return a / b if b and math.isfinite(a) and math.isfinite(b) else math.nan


def model_error_scenarios(runs: Sequence[Any]) -> list[str]:
    """The scenarios of ``runs`` (RunSpecs) whose true robot differs from the model."""
    return list(dict.fromkeys(r.scenario for r in runs
                              if r.values["plant.scenario"] in MODEL_ERROR_KINDS))


def table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def bullets(names: Sequence[str], text: Mapping[str, str], extra: Mapping[str, str] | None = None
            ) -> str:
    return "\n".join(f"  * `{n}`: {text.get(n, '')}{(extra or {}).get(n, '')}" for n in names)


# --- the paper robot's study (issue 8) -------------------------------------------------------

def paper_targets(summ: Summary, unc: Mapping[str, Mapping[str, list[float]]],
                  model_error: Sequence[str]) -> list[tuple[str, str, bool]]:
    """Issue 8's targets: (what, measured, met)."""
    rows: list[tuple[str, str, bool]] = []
    scen = [s for s in summ if ROBOT in summ[s]]

    def worst(metric: str, where: Sequence[str]) -> tuple[float, str]:
        vals = [(summ[s][ROBOT][metric], s) for s in where]
        return max(vals, key=lambda x: x[0] if math.isfinite(x[0]) else math.inf)

    v, s = worst("chattering", scen)
    rows.append(("chattering <= 0.05 V/step in every scenario", f"worst {fmt(v)} ({s})",
                 v <= 0.05))
    v, s = worst("du_max", scen)
    rows.append(("no step above 2 V after 0.1 s, every scenario (median du_max)",
                 f"worst {fmt(v)} V ({s})", v <= 2.0))
    v, s = worst("saturation_fraction", scen)
    rows.append(("<= 1 % of steps saturated, every scenario",
                 f"worst {fmt(100 * v, 2)} % ({s})", v <= 0.01))
    if "nominal" in summ:
        v = summ["nominal"][ROBOT]["pos_rms_after_ramp"]
        rows.append(("path error after the ramp <= 0.02 m RMS, nominal", f"{fmt(v)} m",
                     v <= 0.02))
    v, s = worst("pos_rms_after_ramp", [x for x in scen if x != "slip"])
    rows.append(("path error after the ramp <= 0.05 m RMS, every scenario but slip",
                 f"worst {fmt(v)} m ({s})", v <= 0.05))
    bad = []
    for sc in scen:
        best = min(summ[sc][c]["err_after"] for c in OTHERS if c in summ[sc])
        r = ratio(summ[sc][ROBOT]["err_after"], best)
        if not r <= 1.2:
            bad.append(f"{sc} {fmt(r, 2)}x")
    rows.append(("[v, w] error after the ramp within 1.2x of the best other, every scenario",
                 "missed in " + ", ".join(bad) if bad else "all within", not bad))
    bad = [sc for sc in model_error if sc in summ and any(
        summ[sc][c]["err"] < summ[sc][ROBOT]["err"] for c in OTHERS if c in summ[sc])]
    rows.append(("whole-run error the lowest of the four, every model-error scenario",
                 "not lowest in " + ", ".join(bad) if bad else "lowest in all", not bad))
    ratios = [(sc, ratio(summ[sc][NO_LEARNING]["err"], summ[sc][ROBOT]["err"]))
              for sc in model_error if sc in summ and NO_LEARNING in summ[sc]]
    ok = [r >= 2.0 for _, r in ratios]

    def known(sc: str) -> str:  # what exact knowledge of the true constants gives
        if KNOWN not in summ[sc]:
            return ""
        r = ratio(summ[sc][NO_LEARNING]["err"], summ[sc][KNOWN]["err"])
        return f" (known model {fmt(r, 2)}x)"

    rows.append(("learning off raises the whole-run error >= 2x, every model-error scenario",
                 ", ".join(f"{sc} {fmt(r, 2)}x{known(sc)}" for sc, r in ratios),
                 bool(ok) and all(ok)))
    corr = {sc: m["corr"][1] for sc, m in unc.items()}
    rows.append(("estimate follows Delta2: correlation >= 0.8 after the ramp (w, median)",
                 ", ".join(f"{sc} {fmt(c, 2)}" for sc, c in corr.items()),
                 bool(corr) and all(c >= 0.8 for c in corr.values())))
    if "timing" in summ and "nominal" in summ:
        r = ratio(summ["timing"][ROBOT]["err_after"], summ["nominal"][ROBOT]["err_after"])
        rp = ratio(summ["timing"][ROBOT]["pos_rms_after_ramp"],
                   summ["nominal"][ROBOT]["pos_rms_after_ramp"])
        rows.append(("timing faults track within 1.5x of nominal",
                     f"[v, w] error {fmt(r, 2)}x, path {fmt(rp, 2)}x", r <= 1.5 and rp <= 1.5))
    return rows


def targets_table(rows: Sequence[tuple[str, str, bool]]) -> str:
    return table(("target", "measured", "met"),
                 [(w, v, "yes" if ok else "**no**") for w, v, ok in rows])


def uncertainty_table(unc: Mapping[str, Mapping[str, list[float]]]) -> str:
    return table(("scenario", "corr v", "corr w", "corr w, whole run", "carried v", "carried w",
                  "moves v", "moves w"),
                 [(sc, fmt(m["corr"][0], 2), fmt(m["corr"][1], 2), fmt(m["corr_run"][1], 2),
                   fmt(m["carried"][0], 2), fmt(m["carried"][1], 2), fmt(m["moves"][0], 2),
                   fmt(m["moves"][1], 2)) for sc, m in unc.items()])


def learning_table(summ: Summary, model_error: Sequence[str]) -> str:
    """What turning learning off costs in the paper study, and what the error is made of."""
    rows = []
    for sc in (s for s in model_error if s in summ and NO_LEARNING in summ[s]):
        d = summ[sc]
        off = d[NO_LEARNING]
        known = fmt(ratio(off["err"], d[KNOWN]["err"]), 2) if KNOWN in d else "-"
        slow = slow_cost = "-"
        if all(c in d for c in SLOW):
            slow = fmt(ratio(d[SLOW[1]]["err"], d[SLOW[0]]["err"]), 2)
            slow_cost = fmt(ratio(d[SLOW[0]]["err"], d[ROBOT]["err"]), 2)
        rows.append((sc, fmt(ratio(off["err"], d[ROBOT]["err"]), 2),
                     fmt(ratio(off["err_after"], d[ROBOT]["err_after"]), 2), known,
                     f"{fmt(100 * off['ramp_share'], 3)} %", slow, slow_cost))
    return table(("scenario", "off/on, whole run", "off/on, after the ramp", "known model",
                  "in ramp", "slow feedback: off/on", "slow feedback: its error / robot's"),
                 rows)


def scenario_tables(summ: Summary, text: Mapping[str, str]) -> str:
    out = []
    for s, by in summ.items():
        rows = [(c, fmt(d["err"]), fmt(d["err_after"]), fmt(d["rms_v_true_steady"]),
                 fmt(d["rms_omega_true_steady"]), fmt(d["pos_rms_after_ramp"]),
                 fmt(d["chattering"]), f"{fmt(d['du_max'])} ({fmt(d['du_max_worst'])})",
                 fmt(d["saturation_fraction"], 2), f"{d['fails']}/{d['n']}")
                for c, d in by.items()]
        out += [f"#### {s}", "", text.get(s, ""), "",
                table(("controller", "err", "after", "e_v after", "e_w after", "path", "chat",
                       "du_max (worst)", "sat", "fails"), rows), ""]
    return "\n".join(out)


def fill(template: Path, fields: Mapping[str, str]) -> str:
    """The template with its ``$name`` fields filled (a field it names but ``fields`` lacks is
    an error: the page never shows a raw placeholder)."""
    return string.Template(template.read_text()).substitute(fields)
