"""Rebuild a crashed bag: recover every complete record, rewrite valid MCAP, write metadata.yaml.

A SIGKILLed recorder leaves ``DIR_<n>.mcap`` without summary or footer and no
metadata.yaml. Its complete chunks (flushed every 0.25 s by the writer) are
still valid records, so a sequential read that stops at the first incomplete
or corrupt record recovers everything but the last fraction of a second.
Complete files are only indexed, never rewritten. Unlike ``ros2 bag reindex``
(which only writes metadata.yaml) damaged files are rewritten, because readers
need the footer; the original is kept as ``<file>.orig`` unless asked not to.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from arnnedvsc_ros.bag import schema
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.mcapfile import McapFile
from arnnedvsc_ros.bag.metadata import BagSummary, FileRecord, TopicRecord
from arnnedvsc_ros.bag.reader import check_file
from arnnedvsc_ros.bag.writer import CUSTOM_DATA_RECORD


@dataclass
class FileReport:
    """What happened to one storage file."""

    name: str
    status: str  # "complete", "recovered" or "unreadable"
    messages: int = 0
    detail: str = ""


@dataclass
class ReindexReport:
    """The result of :func:`reindex`: per file, per topic, and the metadata records kept."""

    path: Path
    files: list[FileReport] = field(default_factory=list)
    topics: dict[str, int] = field(default_factory=dict)
    records: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        """Messages in the rebuilt bag."""
        return sum(self.topics.values())

    def __str__(self) -> str:
        lines = [f"reindexed {self.path}: {self.message_count} messages"]
        for f in self.files:
            extra = f" ({f.detail})" if f.detail else ""
            lines.append(f"  {f.name}: {f.status}, {f.messages} messages{extra}")
        lines += [f"  {name}: {count}" for name, count in self.topics.items()]
        if self.records:
            lines.append(f"  metadata records kept: {', '.join(self.records)}")
        return "\n".join(lines)


def _split_index(path: Path) -> tuple[int, str]:
    match = re.search(r"_(\d+)\.mcap$", path.name)
    return (int(match.group(1)) if match else -1, path.name)


class _State:
    """Topics, custom data and records gathered across the bag's files."""

    def __init__(self) -> None:
        self.summary = BagSummary()
        self.topics: dict[str, TopicRecord] = {}
        self.records: dict[str, dict[str, str]] = {}

    def topic(self, channel: Channel, msgtype: str) -> TopicRecord:
        if channel.topic not in self.topics:
            text = channel.metadata.get("offered_qos_profiles", "")
            qos = yaml.safe_load(text) if text else []
            digest = channel.metadata.get("topic_type_hash") or (
                schema.type_hash(msgtype) if schema.is_known(msgtype) else "")
            record = TopicRecord(channel.topic, msgtype, list(qos or []), digest,
                                 channel.message_encoding)
            self.topics[channel.topic] = record
            self.summary.topics.append(record)
        return self.topics[channel.topic]

    def record(self, name: str, data: dict[str, str]) -> None:
        if name == "rosbag2":
            try:
                doc = yaml.safe_load(data.get("serialized_metadata", "")) or {}
                self.summary.custom_data.update(doc.get("custom_data") or {})
            except yaml.YAMLError:
                pass  # a damaged rosbag2 record carries nothing we cannot rebuild
        elif name == CUSTOM_DATA_RECORD:
            self.summary.custom_data.update(data)
        else:
            self.records[name] = dict(data)


def _index_complete(file: Path, state: _State) -> FileReport:
    """Account for a file that has its summary, straight from the summary."""
    with file.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise BagError(f"{file}: no statistics in the summary")
        stats = summary.statistics
        for cid, channel in summary.channels.items():
            msgtype = summary.schemas[channel.schema_id].name
            state.topic(channel, msgtype).count += stats.channel_message_counts.get(cid, 0)
        for record in reader.iter_metadata():
            state.record(record.name, record.metadata)
    rec = FileRecord(file.name, stats.message_start_time, stats.message_end_time,
                     stats.message_count)
    state.summary.files.append(rec)
    return FileReport(file.name, "complete", stats.message_count)


def _recover(file: Path, state: _State, keep_original: bool) -> FileReport:
    """Copy every complete record of a damaged file into a fresh, finished MCAP file."""
    tmp = file.with_name(file.name + ".reindex.tmp")
    tmp.unlink(missing_ok=True)
    out = McapFile(tmp, compression="zstd", flush_interval=float("inf"))
    rec = FileRecord(file.name)
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[int, TopicRecord]] = {}
    stopped = "reached the end cleanly"
    with file.open("rb") as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.id not in channels:
                    src = schemas[record.schema_id]
                    topic = state.topic(record, src.name)
                    sid = out.add_schema(src.name, src.data, src.encoding)
                    channels[record.id] = (out.add_channel(record.topic, sid, record.metadata,
                                                           record.message_encoding), topic)
                elif isinstance(record, Message):
                    cid, topic = channels[record.channel_id]
                    out.add_message(cid, record.log_time, record.data, record.publish_time)
                    rec.add(record.log_time)
                    topic.count += 1
                elif isinstance(record, Metadata):
                    state.record(record.name, record.metadata)
                    if record.name != "rosbag2":
                        out.add_metadata(record.name, record.metadata)
                elif isinstance(record, (DataEnd, Footer)):
                    break
        except Exception as exc:  # any damage ends the data: keep what came before it
            stopped = f"stopped at the first incomplete or corrupt record ({type(exc).__name__})"
    state.summary.files.append(rec)
    out.close(None)
    if keep_original:
        backup = file.with_name(file.name + ".orig")
        if not backup.exists():  # a second reindex must not overwrite the first original
            file.rename(backup)
    tmp.replace(file)
    return FileReport(file.name, "recovered", rec.count, stopped)


def reindex(path: str | Path, *, keep_original: bool = True) -> ReindexReport:
    """Make ``path`` a complete bag again and return what was recovered.

    Every ``*.mcap`` in the directory is used, in split order. Complete files are
    indexed from their summary; damaged ones are rewritten from their complete
    records. metadata.yaml is then written from the result (the old one, if any,
    is replaced), with custom_data and the MCAP metadata records (run
    parameters) carried over.
    """
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f"{directory}: no such bag directory")
    files = sorted(directory.glob("*.mcap"), key=_split_index)
    if not files:
        raise BagError(f"{directory}: no .mcap files to reindex")
    state = _State()
    report = ReindexReport(directory)
    for file in files:
        try:
            check_file(file, directory)
        except BagError:
            with file.open("rb") as fh:
                if fh.read(8) != b"\x89MCAP0\r\n":
                    report.files.append(FileReport(file.name, "unreadable", 0, "not MCAP"))
                    continue
            report.files.append(_recover(file, state, keep_original))
        else:
            report.files.append(_index_complete(file, state))
    if not state.summary.files:
        raise BagError(f"{directory}: none of the .mcap files is readable MCAP")
    state.summary.write(directory)
    report.topics = {t.name: t.count for t in state.summary.topics}
    report.records = sorted(state.records)
    return report
