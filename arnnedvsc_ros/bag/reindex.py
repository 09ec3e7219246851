"""Rebuild a crashed or damaged bag: keep every intact record, rewrite valid MCAP, metadata.yaml.

A SIGKILLed recorder leaves ``DIR_<n>.mcap`` without summary or footer and no
metadata.yaml; a flipped byte leaves a chunk whose CRC does not match. The files are
walked record by record (:mod:`~arnnedvsc_ros.bag.chunks` checks each chunk); a damaged
chunk is skipped and reported with its message counts (from the message indexes that
follow it), and the walk goes on past it. It stops only where the record framing itself is
broken (or at the incomplete tail of a killed recording), unless the file's intact summary
says where the next chunk starts.

Intact files with a ``rosbag2`` record are only indexed, never rewritten. The others are
rewritten to ``<file>.reindex.tmp``, each with the ``rosbag2`` metadata record a Jazzy
``ros2 bag reindex`` reads back (ros_distro, custom_data, ...); only when every one is
complete are they moved into place (originals kept as ``<file>.orig`` unless asked not
to). On a full disk nothing is moved: the originals stay untouched, no temporary file is
left, and the error says so in one line.
"""

from __future__ import annotations

import errno
import os
import re
import struct
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema

from arnnedvsc_ros.bag import folder, schema
from arnnedvsc_ros.bag.chunks import (
    CHUNK,
    MAGIC,
    MESSAGE_INDEX,
    ChunkError,
    DamagedChunk,
    describe_counts,
    parse_chunk,
    verify_chunks,
)
from arnnedvsc_ros.bag.errors import BagError
from arnnedvsc_ros.bag.mcap_records import (
    DATA_END,
    FOOTER,
    KNOWN_OPCODES,
    chunk_records,
    parse_record,
)
from arnnedvsc_ros.bag.mcapfile import McapFile
from arnnedvsc_ros.bag.metadata import BagSummary, FileRecord, TopicRecord
from arnnedvsc_ros.bag.reader import check_file
from arnnedvsc_ros.bag.reindex_report import FileReport, ReindexReport
from arnnedvsc_ros.bag.writer import CUSTOM_DATA_RECORD, RESERVE_NAME

if TYPE_CHECKING:
    from mcap.summary import Summary

ROSBAG2_RECORD = "rosbag2"
REPAIRED_KEY = "arnnedvsc.repaired"  # custom_data: what reindex had to skip
_DISK_FULL = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}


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
            try:
                text = channel.metadata.get("offered_qos_profiles", "")
                qos = yaml.safe_load(text) if text else []
            except yaml.YAMLError:
                qos = []  # damaged QoS text: the topic is still worth keeping
            digest = channel.metadata.get("topic_type_hash") or (
                schema.type_hash(msgtype) if schema.is_known(msgtype) else "")
            record = TopicRecord(channel.topic, msgtype, list(qos or []), digest,
                                 channel.message_encoding)
            self.topics[channel.topic] = record
            self.summary.topics.append(record)
        return self.topics[channel.topic]

    def record(self, name: str, data: dict[str, str]) -> None:
        if name == ROSBAG2_RECORD:
            try:
                doc = yaml.safe_load(data.get("serialized_metadata", "")) or {}
                self.summary.custom_data.update(doc.get("custom_data") or {})
            except (yaml.YAMLError, AttributeError, TypeError, ValueError):
                pass  # a damaged rosbag2 record carries nothing we cannot rebuild
        elif name == CUSTOM_DATA_RECORD:
            self.summary.custom_data.update(data)
        else:
            self.records[name] = dict(data)


def _index_complete(file: Path, state: _State) -> FileReport:
    """Account for a file that has its summary, straight from the summary."""
    with folder.open_regular(file) as fh:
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


def _needs_rewrite(file: Path) -> tuple[bool, Summary | None, str]:
    """(rewrite?, the trusted summary or None, why) for a file that passed check_file."""
    with folder.open_regular(file) as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            return True, None, "no statistics in the summary"
        damaged = verify_chunks(fh, summary)
        if damaged:
            return True, summary, f"{len(damaged)} damaged chunk(s)"
        if ROSBAG2_RECORD not in {m.name for m in summary.metadata_indexes}:
            return True, summary, f"no {ROSBAG2_RECORD} metadata record"
        try:
            for _ in reader.iter_metadata():
                pass
        except Exception:  # a flipped byte in a record: the rewrite drops just that one
            return True, summary, "a damaged metadata record"
    return False, summary, ""


