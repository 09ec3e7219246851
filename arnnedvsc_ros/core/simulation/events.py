"""Safety events of a run, from its per-sample flags: when the robot was not under control.

One definition for ``arnnedvsc run``'s summary and ``arnnedvsc analyze``'s report (both
have the same per-sample flags: which samples the controller answered, which answers were
held or zeroed). An event is a run of consecutive flagged samples:

* ``unanswered``: states with no answer from the controller (lost or dropped messages);
* ``held``: the controller had no usable input and repeated its last voltage;
* ``zeroed``: the same past ``controller.input_timeout``: it sent 0 V;
* ``command_timeout``: the motor driver applied 0 V because no command came for
  ``plant.command_timeout``. The plant lists the samples of each (its ``command_timeout_spans``
  diagnostic); the timeout runs on wall time, so a stalled plant times out on a sample the
  controller did answer. Without that list (an offline run, an older bag) it is derived: an
  unanswered stretch longer than the timeout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KINDS = ("unanswered", "held", "zeroed", "command_timeout")


@dataclass(frozen=True)
class SafetyEvent:
    kind: str
    t: float  # start [s]
    duration_s: float
    samples: int

    def text(self) -> str:
        return f"{self.kind} at t = {self.t:.3f} s for {self.duration_s * 1e3:.1f} ms " \
               f"({self.samples} samples)"

    def as_dict(self) -> dict:
        # to the nanosecond (the stamps' resolution): k h and (stamp - epoch) / 1e9 agree
        return {"kind": self.kind, "t": round(self.t, 9),
                "duration_s": round(self.duration_s, 9), "samples": self.samples}


def stretches(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last + 1) index of each run of True in ``flags``."""
    f = np.concatenate([[False], np.asarray(flags, bool), [False]])
    edges = np.flatnonzero(f[1:] != f[:-1])
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


def _of(kind: str, t: np.ndarray, flags: np.ndarray, h: float) -> list[SafetyEvent]:
    return [SafetyEvent(kind, float(t[a]), (b - a) * h, b - a) for a, b in stretches(flags)]


def format_spans(spans: list[list[int]], k_now: int) -> str:
    """``first:end`` sample pairs, space-separated (an open span ends at ``k_now``)."""
    return " ".join(f"{a}:{b if b >= 0 else k_now}" for a, b in spans)


def parse_spans(text: str | None) -> list[tuple[int, int]] | None:
    """The pairs of :func:`format_spans`; None if ``text`` is absent or unreadable."""
    if text is None:
        return None
    try:
        pairs = [tuple(int(x) for x in item.split(":")) for item in text.split()]
    except ValueError:
        return None
    if any(len(p) != 2 for p in pairs):
        return None
    return [(a, max(b, a + 1)) for a, b in pairs]


def safety_events(t: np.ndarray, h: float, answered: np.ndarray, held: np.ndarray,
                  u: np.ndarray, command_timeout: float | None = None,
                  timeout_spans: list[tuple[int, int]] | None = None) -> list[SafetyEvent]:
    """Every safety event of a run on the sample grid ``t`` (period ``h``), in time order.

    ``answered``: the controller's answer to sample k exists; ``held``: that answer was a
    held or zeroed one; ``u``: the answers (N x 2, a zeroed answer is 0 V).
    ``timeout_spans``: the plant's own [first, end) samples of each 0 V stretch (sample k
    at t = k h: ``t`` counts from the plant's epoch); without them, with
    ``command_timeout``, they are derived from the unanswered ones."""
    answered = np.asarray(answered, bool)
    held = np.asarray(held, bool) & answered
    zero = held & np.all(np.asarray(u) == 0.0, axis=1)
    events = (_of("unanswered", t, ~answered, h) + _of("held", t, held & ~zero, h)
              + _of("zeroed", t, zero, h))
    if timeout_spans is not None:
        events += [SafetyEvent("command_timeout", a * h, (b - a) * h, b - a)
                   for a, b in timeout_spans]
    elif command_timeout is not None:
        n = int(np.floor(command_timeout / h + 1e-9))
        for a, b in stretches(~answered):
            if b - a > n:
                events.append(SafetyEvent("command_timeout", float(t[a + n]), (b - a - n) * h,
                                          b - a - n))
    return sorted(events, key=lambda e: (e.t, KINDS.index(e.kind)))


SEVERITY = ("command_timeout", "zeroed", "held", "unanswered")  # the order they are listed in


def summary_lines(events: list[SafetyEvent], limit: int = 5) -> list[str]:
    """One line per event, the worst kinds first (0 V before a lost sample), at most ``limit``
    of each kind (the longest, in time order), then how many more of that kind."""
    lines = []
    for kind in SEVERITY:
        of_kind = [e for e in events if e.kind == kind]
        longest = sorted(of_kind, key=lambda e: -e.duration_s)[:limit]
        lines += [e.text() for e in sorted(longest, key=lambda e: e.t)]
        if len(of_kind) > limit:
            lines.append(f"... and {len(of_kind) - limit} more {kind}")
    return lines
