"""Which topics of a bag the analysis reads: found by base name in any one namespace, each
checked for the message type the analysis expects."""

from __future__ import annotations

from pathlib import Path

from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.topics import (
    CONTROLLER_STATE,
    EPOCH,
    GROUND_TRUTH,
    MOTOR_VOLTAGES,
    ODOM,
    REFERENCE,
    WHEEL_STATES,
)

BASES = (WHEEL_STATES, CONTROLLER_STATE, REFERENCE, ODOM, GROUND_TRUTH, MOTOR_VOLTAGES, EPOCH)
EXPECTED_TYPES = {
    WHEEL_STATES: "sensor_msgs/msg/JointState", CONTROLLER_STATE: "sensor_msgs/msg/JointState",
    REFERENCE: "nav_msgs/msg/Odometry", ODOM: "nav_msgs/msg/Odometry",
    GROUND_TRUTH: "nav_msgs/msg/Odometry",
    MOTOR_VOLTAGES: "std_msgs/msg/Float64MultiArray", EPOCH: "std_msgs/msg/Header",
}


def _ns_of(name: str, base: str) -> str | None:
    suffix = "/" + base
    if name == suffix:
        return ""
    if name.endswith(suffix):
        return name[:-len(suffix)]
    return None


def resolve_topics(topics: dict[str, str], namespace: str | None, where: Path
                   ) -> tuple[str, dict[str, str]]:
    """(namespace, base name -> full topic name) for the topics the analysis reads."""
    if namespace is not None:
        ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    else:
        found = sorted({ns for name in topics for base in (WHEEL_STATES, CONTROLLER_STATE,
                                                            MOTOR_VOLTAGES)
                        if (ns := _ns_of(name, base)) is not None})
        if len(found) > 1:
            raise BagError(f"{where}: topics of several namespaces ({', '.join(found)}); "
                           "choose one with --namespace")
        ns = found[0] if found else ""
    out: dict[str, str] = {}
    for base in BASES:
        name = f"{ns}/{base}"
        if name in topics:
            if topics[name] != EXPECTED_TYPES[base]:
                raise BagError(f"{where}: {name} is {topics[name]}, expected "
                               f"{EXPECTED_TYPES[base]}")
            out[base] = name
    return ns, out
