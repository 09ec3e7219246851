"""What a launcher adds to the preset for each node, decided once for ``arnnedvsc run`` and
the launch file alike (no rclpy, no launch: both import it)."""

from __future__ import annotations

from typing import Any

NODES = ("plant_simulator", "trajectory", "controller")


def node_overrides(node: str, mode: str, odom_readers: int = 0) -> dict[str, Any]:
    """Per-node parameters on top of the run's preset.

    * lock-step: ``use_sim_time`` on every node but the plant (the plant is the clock);
    * the plant waits until ``odom_readers`` subscribers read odom (each recorder, the run's
      monitor) before sample 0, so every one of them records the run from sample 0.
    """
    out: dict[str, Any] = {"timing.mode": mode}
    if node != "plant_simulator":
        out["use_sim_time"] = mode == "lockstep"
    elif odom_readers:
        out["plant.wait_for_odom_subscribers"] = int(odom_readers)
    return out


def as_ros_args(values: dict[str, Any]) -> dict[str, str]:
    """The same values as ``-p name:=value`` strings."""
    return {k: (str(v).lower() if isinstance(v, bool) else str(v)) for k, v in values.items()}


def exit_problem(name: str, returncode: int) -> str | None:
    """Why a node's exit must end the whole launch with an error (None: a clean end)."""
    if returncode == 0:
        return None
    if returncode == 2:
        return (f"{name} refused its parameters (exit 2; the reason is in its log above): "
                "ending the launch")
    return f"{name} ended with exit code {returncode}: ending the launch"
