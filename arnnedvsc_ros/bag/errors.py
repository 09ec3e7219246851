"""The exception the bag layer raises for anything wrong with a bag on disk, and its warning."""

from __future__ import annotations


class BagError(Exception):
    """A bag is missing, incomplete or malformed; the message says what to do about it."""


class BagWarning(UserWarning):
    """Part of a bag was skipped (damaged chunks, odd messages); the rest was read."""
