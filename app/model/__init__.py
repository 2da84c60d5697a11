"""The pure model: volume, labels, LUT and LUT files, camera, render settings, viewer state, slices.

No GL, no window: everything here is plain numpy and dataclasses, tested without a context.
"""