class _Rewrite:
    """One damaged file being copied, record by record, into ``<file>.reindex.tmp``."""

    def __init__(self, file: Path, state: _State, summary: Summary | None) -> None:
        self.file, self.state = file, state
        self.tmp = file.with_name(file.name + ".reindex.tmp")
        self.tmp.unlink(missing_ok=True)
        self.out: McapFile | None = None
        try:
            self.out = McapFile(self.tmp, compression="zstd", flush_interval=float("inf"))
        except BaseException:  # even the header did not fit: leave no empty file behind
            self.tmp.unlink(missing_ok=True)
            raise
        self.rec = FileRecord(file.name)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.written: dict[int, tuple[int, TopicRecord]] = {}
        self.damaged: list[DamagedChunk] = []
        self.orphans = 0  # messages whose channel was defined in a damaged chunk
        self.last_damaged = False  # the message indexes that follow count its messages
        self.gaps: list[str] = []  # byte ranges lost to damaged record framing
        self.next_chunks: list[int] = []
        if summary is not None:  # intact summary: channels known, and where chunks start
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
            self.next_chunks = sorted(ci.chunk_start_offset for ci in summary.chunk_indexes)

    def keep(self, record: object) -> None:
        assert self.out is not None
        if isinstance(record, Schema):
            self.schemas[record.id] = record
        elif isinstance(record, Channel):
            self.channels.setdefault(record.id, record)
        elif isinstance(record, Message):
            target = self._channel(record.channel_id)
            if target is None:
                self.orphans += 1
                return
            cid, topic = target
            self.out.add_message(cid, record.log_time, record.data, record.publish_time)
            self.rec.add(record.log_time)
            topic.count += 1
        elif isinstance(record, Metadata):
            self.state.record(record.name, record.metadata)
            if record.name != ROSBAG2_RECORD:  # rewritten at close with the new totals
                self.out.add_metadata(record.name, record.metadata)

    def _channel(self, src: int) -> tuple[int, TopicRecord] | None:
        assert self.out is not None
        if src not in self.written:
            channel = self.channels.get(src)
            if channel is None or channel.schema_id not in self.schemas:
                return None
            sch = self.schemas[channel.schema_id]
            sid = self.out.add_schema(sch.name, sch.data, sch.encoding)
            self.written[src] = (self.out.add_channel(channel.topic, sid, channel.metadata,
                                                      channel.message_encoding),
                                 self.state.topic(channel, sch.name))
        return self.written[src]

    def run(self) -> FileReport:
        """Walk the file; returns the report (the tmp file stays open until :meth:`finish`)."""
        stopped = "reached the end cleanly"
        with folder.open_regular(self.file) as fh:
            size = os.fstat(fh.fileno()).st_size
            pos, number = len(MAGIC), 0
            while pos + 9 <= size:
                fh.seek(pos)
                opcode, length = struct.unpack("<BQ", fh.read(9))
                end = pos + 9 + length
                if opcode not in KNOWN_OPCODES or end > size:
                    jump = next((o for o in self.next_chunks if o > pos), None)
                    if jump is not None:
                        self.gaps.append(f"bytes {pos}-{jump} of {self.file.name} (damaged "
                                         "record framing; resumed at the next chunk)")
                        pos = jump
                        continue
                    if opcode in KNOWN_OPCODES:  # what a killed recorder leaves
                        stopped = f"stopped at byte {pos}: incomplete last record"
                    else:
                        stopped = f"stopped at byte {pos}: damaged record framing"
                        self.gaps.append(f"bytes {pos}-{size} of {self.file.name} (damaged "
                                         "record framing)")
                    break
                if opcode in (DATA_END, FOOTER):
                    break
                body = fh.read(length)
                if opcode == CHUNK:
                    number += 1
                    self._chunk(pos, number, bytes([opcode]) + struct.pack("<Q", length) + body)
                elif opcode == MESSAGE_INDEX and self.last_damaged:
                    if len(body) >= 6:
                        cid, nbytes = struct.unpack_from("<HI", body)
                        self.damaged[-1].messages[cid] = nbytes // 16
                else:
                    try:
                        rec = parse_record(opcode, body)
                    except Exception:  # a damaged record outside any chunk: drop just it
                        rec = None
                    if rec is not None:
                        self.keep(rec)
                pos = end
        self.state.summary.files.append(self.rec)
        report = FileReport(self.file.name, "recovered", self.rec.count, stopped)
        topics = {cid: c.topic for cid, c in self.channels.items()}
        report.skipped = [f"damaged {d.where()}: {describe_counts(d, topics)} lost"
                          for d in self.damaged]
        report.skipped += self.gaps
        if self.orphans:
            report.skipped.append(f"{self.orphans} messages whose channel was defined in a "
                                  "damaged chunk")
        return report

    def _chunk(self, pos: int, number: int, raw: bytes) -> None:
        try:
            records = chunk_records(parse_chunk(raw))
        except ChunkError as exc:
            self.damaged.append(DamagedChunk(self.file.name, number, 0, pos, str(exc)))
            self.last_damaged = True
            return
        self.last_damaged = False
        for record in records:
            self.keep(record)

    def finish(self, rosbag2_metadata: str) -> None:
        """Write the summary with the ``rosbag2`` record (the whole bag's metadata)."""
        assert self.out is not None
        self.out.close(rosbag2_metadata)

    def discard(self) -> None:
        """Drop the temporary file (after an error): the original is untouched."""
        if self.out is not None:
            self.out.abandon()
        self.tmp.unlink(missing_ok=True)

    def commit(self, keep_original: bool) -> None:
        """Move the rewritten file into place (renames only: no disk space needed)."""
        if keep_original:
            backup = self.file.with_name(self.file.name + ".orig")
            if not backup.exists():  # a second reindex must not overwrite the first original
                self.file.rename(backup)
        self.tmp.replace(self.file)


