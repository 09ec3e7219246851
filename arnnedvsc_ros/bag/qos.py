"""Offered QoS profiles as rosbag2 Jazzy (metadata version 9) writes them.

rosbag2 stores the publishers' offered profiles twice: as a YAML *list* under
``offered_qos_profiles`` in ``metadata.yaml`` and as the same list dumped to a
YAML *string* in each MCAP channel's ``offered_qos_profiles`` metadata. Version 9
spells policies as rmw strings (``keep_last``, ``reliable``, ``transient_local``,
``automatic``); unset durations are RMW_DURATION_INFINITE, which rosbag2 writes
as ``sec: 9223372036, nsec: 854775807``.
"""

from __future__ import annotations

from typing import Any

import yaml

QosProfile = dict[str, Any]

INFINITE = {"sec": 9223372036, "nsec": 854775807}
_HISTORY = {"keep_last", "keep_all", "system_default", "unknown"}
_RELIABILITY = {"reliable", "best_effort", "system_default", "best_available", "unknown"}
_DURABILITY = {"volatile", "transient_local", "system_default", "best_available", "unknown"}


def profile(*, reliability: str = "reliable", durability: str = "volatile",
            history: str = "keep_last", depth: int = 10) -> QosProfile:
    """One offered profile; the defaults are rclpy's default publisher QoS (depth 10)."""
    if reliability not in _RELIABILITY or durability not in _DURABILITY or history not in _HISTORY:
        raise ValueError(f"unknown QoS policy in {reliability!r}/{durability!r}/{history!r}")
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


# Named presets a caller can pass as ``qos="latched"`` etc.
PRESETS: dict[str, QosProfile] = {
    "default": profile(),
    "reliable": profile(),
    "latched": profile(durability="transient_local", depth=1),
    "transient_local": profile(durability="transient_local", depth=1),
    "best_effort": profile(reliability="best_effort"),
    "sensor_data": profile(reliability="best_effort", depth=5),
}


def normalize(qos: str | list[QosProfile] | QosProfile | None,
              *, transient_local: bool = False) -> list[QosProfile]:
    """Turn ``None``, a preset name, YAML text, one profile or a list into a profile list.

    Partial profiles are completed from the default, so ``[{"depth": 1}]`` works.
    ``transient_local=True`` switches every profile's durability (latched topics).
    """
    if qos is None:
        profiles = [profile()]
    elif isinstance(qos, str):
        if qos in PRESETS:
            profiles = [dict(PRESETS[qos])]
        else:
            loaded = yaml.safe_load(qos)
            profiles = [] if loaded is None else list(loaded)
    elif isinstance(qos, dict):
        profiles = [qos]
    else:
        profiles = list(qos)
    result = [{**profile(), **p} for p in profiles]
    if transient_local:
        for p in result:
            p["durability"] = "transient_local"
    return result


def to_text(profiles: list[QosProfile]) -> str:
    """The channel-metadata string form (a block-style YAML list, like yaml-cpp emits)."""
    if not profiles:
        return ""
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False)
