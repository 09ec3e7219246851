"""The one exception the bag layer raises for anything wrong with a bag on disk."""

from __future__ import annotations


class BagError(Exception):
    """A bag is missing, incomplete or malformed; the message says what to do about it."""
