"""Values derived from a parameter set that several readers need alike.

The effective compute delay, the plausible speeds (the controller's input filter and the
analysis), the levels drawn with ||S|| (the offline plots and a bag's analysis) and the
effective nominal form.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from arnnedvsc_ros.core.law.dvsc import s_star


def compute_delay_of(values: Mapping[str, Any], ros: bool = False) -> int:
    """The effective ``timing.compute_delay``, decided here only: an explicit 0 or 1 as given;
    -1 (auto) is 1 for the ROS nodes in real time (a motor driver applies the answer to Y(k)
    at the next tick; the law predicts one step more, which keeps that loop stable), else 0
    (offline, lock-step, paper mode: the paper's timing)."""
    delay = int(values["timing.compute_delay"])
    if delay >= 0:
        return delay
    realtime = ros and values["timing.mode"] == "realtime"
    return 1 if realtime and values["controller.mode"] != "paper" else 0


# A measured or desired speed beyond this many times the no-load speed is not physical (noise
# and slip included): such a message is dropped like a NaN, before it reaches the law.
PLAUSIBLE_SPEED_FACTOR = 5.0


def plausible_wheel_rate(values: Mapping[str, Any], voltage: str = "controller.voltage_limit"
                         ) -> float:
    """The largest plausible wheel rate [rad/s]: PLAUSIBLE_SPEED_FACTOR x the no-load rate
    V / (K_b N) of the faster motor at the ``voltage`` parameter's value."""
    no_load = max(values[voltage] / (kb * n) for kb, n in
                  zip(values["dmr.back_emf"], values["dmr.gear_ratio"], strict=True))
    return PLAUSIBLE_SPEED_FACTOR * no_load


def plausible_body_rates(values: Mapping[str, Any]) -> tuple[float, float]:
    """The largest plausible |v| [m/s] and |w| [rad/s] (both wheels at the plausible rate)."""
    wheel = plausible_wheel_rate(values) * values["dmr.wheel_radius"]
    return wheel, 2.0 * wheel / values["dmr.wheel_separation"]


def surface_lines(values: Mapping[str, Any]) -> dict[str, float]:
    """The levels plotted with ||S||: S* (14), and n_s1, n_s2 for ARNNEDVSC (shared by the
    offline run's plots and the analysis of a bag, so both draw the same lines)."""
    beta = values["arnn.beta_tilde"] if values["controller.type"] == "arnnedvsc" \
        else values["dvsc.beta"]
    lines = {"S*": s_star(values["dvsc.alpha"], values["dvsc.mu"], beta)}
    if values["controller.type"] == "arnnedvsc":
        lines.update({"n_s1": values["arnn.ns1"], "n_s2": values["arnn.ns2"]})
    return lines


# controller.nominal_form auto: the Euler form (what the robot preset was tuned on) while the
# motors' L/R spans this many samples (a0 = 1 - h R / L >= 0.75: stable, no sign flip); the
# paper's DMR at the hardware's 100 Hz (8.2 samples) stays on it (docs/design-notes.md)
EULER_MIN_SAMPLES = 4.0


def nominal_form_of(values: Mapping[str, Any]) -> str:
    """The effective ``controller.nominal_form``: auto is the printed exact Euler form while
    every motor's L/R >= EULER_MIN_SAMPLES sample times (the paper's 82 ms is 33 at 400 Hz, 8.2
    at 100 Hz), else the
    zero-order hold, valid for any motor."""
    form = values["controller.nominal_form"]
    if form != "auto":
        return form
    tau = min(la / r for la, r in zip(values["dmr.inductance"], values["dmr.resistance"],
                                       strict=True))
    return "exact" if tau >= EULER_MIN_SAMPLES * values["sample_time"] else "zoh"


def learned_preview_of(values: Mapping[str, Any]) -> bool:
    """The effective ``robot.learned_preview``: auto is on with the zoh and reduced forms and
    off with the Euler forms, on which the robot preset was tuned without it (and where it
    measured neutral; docs/design-notes.md)."""
    mode = values["robot.learned_preview"]
    if mode == "auto":
        return nominal_form_of(values) in ("zoh", "reduced")
    return mode == "on"
