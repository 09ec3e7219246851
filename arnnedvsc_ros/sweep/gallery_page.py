"""The robustness page's gallery part: issue 17's targets per robot, learning's worth with the
encoders, and one table per robot (robot x scenario x controller).

Every size is relative to the robot: the path to the circle's radius, the voltage steps to
the supply, a failure's error to the reference's speeds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from arnnedvsc_ros.sweep.robustness import KNOWN, NO_LEARNING
from arnnedvsc_ros.sweep.robustness_page import ROBOT, fmt, ratio, table
from arnnedvsc_ros.sweep.summary import METRICS, failed

PI = "pi"
COMPARED = (ROBOT, PI, NO_LEARNING)
FAIL_SHARE = 0.1  # a run fails when its error after the ramp exceeds this share of v_ref, w_ref
RELATIVE = ("path_rel", "chat_rel", "du_rel", "floor_rel")
GALLERY_METRICS = (*METRICS, *RELATIVE)
# issue 17's targets, as shares
CHAT, DU, SAT, PATH_NOMINAL, PATH_ERROR, LEARN = 0.002, 0.08, 0.01, 0.005, 0.01, 1.5

Summary = Mapping[str, Mapping[str, Mapping[str, Any]]]


def add_relative(row: dict[str, Any], values: Mapping[str, Any], floor: float = 0.0) -> None:
    """The row's sizes relative to its robot and circle, and its failure against them
    (``floor``: the run's odometry floor of the path, sweep.robustness.odometry_floor)."""
    radius, supply = values["reference.radius"], values["plant.supply_voltage"]
    w_ref = values["reference.omega"]

    def share(name: str, of: float) -> float:
        x = row.get(name)
        return x / of if isinstance(x, float) else math.nan

    row["path_rel"] = share("pos_rms_after_ramp", radius)
    row["chat_rel"] = share("chattering", supply)
    row["du_rel"] = share("du_max", supply)
    row["floor_rel"] = floor / radius
    row["fail"] = failed(row, FAIL_SHARE * radius * w_ref, FAIL_SHARE * w_ref)


def _x(x: float) -> str:
    """A ratio to two decimals (1.00x, not 1x: these ratios sit near 1)."""
    return f"{x:.2f}x" if math.isfinite(x) else "–"


def _pct(x: float, nd: int = 2) -> str:
    return f"{fmt(100 * x, nd)} %"


def _worst(summ: Summary, metric: str, where: Sequence[str], ctrl: str = ROBOT
           ) -> tuple[float, str]:
    vals = [(summ[s][ctrl][metric], s) for s in where if ctrl in summ[s]]
    return max(vals, key=lambda x: x[0] if math.isfinite(x[0]) else math.inf)


def targets(summ: Summary, rows: Sequence[Mapping[str, Any]], model_error: Sequence[str]
            ) -> list[tuple[str, str, bool]]:
    """Issue 17's targets for one robot: (what, measured, met)."""
    scen = list(summ)
    out: list[tuple[str, str, bool]] = []
    div = sum(r.get("status") != "ok" for r in rows)
    out.append(("divergence: none, any run", f"{div} of {len(rows)}", div == 0))
    v, s = _worst(summ, "chat_rel", scen)
    out.append(("chattering <= 0.2 % of the supply per step", f"{_pct(v)} ({s})", v <= CHAT))
    v, s = _worst(summ, "du_rel", scen)
    out.append(("median du_max <= 8 % of the supply", f"{_pct(v)} ({s})", v <= DU))
    v, s = _worst(summ, "saturation_fraction", scen)
    out.append(("saturation <= 1 % of steps", f"{_pct(v)} ({s})", v <= SAT))
    if "nominal" in summ:
        v = summ["nominal"][ROBOT]["path_rel"]
        out.append(("path after the ramp, nominal, <= 0.5 % of the radius", _pct(v),
                    v <= PATH_NOMINAL))
    me = [s for s in model_error if s in summ]
    if me:
        v, s = _worst(summ, "path_rel", me)
        floor = summ[s][ROBOT]["floor_rel"]
        seen = [x for x in me if not summ[x][ROBOT]["floor_rel"] > 0.0]
        note = f"; the odometry floor there {_pct(floor)}" if floor > 0.0 else ""
        out.append(("path after the ramp, each model error, <= 1 % of the radius",
                    f"worst {_pct(v)} ({s}{note})", v <= PATH_ERROR))
        if seen != me and seen:
            v, s = _worst(summ, "path_rel", seen)
            out.append(("the same, where the wheel odometry is right (no wheel radius or "
                        "separation error)", f"worst {_pct(v)} ({s})", v <= PATH_ERROR))
    bad = [f"{s} {_x(ratio(summ[s][ROBOT]['err_after'], summ[s][PI]['err_after']))}"
           for s in scen if PI in summ[s]
           and not summ[s][ROBOT]["err_after"] <= summ[s][PI]["err_after"]]
    out.append(("[v, w] error after the ramp <= the PI's, every scenario",
                "above in " + ", ".join(bad) if bad else "at or below in all", not bad))
    ratios = [(s, ratio(summ[s][NO_LEARNING]["err"], summ[s][ROBOT]["err"])) for s in me
              if NO_LEARNING in summ[s]]
    if ratios:
        n_ok = sum(r >= LEARN for _, r in ratios)
        lo = min(ratios, key=lambda x: x[1] if math.isfinite(x[1]) else -math.inf)
        hi = max(ratios, key=lambda x: x[1] if math.isfinite(x[1]) else -math.inf)
        out.append(("learning off >= 1.5x the whole-run error of learning on, each model "
                    "error", f"{n_ok} of {len(ratios)}; {_x(lo[1])} ({lo[0]}) to "
                    f"{_x(hi[1])} ({hi[0]})", n_ok == len(ratios)))
    return out


def summary_table(per_robot: Mapping[str, Sequence[tuple[str, str, bool]]]) -> str:
    """Target x robot: 'yes' where met, else the measured figure."""
    robots = list(per_robot)
    whats = list(dict.fromkeys(w for rs in per_robot.values() for w, _, _ in rs))
    cells = {(r, w): ("yes" if ok else f"**no**: {v}") for r in robots
             for w, v, ok in per_robot[r]}
    return table(("target", *robots), [(w, *(cells.get((r, w), "–") for r in robots))
                                       for w in whats])


def floor_notes(summs: Mapping[str, Summary], model_error: Mapping[str, Sequence[str]]) -> str:
    """Where the robot preset misses a path target: each controller's path there, and the
    odometry floor (the path of a perfect tracker of the wheel odometry)."""
    lines = []
    for robot, summ in summs.items():
        for s in model_error[robot]:
            d = summ.get(s, {})
            if ROBOT in d and not d[ROBOT]["path_rel"] <= PATH_ERROR:
                lines.append(f"* `{robot}`, `{s}`: path " + ", ".join(
                    f"{c} {_pct(d[c]['path_rel'])}" for c in COMPARED if c in d)
                    + f"; odometry floor {_pct(d[ROBOT]['floor_rel'])}.")
    if not lines:
        return ""
    return ("Where the path target is missed, the path each controller makes (all three "
            "steer on the same wheel odometry) and the odometry floor: the path of a robot "
            "that follows the reference exactly in its odometry while its true wheels are "
            "the scenario's (`sweep/robustness.py` odometry_floor), the least any controller "
            "on encoders alone can make:\n\n" + "\n".join(lines))


def learning_table(summs: Mapping[str, Summary], model_error: Mapping[str, Sequence[str]]
                   ) -> str:
    """scenario x robot: off/on of the whole-run error, off/known (its known-model twin's),
    and off over the robot preset's own error on the nominal robot (what the scenario adds)."""
    robots = list(summs)
    scen = list(dict.fromkeys(s for r in robots for s in model_error[r]))
    rows = []
    for s in scen:
        cells = []
        for r in robots:
            d = summs[r].get(s, {})
            if ROBOT not in d or NO_LEARNING not in d:
                cells.append("–")
                continue
            off = d[NO_LEARNING]["err"]
            cell = f"{ratio(off, d[ROBOT]['err']):.2f}"
            if KNOWN in d:
                cell += f" / {fmt(ratio(off, d[KNOWN]['err']), 2)}"
            else:
                cell += " / –"
            nominal = summs[r].get("nominal", {}).get(ROBOT)
            cell += f" / {fmt(ratio(off, nominal['err']), 2)}" if nominal else " / –"
            cells.append(cell)
        rows.append((s, *cells))
    return table(("scenario", *(f"{r}: off/on / known / nominal" for r in robots)), rows)


def robot_table(summ: Summary) -> str:
    """One robot's medians: scenario x the three controllers."""
    rows = []
    for s, by in summ.items():
        ds = [by.get(c) for c in COMPARED]

        def each(metric: str, as_pct: bool = False, ds=ds) -> str:
            return " / ".join("–" if d is None else (_pct(d[metric]) if as_pct
                                                      else fmt(d[metric])) for d in ds)

        r = by[ROBOT]
        rows.append((s, each("path_rel", True), each("err_after"), each("err"),
                     _pct(r["chat_rel"]), _pct(r["du_rel"]), _pct(r["saturation_fraction"]),
                     " / ".join("–" if d is None else f"{d['fails']}/{d['n']}" for d in ds)))
    return table(("scenario", "path (robot / pi / off)", "after [m/s]", "err [m/s]",
                  "chat (robot)", "du_max (robot)", "sat (robot)", "fails"), rows)


def robot_line(values: Mapping[str, Any], kind: str, steady_u: float) -> str:
    """A gallery robot's constants that set its difficulty, from its preset's values."""
    la, ra = values["dmr.inductance"][0], values["dmr.resistance"][0]
    return (f"{kind}: {fmt(values['dmr.mass'])} kg, {fmt(values['plant.supply_voltage'])} V, "
            f"L/R = {fmt(1e3 * la / ra)} ms, N = {fmt(values['dmr.gear_ratio'][0])}; circle "
            f"of radius {fmt(values['reference.radius'])} m at "
            f"{fmt(values['reference.omega'])} rad/s; steady |u| <= {fmt(steady_u)} V")
