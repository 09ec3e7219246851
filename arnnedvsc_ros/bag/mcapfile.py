"""One MCAP file of a bag, written with the ``mcap`` library and flushed often.

Why not ``rosbags.rosbag2.Writer``: it keeps a 1 MiB chunk in memory with no
time-based flush (a SIGKILL at 400 Hz would lose seconds), cannot split files,
writes no user metadata records and marks the bag ``ros_distro: rosbags``. The
``mcap`` writer gives us each of those; rosbags still supplies the message
definitions, hashes and CDR serialisation.

Crash behaviour: every flushed chunk is a complete, self-describing record
(the schemas and channels ride in the first chunk that follows their
registration), so a killed process leaves a file whose complete chunks
:mod:`arnnedvsc_ros.bag.reindex` can recover. The OS page cache survives a
SIGKILL, so no fsync is needed for that; only a power cut can lose more.
"""

from __future__ import annotations

import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from mcap.writer import CompressionType, Writer

from arnnedvsc_ros.bag.diskspace import GuardedFile, Reserve


def _library() -> str:
    """The MCAP header's free-form writer name (for whoever debugs a file later)."""
    try:
        return f"arnnedvsc_ros-{version('arnnedvsc_ros')}"
    except PackageNotFoundError:  # running from a source tree
        return "arnnedvsc_ros"


PROFILE = "ros2"
LIBRARY = _library()
_COMPRESSION = {None: CompressionType.NONE, "": CompressionType.NONE, "none": CompressionType.NONE,
                "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


class McapFile:
    """A chunked MCAP file that closes its chunk every ``flush_interval`` s or ``flush_messages``.

    ``size`` (bytes on disk plus the pending chunk) lets the bag writer split files.
    """

    def __init__(self, path: Path, *, compression: str | None = None,
                 chunk_size: int = 1 << 20, flush_interval: float = 0.25,
                 flush_messages: int = 1000, reserve: Reserve | None = None) -> None:
        self.check_compression(compression)
        self.path = path
        # with a reserve, a full disk still leaves room for the summary (see diskspace)
        self._stream = path.open("xb") if reserve is None else GuardedFile(path, reserve)
        self._reserve = reserve
        self._chunks = 0
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._flush_interval = flush_interval
        self._flush_messages = flush_messages
        self._last_flush = time.monotonic()
        self._pending_messages = 0
        self._pending_bytes = 0
        self._schemas: dict[str, int] = {}
        self._closed = False

    @staticmethod
    def check_compression(compression: str | None) -> None:
        """Reject an unknown compression name before any file is created."""
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be None, 'zstd' or 'lz4', not {compression!r}")

    @property
    def size(self) -> int:
        """Bytes written so far plus the not-yet-flushed chunk (an estimate before compression)."""
        return self._stream.tell() + self._pending_bytes

    def add_schema(self, msgtype: str, definition: str | bytes, encoding: str = "ros2msg") -> int:
        """Register ``msgtype``'s definition once; returns its schema id."""
        if msgtype not in self._schemas:
            data = definition.encode() if isinstance(definition, str) else bytes(definition)
            self._schemas[msgtype] = self._writer.register_schema(msgtype, encoding, data)
        return self._schemas[msgtype]

    def add_channel(self, topic: str, schema_id: int, metadata: dict[str, str],
                    encoding: str = "cdr") -> int:
        """Register a topic on ``schema_id``; returns its channel id."""
        return self._writer.register_channel(topic, encoding, schema_id, metadata)

    def add_message(self, channel_id: int, log_time: int, data: bytes,
                    publish_time: int | None = None) -> None:
        """Append one serialized message; closes the chunk when the flush policy says so."""
        self._writer.add_message(channel_id, log_time, data,
                                 log_time if publish_time is None else publish_time)
        self._pending_messages += 1
        self._pending_bytes += len(data) + 31  # record header + message index entry
        if (self._pending_messages >= self._flush_messages
                or time.monotonic() - self._last_flush >= self._flush_interval):
            self.flush()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP metadata record now (outside any chunk, so it survives a crash)."""
        self._writer.add_metadata(name, dict(data))
        self._stream.flush()

    def flush(self) -> None:
        """Close the open chunk and hand it to the OS."""
        if self._pending_messages:
            self._chunks += 1
            if self._reserve is not None:
                self._reserve.for_chunks(self._chunks)  # the summary indexes every chunk
        self._writer.flush()
        self._last_flush = time.monotonic()
        self._pending_messages = 0
        self._pending_bytes = 0

    def close(self, rosbag2_metadata: str | None = None) -> None:
        """Write the ``rosbag2`` metadata record, the summary and the footer, then close."""
        if self._closed:
            return
        self._closed = True
        self._writer.flush()
        if rosbag2_metadata is not None:
            self._writer.add_metadata("rosbag2", {"serialized_metadata": rosbag2_metadata})
        self._writer.finish()
        self._stream.close()

    def abandon(self) -> None:
        """Close the file handle without a summary (after an error); reindex can repair it."""
        if not self._closed:
            self._closed = True
            try:
                self._stream.close()  # flushes what is buffered: fails again on a full disk
            except OSError:
                pass  # the handle is closed all the same; reindex repairs what is on disk
