"""Write a rosbag2 (Jazzy, MCAP storage) bag directory in pure Python.

Layout, as ``ros2 bag record -s mcap`` makes it::

    DIR/metadata.yaml      written at close (like rosbag2)
    DIR/DIR_0.mcap         split files DIR_1.mcap, ... by size or duration

Each file carries every schema and channel, the run's MCAP metadata records and,
at close, the ``rosbag2`` record, so any one file stands alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from arnnedvsc_ros.bag import qos as qos_mod
from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.diskspace import Reserve
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.mcapfile import McapFile
from arnnedvsc_ros.bag.metadata import BagSummary, FileRecord, TopicRecord

# metadata.yaml is written only at close, so custom_data also goes into each file
# as this MCAP metadata record at once: reindex restores it after a crash.
CUSTOM_DATA_RECORD = "custom_data"
RESERVE_NAME = ".reserve"  # disk space kept for the ending while recording
CHUNK_SLACK = 128 * 1024  # [bytes] a chunk's last message and its message index records


def absolute_topic(topic: str) -> str:
    """rosbag2 records fully qualified names; ``wheel_states`` becomes ``/wheel_states``."""
    return topic if topic.startswith("/") else "/" + topic


@dataclass
class _Topic:
    record: TopicRecord
    definition: str
    encoding: str
    channel_id: int = 0


class BagWriter:
    """A rosbag2 bag being recorded; use as a context manager.

    ``compression='zstd'`` compresses MCAP chunks (rosbag2's ``zstd_fast`` style:
    transparent to every reader, so metadata.yaml keeps ``compression_mode: ''``).
    ``split_size`` (bytes) and ``split_duration`` (s of message time) start a new
    ``DIR_<n>.mcap`` when exceeded. ``flush_interval`` / ``flush_messages`` bound
    what a SIGKILL can lose. ``reserve=True`` keeps disk space back for the ending
    (:mod:`~arnnedvsc_ros.bag.diskspace`): once the disk is full, :attr:`disk_full` says
    so and :meth:`close` still finishes a readable bag with what was written.
    """

    def __init__(self, path: str | Path, *, compression: str | None = None,
                 split_size: int | None = None, split_duration: float | None = None,
                 custom_data: dict[str, str] | None = None, flush_interval: float = 0.25,
                 flush_messages: int = 1000, chunk_size: int = 1 << 20,
                 reserve: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; choose a new bag directory")
        if split_size is not None and split_size < 1024:
            raise ValueError("split_size must be at least 1024 bytes (rosbag2's minimum)")
        if split_duration is not None and split_duration <= 0:
            raise ValueError("split_duration must be positive")
        self._file_options: dict[str, Any] = {
            "compression": compression, "chunk_size": chunk_size,
            "flush_interval": flush_interval, "flush_messages": flush_messages}
        McapFile.check_compression(compression)
        self._split_size = split_size
        self._split_ns = None if split_duration is None else int(split_duration * 1e9)
        self._summary = BagSummary(custom_data=dict(custom_data or {}))
        self._topics: dict[str, _Topic] = {}
        self._records: dict[str, dict[str, str]] = {}
        self._file: McapFile | None = None
        self._file_record: FileRecord | None = None
        self._closed = False
        self.path.mkdir(parents=True)
        # a chunk closes once it holds chunk_size bytes: one message more, and its message
        # index, are the most a single chunk write can be over it
        self._reserve = Reserve(self.path / RESERVE_NAME, headroom=chunk_size + CHUNK_SLACK) \
            if reserve else None
        self._file_options["reserve"] = self._reserve
        self._open_file()

    # -- topics and metadata -------------------------------------------------

    def add_topic(self, topic: str, msgtype: str,
                  qos: str | list[qos_mod.QosProfile] | qos_mod.QosProfile | None = None, *,
                  transient_local: bool = False, definition: str | None = None,
                  type_hash: str | None = None, encoding: str = "ros2msg") -> None:
        """Declare ``topic`` of ``msgtype`` (``pkg/msg/Type``) before writing to it.

        ``qos``: None (reliable, keep_last 10, volatile), a preset name from
        :data:`arnnedvsc_ros.bag.qos.PRESETS` (e.g. ``'latched'``), YAML text or
        profile dicts. ``transient_local=True`` marks a latched topic.
        ``definition``/``type_hash`` are only needed for types the Jazzy typestore
        lacks (or to copy a schema verbatim, as reindex does).
        """
        name = absolute_topic(topic)
        if name in self._topics:
            raise ValueError(f"topic {name} added twice")
        if definition is None or type_hash is None:
            if not schema.is_known(msgtype):
                raise ValueError(f"{msgtype} is not in the Jazzy typestore; pass definition= "
                                 "and type_hash=")
            definition = definition if definition is not None else schema.message_definition(
                msgtype)
            type_hash = type_hash if type_hash is not None else schema.type_hash(msgtype)
        profiles = qos_mod.normalize(qos, transient_local=transient_local)
        entry = _Topic(TopicRecord(name, msgtype, profiles, type_hash), definition, encoding)
        self._topics[name] = entry
        self._summary.topics.append(entry.record)
        self._register(entry)

    def set_metadata(self, name: str, data: dict[str, str]) -> None:
        """Store an MCAP metadata record (e.g. the run's parameter YAML) in every file."""
        if name in ("rosbag2", CUSTOM_DATA_RECORD):
            raise ValueError(f"{name!r} is a reserved metadata record name")
        clean = {str(k): str(v) for k, v in data.items()}
        self._records[name] = clean
        self._require_file().add_metadata(name, clean)

    def set_custom_data(self, key: str, value: str) -> None:
        """Add a ``custom_data`` entry to metadata.yaml (string values only, as rosbag2)."""
        if not isinstance(value, str):
            raise TypeError(f"custom_data values must be str, not {type(value).__name__}")
        self._summary.custom_data[key] = value
        self._require_file().add_metadata(CUSTOM_DATA_RECORD, self._summary.custom_data)

    # -- messages ----------------------------------------------------------

    def write(self, topic: str, timestamp_ns: int, data: bytes | bytearray | memoryview,
              publish_time_ns: int | None = None) -> None:
        """Append already serialized CDR bytes (e.g. from an rclpy raw subscription)."""
        entry = self._topics.get(absolute_topic(topic))
        if entry is None:
            raise ValueError(f"write to {absolute_topic(topic)} before add_topic()")
        timestamp_ns = int(timestamp_ns)
        self._maybe_split(timestamp_ns)
        assert self._file is not None and self._file_record is not None
        self._file.add_message(entry.channel_id, timestamp_ns, bytes(data), publish_time_ns)
        self._file_record.add(timestamp_ns)
        entry.record.count += 1

    def write_msg(self, topic: str, timestamp_ns: int, msg: object) -> None:
        """Serialize a rosbags message object to CDR and append it."""
        entry = self._topics.get(absolute_topic(topic))
        if entry is None:
            raise ValueError(f"write to {absolute_topic(topic)} before add_topic()")
        data = schema.typestore().serialize_cdr(msg, entry.record.type)
        self.write(topic, timestamp_ns, data)

    def flush(self) -> None:
        """Close the current chunk now (call from a timer when traffic may pause)."""
        self._require_file().flush()

    # -- lifecycle ---------------------------------------------------------

    def close(self) -> None:
        """Finish the open file (summary, footer) and write metadata.yaml with the totals."""
        if self._closed:
            return
        self._closed = True
        if self._reserve is not None:
            self._reserve.release("closing")  # its space is what the ending is written in
        try:
            self._close_file()
            self._summary.write(self.path)
        finally:
            if self._reserve is not None:
                self._reserve.close()

    @property
    def disk_full(self) -> str | None:
        """Why the reserve was used (e.g. ``No space left on device``), or None."""
        if self._reserve is None or self._closed:
            return None
        return self._reserve.full

    def abandon(self) -> None:
        """Stop without a summary (after a write error): what is on disk stays for reindex."""
        if self._closed:
            return
        self._closed = True
        if self._file is not None:
            self._file.abandon()
            self._file = None
        if self._reserve is not None:
            self._reserve.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        # Finish the bag even after an error in the recording code: what was
        # written is still valid data, and a finished bag needs no reindex.
        self.close()

    @property
    def files(self) -> list[Path]:
        """The storage files written so far."""
        return [self.path / f.path for f in self._summary.files]

    @property
    def message_count(self) -> int:
        """Messages written so far over all topics."""
        return sum(t.record.count for t in self._topics.values())

    # -- internals -----------------------------------------------------------

    def _require_file(self) -> McapFile:
        if self._closed or self._file is None:
            raise BagError(f"{self.path}: bag is closed")
        return self._file

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self._summary.files)}.mcap"
        self._file = McapFile(self.path / name, **self._file_options)
        self._file_record = FileRecord(name)
        self._summary.files.append(self._file_record)
        for entry in self._topics.values():
            self._register(entry)
        if self._summary.custom_data:
            self._file.add_metadata(CUSTOM_DATA_RECORD, self._summary.custom_data)
        for record_name, data in self._records.items():
            self._file.add_metadata(record_name, data)

    def _register(self, entry: _Topic) -> None:
        assert self._file is not None
        schema_id = self._file.add_schema(entry.record.type, entry.definition, entry.encoding)
        entry.channel_id = self._file.add_channel(entry.record.name, schema_id, {
            "offered_qos_profiles": qos_mod.to_text(entry.record.qos),
            "topic_type_hash": entry.record.type_hash,
        }, entry.record.serialization_format)

    def _close_file(self) -> None:
        if self._file is not None:
            self._file.close(self._summary.to_text())
            self._file = None

    def _maybe_split(self, timestamp_ns: int) -> None:
        record = self._file_record
        assert self._file is not None and record is not None
        if record.count == 0:
            return  # never leave an empty file behind
        too_big = self._split_size is not None and self._file.size >= self._split_size
        too_long = self._split_ns is not None and timestamp_ns - record.start_ns >= self._split_ns
        if too_big or too_long:
            self._close_file()
            self._open_file()
