"""One progress line on stderr: redrawn in place (``\\r``) on a terminal, else a plain line
every few seconds, so a log file or a CI console gets a readable history, not one huge line.
Off a terminal a line is printed only when it has news (never a copy of the one before), and
the newest state is printed at the end if it was not yet (a run shorter than the interval
still says how far it got)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressLine:
    """``show(text)`` as often as you like; ``end()`` once (clears or finishes the line)."""

    def __init__(self, stream: TextIO | None = None, every_s: float | None = None,
                 tty: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty()) if tty is None else tty
        # a terminal redraws cheaply; a file gets one line every few seconds
        self.every_s = every_s if every_s is not None else (0.1 if self.tty else 5.0)
        self._last = -float("inf")
        self._shown = False
        self._pending = ""
        self._printed = ""  # off a terminal: the newest line printed

    def show(self, text: str, force: bool = False) -> None:
        self._pending = text
        now = time.monotonic()
        if not force and now - self._last < self.every_s:
            return
        if self.tty:
            print(f"\r{text}\x1b[K", end="", file=self.stream, flush=True)
        elif not self._plain(text):
            return  # no news: wait for a line that has some
        self._last = now
        self._shown = True

    def _plain(self, text: str) -> bool:
        """Print ``text`` as a line unless it is the one printed last; True if printed."""
        line = text.strip()
        if not line or line == self._printed:
            return False
        print(line, file=self.stream, flush=True)
        self._printed = line
        return True

    def end(self, final: str | None = None) -> None:
        """Terminal: erase the line (or leave ``final``); file: print ``final`` if given."""
        if self.tty and self._shown:
            print("\r\x1b[K", end="", file=self.stream, flush=True)
        elif not self.tty and final is None:
            self._plain(self._pending)
        if final is not None:
            print(final.strip(), file=self.stream, flush=True)
