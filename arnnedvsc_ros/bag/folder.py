"""A bag is its folder: the storage files a reader may open, and only those.

rosbag2 resolves ``relative_file_paths`` against the bag folder. A bag handed over by
someone else could name ``../../secret.mcap``, an absolute path, or hold a ``.mcap`` that is
a symlink to a file elsewhere; every reader here asks :func:`storage_file` first, which
refuses such an entry in one line naming it (unless the user allowed it with
``--allow-outside``: :func:`allow_outside`). A FIFO or a device is refused always, from its
``stat`` alone, so it is never opened (a FIFO would block the reader forever).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

from arnnedvsc_ros.bag.errors import BagError

_ALLOW_OUTSIDE = False  # set once by a command given --allow-outside


def allow_outside(allowed: bool = True) -> None:
    """Let this process read storage files outside their bag folder (``--allow-outside``)."""
    global _ALLOW_OUTSIDE
    _ALLOW_OUTSIDE = bool(allowed)


def entries(info: dict[str, Any], where: Path) -> list[str]:
    """``relative_file_paths`` of a metadata mapping, each checked to be a plain string."""
    raw = info.get("relative_file_paths")
    if not isinstance(raw, list):
        raise BagError(f"{where}: relative_file_paths must be a list of file names, not "
                       f"{type(raw).__name__}; run `arnnedvsc bag reindex {where.parent}`")
    for i, rel in enumerate(raw):
        if not isinstance(rel, str) or not rel or "\0" in rel:
            shown = repr(rel)
            shown = shown if len(shown) <= 60 else shown[:57] + "..."
            raise BagError(f"{where}: relative_file_paths[{i}] must be a file name (a "
                           f"string), not {type(rel).__name__} {shown}")
    return list(raw)


def storage_file(directory: Path, rel: str) -> Path:
    """``directory/rel`` if it is a regular file inside ``directory``; else BagError.

    Inside means: not absolute, no ``..`` that leaves the folder, and (after resolving
    symlinks) still under the folder. A missing file is left to the caller's own message.
    """
    path = directory / rel
    if not _ALLOW_OUTSIDE:
        root = directory.resolve()
        target = path.resolve()
        if Path(rel).is_absolute() or (target != root and root not in target.parents):
            how = "is a symlink to" if path.is_symlink() else "resolves to"
            raise BagError(f"{directory}: storage file {rel!r} {how} {target}, outside the "
                           "bag folder; refused (pass --allow-outside to read it anyway)")
    try:
        mode = path.stat().st_mode  # follows a symlink; never opens the file
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise BagError(f"{path}: cannot stat ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a directory" if stat.S_ISDIR(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
        raise BagError(f"{directory}: storage file {rel!r} is {kind}; only regular files "
                       "are read")
    return path


def storage_files(directory: Path, info: dict[str, Any]) -> list[Path]:
    """Every storage file metadata.yaml lists, each through :func:`storage_file`."""
    return [storage_file(directory, rel) for rel in entries(info, directory / "metadata.yaml")]


def open_regular(path: Path):
    """``path`` opened for binary reading without blocking on a FIFO swapped in since the
    check (O_NONBLOCK), refused unless it is a regular file."""
    fh = open(path, "rb", opener=lambda p, flags: os.open(p, flags | os.O_NONBLOCK))
    if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
        fh.close()
        raise BagError(f"{path}: not a regular file; only regular files are read")
    os.set_blocking(fh.fileno(), True)
    return fh
