"""``metadata.yaml`` in the rosbag2 Jazzy layout (version 9), built from per-file statistics.

The same text also goes into each MCAP file as the ``rosbag2`` metadata record
(key ``serialized_metadata``), which is what rosbag2's MCAP plugin and
``ros2 bag reindex`` read back.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.folder import entries
from arnnedvsc_ros.bag.qos import QosProfile

VERSION = 9
ROS_DISTRO = "jazzy"
STORAGE = "mcap"


@dataclass
class TopicRecord:
    """What metadata.yaml says about one topic."""

    name: str
    type: str
    qos: list[QosProfile]
    type_hash: str
    serialization_format: str = "cdr"
    count: int = 0


@dataclass
class FileRecord:
    """What metadata.yaml says about one storage file."""

    path: str
    start_ns: int = 0
    end_ns: int = 0
    count: int = 0

    def add(self, timestamp_ns: int) -> None:
        """Account for one message written at ``timestamp_ns``."""
        if self.count == 0:
            self.start_ns = self.end_ns = timestamp_ns
        else:
            self.start_ns = min(self.start_ns, timestamp_ns)
            self.end_ns = max(self.end_ns, timestamp_ns)
        self.count += 1


@dataclass
class BagSummary:
    """Everything needed to write metadata.yaml."""

    topics: list[TopicRecord] = field(default_factory=list)
    files: list[FileRecord] = field(default_factory=list)
    custom_data: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` mapping, keys in rosbag2's order."""
        used = [f for f in self.files if f.count]
        start = min((f.start_ns for f in used), default=0)
        end = max((f.end_ns for f in used), default=0)
        return {
            "version": VERSION,
            "storage_identifier": STORAGE,
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(f.count for f in self.files),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": t.qos,
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.count,
                }
                for t in self.topics
            ],
            "compression_format": "",  # chunk compression lives inside MCAP, not rosbag2's
            "compression_mode": "",
            "relative_file_paths": [f.path for f in self.files],
            "files": [
                {
                    "path": f.path,
                    "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                    "duration": {"nanoseconds": f.end_ns - f.start_ns},
                    "message_count": f.count,
                }
                for f in self.files
            ],
            # yaml-cpp writes an empty map as null (~); rosbag2 reads both.
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": ROS_DISTRO,
        }

    def to_text(self) -> str:
        """The ``rosbag2_bagfile_information`` mapping as YAML (for the MCAP record)."""
        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    def write(self, directory: Path) -> Path:
        """Write ``directory/metadata.yaml`` atomically (a crash leaves the old one or none)."""
        target = directory / "metadata.yaml"
        tmp = target.with_suffix(".yaml.tmp")
        text = yaml.safe_dump({"rosbag2_bagfile_information": self.to_dict()},
                              sort_keys=False, default_flow_style=False)
        try:
            with tmp.open("w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            tmp.replace(target)
        except BaseException:  # a full disk (or a signal): no half-written file is left
            tmp.unlink(missing_ok=True)
            raise
        return target


def read(directory: Path) -> dict[str, Any]:
    """Load and sanity-check ``directory/metadata.yaml``; BagError says what is wrong."""
    path = directory / "metadata.yaml"
    if not path.is_file():
        raise BagError(
            f"{directory}: no metadata.yaml (the recording did not finish cleanly?); "
            f"run `arnnedvsc bag reindex {directory}` to rebuild it from the .mcap files")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f"{path}: not valid YAML ({exc}); "
                       f"run `arnnedvsc bag reindex {directory}` to rebuild it") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{path}: no rosbag2_bagfile_information mapping; "
                       f"run `arnnedvsc bag reindex {directory}` to rebuild it")
    for key in ("version", "storage_identifier", "relative_file_paths"):
        if key not in info:
            raise BagError(f"{path}: missing {key!r}; "
                           f"run `arnnedvsc bag reindex {directory}` to rebuild it")
    entries(info, path)  # each a plain file name, before anything joins it to the folder
    return info
