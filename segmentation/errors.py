"""Exceptions raised by the segmentation backend (plain ``ValueError`` subclasses, no app import)."""

from __future__ import annotations


class SegmentationError(ValueError):
    """Bad input or parameters for the segmentation backend; ``str(err)`` is one line."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class Cancelled(SegmentationError):
    """The caller's ``cancel()`` returned True; raised between phases and inside long loops."""
