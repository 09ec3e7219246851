"""Message definitions and RIHS01 type hashes, from the rosbags Jazzy typestore.

No ROS runtime is needed: rosbags ships the Jazzy message definitions, and its
``hash_rihs01`` implements REP-2011 (the same hash rosidl writes into
``share/<pkg>/msg/<Type>.json``; a test checks that).
"""

from __future__ import annotations

import re
from functools import cache
from typing import TYPE_CHECKING

from rosbags.typesys import Stores, get_typestore

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

_SHORT_NAME = re.compile(r"^MSG: ([A-Za-z0-9_]+)/([A-Za-z0-9_]+)$", re.MULTILINE)


@cache
def typestore() -> Typestore:
    """The shared ROS 2 Jazzy typestore (building it takes ~0.1 s, so build it once)."""
    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(msgtype: str) -> str:
    """The complete ``ros2msg`` definition of ``msgtype``: its own fields, then every dependency.

    rosbags names dependencies ``MSG: pkg/Type``; rosbag2's message-definition
    encoding document asks for the package resource name ``MSG: pkg/msg/Type``,
    so the delimiter lines are rewritten (every reader accepts both).
    """
    text, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    return _SHORT_NAME.sub(r"MSG: \1/msg/\2", text)


def type_hash(msgtype: str) -> str:
    """The REP-2011 ``RIHS01_<sha256>`` type description hash of ``msgtype``."""
    return typestore().hash_rihs01(msgtype)


def is_known(msgtype: str) -> bool:
    """Whether the Jazzy typestore has a definition for ``msgtype``."""
    return msgtype in typestore().fielddefs


__all__ = ["is_known", "message_definition", "type_hash", "typestore"]