def _classify(file: Path, directory: Path) -> tuple[str, Summary | None, str]:
    """("complete" | "rewrite" | "unreadable", trusted summary, why) of one storage file."""
    try:
        check_file(file, directory)
    except BagError as exc:
        with folder.open_regular(file) as fh:
            if fh.read(len(MAGIC)) != MAGIC:
                return "unreadable", None, "not MCAP"
        return "rewrite", None, str(exc)
    try:
        rewrite, summary, why = _needs_rewrite(file)
    except Exception as exc:  # the summary parsed once but its contents do not add up
        return "rewrite", None, f"unusable summary ({type(exc).__name__})"
    return ("rewrite" if rewrite else "complete"), summary, why


def reindex(path: str | Path, *, keep_original: bool = True) -> ReindexReport:
    """Make ``path`` a complete bag again and return what was recovered.

    Every ``*.mcap`` in the directory is used, in split order. Intact files are indexed
    from their summary; damaged ones are rewritten from their intact records. metadata.yaml
    is then written from the result (the old one, if any, is replaced), with custom_data
    and the MCAP metadata records (run parameters) carried over. A full disk is a BagError
    that leaves the bag as it was.
    """
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f"{directory}: no such bag directory")
    # a symlink out of the folder or a FIFO is refused here, before anything opens it
    files = sorted((folder.storage_file(directory, f.name) for f in directory.glob("*.mcap")),
                   key=_split_index)
    if not files:
        raise BagError(f"{directory}: no .mcap files to reindex")
    # a killed recorder's disk reserve: never part of the bag, and its space helps here
    (directory / RESERVE_NAME).unlink(missing_ok=True)
    state = _State()
    report = ReindexReport(directory)
    rewrites: list[_Rewrite] = []
    try:
        for file in files:
            kind, summary, _why = _classify(file, directory)
            if kind == "unreadable":
                report.files.append(FileReport(file.name, "unreadable", 0, "not MCAP"))
            elif kind == "complete":
                report.files.append(_index_complete(file, state))
            else:
                job = _Rewrite(file, state, summary)
                rewrites.append(job)
                report.files.append(job.run())
        if not state.summary.files:
            raise BagError(f"{directory}: none of the .mcap files is readable MCAP")
        losses = [f"{f.name}: {s}" for f in report.files for s in f.skipped]
        if losses:  # the repaired bag says what it lost, so a later analysis can say it too
            state.summary.custom_data[REPAIRED_KEY] = "; ".join(losses)
        text = state.summary.to_text()
        for job in rewrites:
            job.finish(text)
    except OSError as exc:
        for job in rewrites:
            job.discard()
        if exc.errno in _DISK_FULL:
            raise BagError(f"{directory}: {os.strerror(exc.errno).lower()} while rewriting "
                           "the damaged files; nothing was changed (the originals are "
                           "untouched); free some space and run reindex again") from None
        raise BagError(f"{directory}: cannot rewrite the damaged files ({exc}); nothing was "
                       "changed") from None
    except BaseException:
        for job in rewrites:
            job.discard()
        raise
    for job in rewrites:
        job.commit(keep_original)
    try:
        state.summary.write(directory)
    except OSError as exc:
        raise BagError(f"{directory}: the files are repaired but metadata.yaml could not be "
                       f"written ({exc.strerror or exc}); free some space and run reindex "
                       "again") from None
    report.topics = {t.name: t.count for t in state.summary.topics}
    report.records = sorted(state.records)
    return report
