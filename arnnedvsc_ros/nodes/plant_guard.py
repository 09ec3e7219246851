"""Which plant is ours: ``plant/epoch`` and ``plant/finished`` from anyone else are ignored
and counted.

Plain DDS authenticates no one, and rclpy (Jazzy) hands a subscriber no publisher identity
with a message (its message info holds timestamps and sequence numbers only). So the plant
signs its run: each plant process draws a random token, and its epoch and finished
announcements carry ``<plant's full name> run <token>`` in ``header.frame_id``. The other
nodes take their plant to be the one in their own namespace (``<ns>/plant_simulator``):

* an epoch is the plant's when its frame names that plant with a token; the first one
  fixes the token, a later one with another token is a restarted plant (a new run);
* ``plant/finished`` ends the run only with the token of the epoch in force.

Anything else is a stranger's: ignored, counted (``foreign_epochs``, ``foreign_finished``
in the node's /diagnostics) and logged (rate-limited). The graph tells who else publishes
on those topics (``foreign_plant_publishers``). What this cannot stop is a stranger who
reads the plant's latched epoch and repeats it: only DDS security (SROS2, docs/ros.md)
authenticates a publisher.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable

from rclpy.node import Node
from std_msgs.msg import Header

from arnnedvsc_ros.nodes import wire

PLANT_NODE = "plant_simulator"
_SEP = " run "


def new_token() -> str:
    """A plant process's run token (64 random bits)."""
    return secrets.token_hex(8)


def plant_mark(node: Node, token: str) -> str:
    """The ``frame_id`` of the plant's epoch and finished announcements."""
    return f"{node.get_fully_qualified_name()}{_SEP}{token}"


def expected_plant(node: Node) -> str:
    """The full name of ``node``'s plant: the plant simulator of its own namespace."""
    return f"{node.get_namespace().rstrip('/')}/{PLANT_NODE}"


def foreign_publishers(node: Node, topic: str, ours: set[str]) -> list[str]:
    """``/ns/name`` of every publisher on ``topic`` that is not one of ``ours`` (full names)."""
    out = []
    for info in node.get_publishers_info_by_topic(node.resolve_topic_name(topic)):
        name = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
        if name not in ours:
            out.append(name)
    return sorted(out)


class PlantGuard:
    """The only subscriber to ``plant/epoch`` and ``plant/finished`` in a node: hands on
    what its plant sent, counts what it did not."""

    def __init__(self, node: Node, subscribe: Callable[[str, Callable], object]) -> None:
        """``subscribe(topic, callback)``: a latched Header subscription of ``node``."""
        self.node = node
        self.plant = expected_plant(node)
        self.token: str | None = None
        self.foreign_epochs = 0
        self.foreign_finished = 0
        self._epoch_cbs: list[Callable[[Header], None]] = []
        self._finished_cbs: list[Callable[[Header], None]] = []
        subscribe(wire.EPOCH, self._on_epoch)
        subscribe(wire.PLANT_FINISHED, self._on_finished)

    def on_epoch(self, callback: Callable[[Header], None]) -> None:
        self._epoch_cbs.append(callback)

    def on_finished(self, callback: Callable[[Header], None]) -> None:
        self._finished_cbs.append(callback)

    def _token_of(self, msg: Header) -> str | None:
        name, sep, token = str(msg.frame_id).partition(_SEP)
        return token if sep and name == self.plant and token else None

    def _on_epoch(self, msg: Header) -> None:
        token = self._token_of(msg)
        if token is None:
            self.foreign_epochs += 1
            self._say("plant/epoch", msg)
            return
        self.token = token
        for cb in self._epoch_cbs:
            cb(msg)

    def _on_finished(self, msg: Header) -> None:
        token = self._token_of(msg)
        if token is None or (self.token is not None and token != self.token):
            self.foreign_finished += 1
            self._say("plant/finished", msg)
            return
        for cb in self._finished_cbs:
            cb(msg)

    def _say(self, topic: str, msg: Header) -> None:
        from arnnedvsc_ros.limits import brief

        self.node.get_logger().warning(
            f"ignored a {topic} that is not from {self.plant} (frame_id {brief(msg.frame_id)});"
            f" {self.foreign_epochs} epochs and {self.foreign_finished} finished ignored so "
            "far", throttle_duration_sec=5.0)

    def counts(self) -> dict[str, object]:
        """For the node's /diagnostics."""
        others = sorted(set(foreign_publishers(self.node, wire.EPOCH, {self.plant})
                            + foreign_publishers(self.node, wire.PLANT_FINISHED, {self.plant})))
        return {"foreign_epochs": self.foreign_epochs,
                "foreign_finished": self.foreign_finished,
                "foreign_plant_publishers": ",".join(others) or "none"}

