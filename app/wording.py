"""Words for counts in what tagcast prints: ``count(1, "voxel")`` is "1 voxel", ``count(3,
"voxel")`` "3 voxels".  One helper, so every command's lines read the same way (the bottom
layer: it imports nothing of tagcast)."""

from __future__ import annotations


def noun(n, singular: str, plural: str | None = None) -> str:
    """``singular`` when ``n`` is exactly 1, else ``plural`` (default ``singular + "s"``)."""
    return singular if n == 1 else (plural if plural is not None else singular + "s")


def count(n, singular: str, plural: str | None = None, *, spec: str = "") -> str:
    """``"N thing"`` / ``"N things"``; ``spec`` formats the number (``"9d"`` for a column,
    ``","`` for thousands)."""
    return f"{n:{spec}} {noun(n, singular, plural)}"
