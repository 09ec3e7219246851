"""A small filesystem of its own, to fill: what the full-disk tests run on."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest


@pytest.fixture
def small_disk(tmp_path: Path):
    """A 2 MB filesystem of its own (tmpfs; else a loop-mounted ext2 image); unmounted after.

    None if this machine allows neither (then the test fills a file size limit instead).
    """
    mnt = tmp_path / "small"
    mnt.mkdir()
    attempts = [["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)]]
    image = tmp_path / "small.img"
    attempts.append(["sh", "-c", f"truncate -s 2M {image} && mkfs.ext2 -q -F {image} && "
                     f"mount -o loop {image} {mnt}"])
    mounted = False
    for cmd in attempts:
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode == 0:
            mounted = True
            break
    yield mnt if mounted else None
    if mounted:
        subprocess.run(["umount", "-l", str(mnt)], check=False)
