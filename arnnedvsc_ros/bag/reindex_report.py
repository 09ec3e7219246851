"""What :func:`~arnnedvsc_ros.bag.reindex.reindex` did: per file (complete, recovered or
unreadable, and the damaged chunks skipped), per topic, and the metadata records kept."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class FileReport:
    """What happened to one storage file."""

    name: str
    status: str  # "complete", "recovered" or "unreadable"
    messages: int = 0
    detail: str = ""
    skipped: list[str] = field(default_factory=list)  # damaged chunks, one line each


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
            lines += [f"    skipped {s}" for s in f.skipped]
        lines += [f"  {name}: {count}" for name, count in self.topics.items()]
        if self.records:
            lines.append(f"  metadata records kept: {', '.join(self.records)}")
        return "\n".join(lines)
