"""Room to finish a bag when the disk fills: a reserve file, and a writer that falls back on it.

A bag is only readable once its files have a summary and footer and the directory has
metadata.yaml, and all of that is written at the end. On a full disk there would be no
room left for it, so the recorder would lose the whole recording rather than its last
seconds. :class:`Reserve` holds a few hundred KiB (growing with the number of chunks, which
the summary indexes) in ``DIR/.reserve``, plus room for one whole chunk: the disk can fill
at the first byte of a chunk's write, and the rest of that write comes out of the reserve
too. :class:`GuardedFile`, on ENOSPC, deletes it, finishes the write it was doing, and
raises the ``full`` flag, so the writer can close the bag at once in the space that was
kept for it.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path

DISK_FULL = {errno.ENOSPC, errno.EDQUOT}
BASE_BYTES = 256 * 1024  # schemas, metadata records, rosbag2 record and metadata.yaml
PER_CHUNK_BYTES = 512  # one chunk index entry in the summary, with room to spare


class Reserve:
    """Disk space kept back in ``path`` (preallocated); released on the first ENOSPC.

    ``headroom``: bytes held on top of the summary's, for the largest single write the
    writer makes (a chunk).
    """

    def __init__(self, path: Path, headroom: int = 0) -> None:
        self.path = path
        self.size = 0
        self.headroom = headroom
        self.full: str | None = None  # why it was released (None: still held)
        self._fd: int | None = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.grow(BASE_BYTES + headroom)

    def grow(self, size: int) -> bool:
        """Hold at least ``size`` bytes; on a full disk release everything, return False."""
        if self._fd is None or size <= self.size:
            return self._fd is not None
        try:
            os.posix_fallocate(self._fd, 0, size)
        except OSError as exc:
            if exc.errno not in DISK_FULL:
                raise
            self.release(os.strerror(exc.errno))
            return False
        self.size = size
        return True

    def for_chunks(self, chunks: int) -> bool:
        """Grow with the summary the chunks written so far will need."""
        return self.grow(BASE_BYTES + PER_CHUNK_BYTES * chunks + self.headroom)

    def release(self, why: str) -> bool:
        """Give the space back (once); True if there was something to give."""
        if self._fd is None:
            return False
        self.full = why
        os.close(self._fd)
        self._fd = None
        self.path.unlink(missing_ok=True)
        return True

    def close(self) -> None:
        """The bag is finished: the reserve is not needed any more."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self.path.unlink(missing_ok=True)


class GuardedFile:
    """A write-only binary file (what the mcap writer needs) that uses ``reserve`` on ENOSPC.

    Unbuffered on purpose: a failed buffered write leaves an unknown part on disk, while
    here every byte handed over is either written or the error is raised with the
    position still exact.
    """

    def __init__(self, path: Path, reserve: Reserve) -> None:
        self.name = str(path)
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0
        self._reserve = reserve

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            try:
                done += os.write(self._fd, view[done:])
            except OSError as exc:
                # the first full disk: take the reserve and finish this write
                if exc.errno not in DISK_FULL or not self._reserve.release(
                        os.strerror(exc.errno)):
                    raise
        self._pos += done
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def fileno(self) -> int:
        return self._fd

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
