"""Argument checks shared by the actions: numbers from the UI or a test, or one TagcastError line.
(A section of the panel's actions: :mod:`tagcast.viewer.actions`.)"""

from __future__ import annotations

import math

from tagcast.errors import TagcastError


def finite(name: str, value) -> float:
    """``value`` as a finite float, or TagcastError naming the argument."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise TagcastError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise TagcastError(f"{name}: expected a finite number, got {value!r}")
    return v


def floats(name: str, values) -> tuple[float, ...]:
    try:
        return tuple(finite(name, c) for c in values)
    except TypeError:
        raise TagcastError(f"{name}: expected a sequence of numbers, got {values!r}") from None
