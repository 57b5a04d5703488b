"""The error of the message layer: a typed message whose values do not fit (wrong length, range,
name)."""

from __future__ import annotations


class MessageError(ValueError):
    """A mep message field holds a value that does not fit; the text names the field and the
    value."""
