"""Read rosbag2 MCAP bags (ours and ``ros2 bag record -s mcap``) with no ROS runtime.

:func:`open_bag` streams ``(topic, msgtype, timestamp_ns, msg)`` through rosbags'
AnyReader (messages are read chunk by chunk, never all at once);
:func:`bag_info` summarises a bag, including the MCAP metadata records that
hold the run's parameters. Every problem with the files on disk surfaces as a
:class:`BagError` that says what to do; bulk numbers come from
:func:`arnnedvsc_ros.bag.arrays.read_arrays` (which builds on this module).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from arnnedvsc_ros.bag import folder, metadata, schema
from arnnedvsc_ros.bag.chunks import (
    check_summary,
    check_summary_crc,
    describe_counts,
    first_damage,
    verify_chunks,
)
from arnnedvsc_ros.bag.errors import BagError

MAGIC = b"\x89MCAP0\r\n"


def _hint(directory: Path) -> str:
    return f"run `arnnedvsc bag reindex {directory}` to recover what was written"


def _check_directory(path: str | Path) -> Path:
    directory = Path(path)
    if not directory.exists():
        raise BagError(f"{directory}: no such bag directory")
    if not directory.is_dir():
        raise BagError(f"{directory}: a bag is a directory (metadata.yaml + .mcap files); "
                       "pass the directory that holds this file")
    return directory


def check_file(file: Path, directory: Path) -> None:
    """Raise BagError unless ``file`` is a complete MCAP file (magic at both ends, summary)."""
    if not file.exists():
        raise BagError(f"{file}: listed in metadata.yaml but missing")
    with folder.open_regular(file) as fh:
        head = fh.read(len(MAGIC))
        fh.seek(0, 2)
        size = fh.tell()
        fh.seek(max(0, size - len(MAGIC)))
        tail = fh.read(len(MAGIC))
        if head != MAGIC:
            raise BagError(f"{file}: not an MCAP file (bad magic bytes)")
        if size < 2 * len(MAGIC) or tail != MAGIC:
            raise BagError(f"{file}: truncated MCAP file (no footer: the recorder was "
                           f"killed?); {_hint(directory)}")
        try:
            check_summary_crc(fh, size)
            fh.seek(0)
            summary = make_reader(fh).get_summary()
            check_summary(fh, size, summary)
        except BagError as exc:
            raise BagError(f"{file}: {exc}; {_hint(directory)}") from None
        except Exception as exc:  # the mcap parser raises anything on flipped bytes
            raise BagError(f"{file}: corrupt MCAP summary ({_short(exc)}); "
                           f"{_hint(directory)}") from None


def _short(exc: BaseException) -> str:
    """An exception as a few words for a one-line message (type name if it has no text)."""
    text = " ".join(str(exc).split())
    return (text[:120] + "...") if len(text) > 120 else (text or type(exc).__name__)


def find_topic(info: dict[str, Any], topic: str, directory: Path) -> tuple[str, str]:
    """``(absolute name, msgtype)`` of ``topic`` (with or without the leading '/')."""
    wanted = {topic, topic if topic.startswith("/") else "/" + topic}
    for entry in info.get("topics_with_message_count") or []:
        meta = entry["topic_metadata"]
        if meta["name"] in wanted:
            return meta["name"], meta["type"]
    names = [e["topic_metadata"]["name"] for e in info.get("topics_with_message_count") or []]
    raise BagError(f"{directory}: no topic {topic!r}; topics: {', '.join(names) or 'none'}")


@dataclass
class TopicSummary:
    """One topic as ``bag info`` reports it."""

    name: str
    type: str
    count: int
    serialization_format: str
    type_hash: str
    qos: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class BagInfo:
    """What :func:`bag_info` returns."""

    path: Path
    version: int
    storage: str
    ros_distro: str
    files: list[Path]
    size: int
    start_ns: int
    end_ns: int
    message_count: int
    compression: str
    topics: list[TopicSummary]
    custom_data: dict[str, str]
    records: dict[str, dict[str, str]]
    warnings: list[str] = field(default_factory=list)

    @property
    def duration_ns(self) -> int:
        """Last minus first message time."""
        return self.end_ns - self.start_ns


def _qos(raw: Any) -> list[dict[str, Any]]:
    if isinstance(raw, str):  # metadata version <= 8 stored a YAML string
        import yaml

        raw = yaml.safe_load(raw) if raw else []
    return list(raw or [])


def bag_info(path: str | Path, *, verify: bool = False) -> BagInfo:
    """Summarise a bag from metadata.yaml and its MCAP files (which must be complete).

    ``verify``: also check every chunk (reads the whole bag); damaged ones are listed in
    ``BagInfo.warnings`` with their message counts.
    """
    directory = _check_directory(path)
    info = metadata.read(directory)
    files = folder.storage_files(directory, info)
    records: dict[str, dict[str, str]] = {}
    compressions: set[str] = set()
    warnings: list[str] = []
    for file in files:
        check_file(file, directory)
        with folder.open_regular(file) as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            for index in summary.chunk_indexes if summary else []:
                compressions.add(index.compression or "none")
            try:
                for record in reader.iter_metadata():
                    if record.name not in ("rosbag2", "custom_data"):
                        records.setdefault(record.name, dict(record.metadata))
            except Exception as exc:  # a flipped byte in a record: the rest is still a bag
                warnings.append(f"{file.name}: metadata records unreadable ({_short(exc)})")
            if verify and summary is not None:
                topics = {cid: c.topic for cid, c in summary.channels.items()}
                warnings += [f"damaged {d.where()}: {describe_counts(d, topics)} lost"
                             for d in verify_chunks(fh, summary)]
    try:
        return _info(directory, info, files, records, compressions, warnings)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagError(f"{directory / 'metadata.yaml'}: malformed ({_short(exc)}); "
                       f"run `arnnedvsc bag reindex {directory}` to rebuild it") from None


def _info(directory: Path, info: dict[str, Any], files: list[Path],
          records: dict[str, dict[str, str]], compressions: set[str],
          warnings: list[str]) -> BagInfo:
    start = int(info.get("starting_time", {}).get("nanoseconds_since_epoch", 0))
    duration = int(info.get("duration", {}).get("nanoseconds", 0))
    topics = [
        TopicSummary(
            name=e["topic_metadata"]["name"], type=e["topic_metadata"]["type"],
            count=int(e.get("message_count", 0)),
            serialization_format=e["topic_metadata"].get("serialization_format", "cdr"),
            type_hash=e["topic_metadata"].get("type_description_hash", ""),
            qos=_qos(e["topic_metadata"].get("offered_qos_profiles")))
        for e in info.get("topics_with_message_count") or []
    ]
    mode = info.get("compression_mode") or ""
    chunk = "/".join(sorted(compressions - {"none"})) or "none"
    return BagInfo(
        path=directory, version=int(info["version"]), storage=info["storage_identifier"],
        ros_distro=str(info.get("ros_distro", "")), files=files,
        size=sum(f.stat().st_size for f in files), start_ns=start, end_ns=start + duration,
        message_count=int(info.get("message_count", 0)),
        compression=f"{info.get('compression_format')} ({mode})" if mode else f"chunk: {chunk}",
        topics=topics, custom_data={str(k): str(v) for k, v in
                                    (info.get("custom_data") or {}).items()},
        records=records, warnings=warnings)


class Bag:
    """An open bag; iterate :meth:`messages` (or the bag itself) inside a ``with`` block."""

    def __init__(self, directory: Path, files: list[str] | None = None) -> None:
        self.path = directory
        self.info = metadata.read(directory)
        rels = files if files is not None else folder.entries(self.info,
                                                               directory / "metadata.yaml")
        self._files = [folder.storage_file(directory, rel) for rel in rels]
        for file in self._files:
            check_file(file, directory)
        self._reader: AnyReader | None = None

    def __enter__(self) -> Bag:
        try:
            # the storage files, not the directory: AnyReader takes a path ending in ".bag"
            # for a ROS 1 bag file, so a directory named "run.bag" would not open
            self._reader = AnyReader(self._files, default_typestore=schema.typestore())
            self._reader.open()
        except Exception as exc:  # rosbags/mcap raise anything on flipped bytes
            raise BagError(f"{self.path}: cannot open bag ({_short(exc)}); "
                           f"{_hint(self.path)}") from None
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Release the files."""
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type."""
        return {e["topic_metadata"]["name"]: e["topic_metadata"]["type"]
                for e in self.info.get("topics_with_message_count") or []}

    def messages(self, topics: Iterable[str] | None = None
                 ) -> Iterator[tuple[str, str, int, object]]:
        """Yield ``(topic, msgtype, timestamp_ns, msg)`` in time order, optionally filtered."""
        if self._reader is None:
            raise BagError(f"{self.path}: use the bag inside `with open_bag(...) as bag:`")
        reader = self._reader
        wanted = None
        if topics is not None:
            wanted = {t if t.startswith("/") else "/" + t for t in topics} | set(topics)
            missing = {t for t in topics if not ({t, "/" + t.lstrip("/")} & set(self.topics))}
            if missing:
                raise BagError(f"{self.path}: no topic {', '.join(sorted(missing))}; "
                               f"topics: {', '.join(self.topics)}")
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return  # rosbags reads *every* connection when given none
        self._check_chunks({c.topic for c in conns})
        try:
            for conn, stamp, raw in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, stamp, reader.deserialize(raw, conn.msgtype)
        except Exception as exc:  # the same: a damaged record, whatever the parser raises
            raise BagError(f"{self.path}: bag is damaged ({_short(exc)}); "
                           f"{_hint(self.path)}") from None

    def _check_chunks(self, topics: set[str]) -> None:
        """BagError for the first unusable chunk of ``topics`` (rosbags would inflate a
        bomb without limit, or read a damaged chunk)."""
        for file in self._files:
            with folder.open_regular(file) as fh:
                try:
                    summary = make_reader(fh).get_summary()
                except Exception:  # no usable summary: walk the records instead
                    summary = None
                ids = None if summary is None else {
                    c.id for c in summary.channels.values() if c.topic in topics}
                damage = first_damage(fh, summary, ids)
            if damage:
                raise BagError(f"{self.path}: unusable {damage}; {_hint(self.path)}")

    def __iter__(self) -> Iterator[tuple[str, str, int, object]]:
        return self.messages()


def open_bag(path: str | Path, *, files: list[str] | None = None) -> Bag:
    """Open a bag directory for reading; use as ``with open_bag(DIR) as bag:``.

    ``files`` restricts reading to some of the bag's storage files (relative names).
    """
    return Bag(_check_directory(path), files)


__all__ = ["Bag", "BagError", "BagInfo", "TopicSummary", "bag_info", "check_file",
           "find_topic", "open_bag"]
