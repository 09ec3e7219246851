"""Checks every command makes before it starts any work: options and output paths.

Each check raises :class:`~arnnedvsc_ros.params.ParameterError` naming the option, the value
and what is allowed, which ``arnnedvsc`` prints as one line (no traceback). They run before
a simulation or a node starts, so a bad path never costs a run its results.
"""

from __future__ import annotations

import difflib
import os
import re
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from arnnedvsc_ros import params
from arnnedvsc_ros.params import ParameterError


def suggest(name: str, known: Iterable[str] = params.BY_NAME) -> str:
    """' (did you mean 'x'?)' for the closest known parameter names, or ''."""
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    if not close:
        return ""
    return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"


def with_duration(overrides: Mapping[str, Any], duration: float | None) -> dict[str, Any]:
    """``--duration`` as the ``sim.duration`` override, so the schema checks it like any value."""
    out = dict(overrides)
    if duration is not None:
        p = params.BY_NAME["sim.duration"]
        try:
            out["sim.duration"] = p.check(duration)
        except ParameterError:
            # the schema's 0 (run until stopped) is for ros2 launch; a command needs a length
            raise ParameterError("--duration", duration, f"must lie in (0, {p.hi:g}] s (a "
                                 "command's run has an end; 0 'until stopped' is for ros2 "
                                 "launch)") from None
    return out


_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def check_namespace(ns: str | None, option: str = "--namespace") -> None:
    """A ROS namespace: tokens of letters, digits and '_' (not first a digit), no '__', split
    by '/' (rcl refuses anything else, and each node would die of it with a traceback)."""
    if ns is None:
        return
    tokens = ns.strip("/").split("/")
    if not ns.strip("/") or any(not _TOKEN.fullmatch(t) or "__" in t for t in tokens):
        raise ParameterError(option, ns, "must be a ROS namespace: names of letters, digits "
                             "and single '_' (not starting with a digit), split by '/', "
                             "e.g. robot1 or fleet/robot_2")


def check_steps(values: Mapping[str, Any], name: str = "sim.duration") -> None:
    """A run needs at least two samples (one period) for its metrics to mean anything;
    ``name``: where the duration came from (``--duration`` or the parameter)."""
    h, d = values["sample_time"], values["sim.duration"]
    if d < 2 * h - 1e-12:
        raise ParameterError(name, d, f"must be at least two samples: >= {2 * h:g} s "
                             f"(sample_time = {h:g} s)")


def _probe_writable(directory: Path) -> str | None:
    """Why files cannot be created in the existing ``directory``, or None if they can.

    A real probe (a file created and removed): permission bits say nothing for root, and
    neither do they for a read-only mount."""
    try:
        fd, name = tempfile.mkstemp(prefix=".arnnedvsc_probe_", dir=directory)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    os.unlink(name)
    return None


def _existing_ancestor(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def check_out_dir(path: str | Path | None, option: str = "--out") -> None:
    """``path`` is, or can be created as, a directory whose files can be written."""
    if path is None:
        return
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ParameterError(option, str(path), "is an existing file; give a directory "
                             "(existing or new)")
    base = _existing_ancestor(p)
    if not base.is_dir():
        raise ParameterError(option, str(path), f"cannot be created: {base} is a file")
    why = _probe_writable(base)
    if why is not None:
        raise ParameterError(option, str(path), f"cannot write in {base}: {why}")


def check_out_file(path: str | Path | None, option: str) -> None:
    """``path`` is, or can be created as, a file (its folder is created if need be)."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise ParameterError(option, str(path), "is a directory; give a file name")
    check_out_dir(p.parent, option)


def check_new_bag(path: str | Path | None, option: str = "--bag") -> None:
    """``path`` does not exist yet and its parent (or the nearest existing one) is writable."""
    if path is None:
        return
    p = Path(path)
    if p.exists():
        what = "a bag directory" if (p / "metadata.yaml").exists() or any(p.glob("*.mcap")) \
            else ("a directory" if p.is_dir() else "a file")
        raise ParameterError(option, str(path), f"exists already ({what}); a bag is written "
                             "into a new directory: choose one that does not exist")
    base = _existing_ancestor(p.parent)
    if not base.is_dir():
        raise ParameterError(option, str(path), f"cannot be created: {base} is a file")
    why = _probe_writable(base)
    if why is not None:
        raise ParameterError(option, str(path), f"cannot write in {base}: {why}")
