"""Errors raised by the bag layer. Messages are one sentence naming the offending path or value."""
from __future__ import annotations

__all__ = ['BagFormatError']


class BagFormatError(Exception):
    """A bag cannot be written or read as asked (missing path, foreign format, wrong topic or type)."""
