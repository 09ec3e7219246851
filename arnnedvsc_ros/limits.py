"""What one input may ask of the machine, checked before any work is done on it.

A preset, a spec, a ``--set`` value or a bag's recorded parameters is YAML from
someone; a few KB is what any real one is. :func:`check_yaml` refuses, from the parser's
event stream (which is iterative, so nesting costs no recursion), text over
:data:`MAX_YAML_BYTES`, more than :data:`MAX_KEYS` mapping keys, a sequence of more than
:data:`MAX_ITEMS` items, nesting deeper than :data:`MAX_DEPTH` and more than
:data:`MAX_ALIASES` aliases (an alias tree multiplies the work of everything that walks the
document). A sweep may ask for at most :data:`MAX_SEEDS` seeds and :data:`MAX_RUNS` runs;
local worker processes are capped to the cores this process may use (:func:`cap_workers`).
The limits are listed in README.md (Limits); every refusal is one line.
"""

from __future__ import annotations

import os
import sys

import yaml

MAX_YAML_BYTES = 256 * 1024  # the largest preset here is ~3 KB; a MiB takes the parser ~3 s
MAX_KEYS = 10_000
MAX_ITEMS = 100_000
MAX_DEPTH = 32
MAX_ALIASES = 1_000
MAX_SEEDS = 100_000
MAX_RUNS = 1_000_000
SHOWN_CHARS = 120  # of a value in an error or a log line (:func:`brief`)


class LimitError(ValueError):
    """An input asks for more than a limit allows; the message says which and how much."""


def check_yaml(text: str, what: str = "YAML", *, max_bytes: int = MAX_YAML_BYTES,
               max_keys: int = MAX_KEYS) -> None:
    """LimitError unless ``text`` stays within every YAML limit (before it is composed).

    ``max_bytes``, ``max_keys``: other bounds for a document of another kind (a bag's
    metadata.yaml lists every split file).
    """
    size = len(text.encode("utf-8", "surrogatepass")) if len(text) * 4 > max_bytes \
        else len(text)
    if size > max_bytes:
        raise LimitError(f"{what} of {size} bytes; at most {max_bytes} bytes "
                         f"({max_bytes >> 10} KiB)")
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the same events, faster
    stack: list[list[int]] = []  # per open container: [is_mapping, items]
    keys = aliases = 0
    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, yaml.NodeEvent) and stack:
            top = stack[-1]
            top[1] += 1
            if top[0]:
                keys += top[1] % 2  # every other node of a mapping is a key
                if keys > max_keys:
                    raise LimitError(f"{what} with more than {max_keys} keys")
            elif top[1] > MAX_ITEMS:
                raise LimitError(f"{what} with a list of more than {MAX_ITEMS} items")
        if isinstance(event, yaml.AliasEvent):
            aliases += 1
            if aliases > MAX_ALIASES:
                raise LimitError(f"{what} with more than {MAX_ALIASES} aliases")
        elif isinstance(event, yaml.CollectionStartEvent):
            stack.append([isinstance(event, yaml.MappingStartEvent), 0])
            if len(stack) > MAX_DEPTH:
                raise LimitError(f"{what} nested more than {MAX_DEPTH} levels deep")
        elif isinstance(event, yaml.CollectionEndEvent):
            stack.pop()


def brief(value: object, width: int = SHOWN_CHARS) -> str:
    """``repr(value)`` if short, else its type, length and first characters: what an error
    or a log line shows of a value (a client's 1 MB string must not become a 1 MB line)."""
    try:
        text = repr(value)
    except Exception:  # a value whose repr fails still gets a line
        text = f"<{type(value).__name__}>"
    if len(text) <= width:
        return text
    try:
        n = len(value)  # type: ignore[arg-type]
    except TypeError:
        n = None
    unit = "characters" if isinstance(value, str) else "bytes" if isinstance(
        value, bytes | bytearray) else "items"
    head = f"<{type(value).__name__}" + (f" of {n} {unit}" if n is not None else "") + ": "
    return head + text[:max(16, width - len(head) - 4)] + "...>"


def check_seeds(count: int) -> None:
    """LimitError for a sweep asking more than :data:`MAX_SEEDS` seeds."""
    if count > MAX_SEEDS:
        raise LimitError(f"{count} seeds; at most {MAX_SEEDS} per spec")


def check_runs(count: int) -> None:
    """LimitError for a sweep of more than :data:`MAX_RUNS` runs (before any is built)."""
    if count > MAX_RUNS:
        raise LimitError(f"{count} runs; at most {MAX_RUNS} per spec (split the spec)")


def machine_cores() -> int:
    """The cores this process may run on (its affinity, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def cap_workers(workers: int | None, option: str = "--workers", note=None) -> int:
    """``workers`` (None: all cores) capped to :func:`machine_cores`, saying so in one line."""
    cores = machine_cores()
    if workers is None:
        return cores
    if workers > cores:
        (note or _note)(f"{option} {workers} capped to {cores}: the cores this machine has")
        return cores
    return workers


def _note(text: str) -> None:
    print(f"arnnedvsc: note: {text}", file=sys.stderr)
