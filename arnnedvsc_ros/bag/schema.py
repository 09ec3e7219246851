"""Message definitions and RIHS01 type hashes, from the rosbags Jazzy typestore.

No ROS runtime is needed: rosbags ships the Jazzy message definitions, and its
``hash_rihs01`` implements REP-2011 (the same hash rosidl writes into
``share/<pkg>/msg/<Type>.json``; a test checks that).
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_typestore

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

_DELIMITER = "=" * 80 + "\n"


@cache
def typestore() -> Typestore:
    """The shared ROS 2 Jazzy typestore (building it takes ~0.1 s, so build it once)."""
    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(msgtype: str) -> str:
    """The complete ``ros2msg`` definition of ``msgtype``: its own fields, then every dependency.

    Spelled as rosbag2 Jazzy stores it (``LocalMessageDefinitionSource``): each
    dependency follows an empty line, a line of 80 ``=`` and ``MSG: pkg/Type`` -- the
    short name, the way the field lines spell the type. Foxglove's parser resolves a
    field's type by exactly that spelling, so ``MSG: pkg/msg/Type`` leaves it unresolved.
    """
    text, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    parts = text.split(_DELIMITER)
    # rosbag2 appends "\n" + delimiter after each definition's own final newline
    return ("\n" + _DELIMITER).join(p if p.endswith("\n") else p + "\n" for p in parts)


def type_hash(msgtype: str) -> str:
    """The REP-2011 ``RIHS01_<sha256>`` type description hash of ``msgtype``."""
    return typestore().hash_rihs01(msgtype)


def is_known(msgtype: str) -> bool:
    """Whether the Jazzy typestore has a definition for ``msgtype``."""
    return msgtype in typestore().fielddefs


__all__ = ["is_known", "message_definition", "type_hash", "typestore"]
