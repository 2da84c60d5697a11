"""Type checks for the Python API's arguments: a wrong type (``focus=5``, ``size=("a", "b")``,
``spacing=2.0``, ``azimuth="left"`` …) becomes a one-line :class:`~tagcast.errors.TagcastError`
naming the argument and what it takes, instead of a bare ``TypeError`` from deep inside — and
values that would be silently misread (``focus="12"`` taken character by character,
``focus=[1.5]`` truncated to label 1) are refused.  No GL, no I/O."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping

import numpy as np

from tagcast.errors import TagcastError


def _is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _is_real(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def _show(x) -> str:
    text = repr(x)
    return text if len(text) <= 40 else text[:37] + "..."


def check_path(path, what: str) -> None:
    """A file name (str or os.PathLike)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TagcastError(f"{what}: expected a file name (str or Path), got {type(path).__name__} "
                           f"{_show(path)}")


def check_load_labels(like) -> None:
    """``like=`` is a loaded Volume or None."""
    from tagcast.model.volume import Volume

    if like is not None and not isinstance(like, Volume):
        raise TagcastError(f"load_labels: like= must be a Volume from tagcast.load_volume (or None), "
                           f"got {type(like).__name__} {_show(like)}")


def check_load_lut(values):
    """``values=`` is None, a LabelVolume or label values (integers); returned as given."""
    from tagcast.model.labels import LabelVolume

    if values is None or isinstance(values, LabelVolume):
        return values
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise TagcastError(f"load_lut: values= must be label values (a list of integers) or a "
                           f"LabelVolume, got {_show(values)}")
    items = list(np.asarray(values).ravel()) if isinstance(values, np.ndarray) else list(values)
    bad = [v for v in items if not _is_int(v)]
    if bad:
        raise TagcastError(f"load_lut: values= must be integers (label values); {_show(bad[0])} is not")
    return [int(v) for v in items]


def _objects(items, what: str):
    """Label values or object names, as a list; a bare value or string is refused."""
    if items is None:
        return None
    if isinstance(items, (str, bytes)) or _is_real(items) or not isinstance(items, Iterable) \
            or isinstance(items, Mapping):
        hint = f"[{items!r}]" if isinstance(items, (str, int, np.integer)) else "[5, 7]"
        raise TagcastError(f"{what}={_show(items)}: expected a list of label values or object names, "
                           f"e.g. {what}={hint}")
    out = list(items)
    for item in out:
        if isinstance(item, str):
            continue
        if not _is_int(item):
            raise TagcastError(f"{what}: {_show(item)} is neither a label value (an integer) nor an "
                               "object name")
    return out


def _number(x, what: str, *, positive: bool = False):
    if x is None:
        return
    if not _is_real(x) or not math.isfinite(float(x)) or (positive and float(x) <= 0):
        kind = "a positive number" if positive else "a number"
        raise TagcastError(f"{what}={_show(x)}: expected {kind}"
                           + (" (degrees)" if what in ("azimuth", "elevation") else ""))


def _size(size):
    if isinstance(size, (str, bytes)) or not isinstance(size, Iterable):
        raise TagcastError(f"size={_show(size)}: expected (width, height) in pixels, e.g. size=(512, 512)")
    items = list(size)
    if len(items) != 2 or not all(_is_int(v) or (_is_real(v) and float(v).is_integer()) for v in items):
        raise TagcastError(f"size={_show(size)}: expected two whole numbers (width, height) in pixels")
    w, h = (int(v) for v in items)
    if w <= 0 or h <= 0:
        raise TagcastError(f"size={_show(size)}: width and height must be positive")
    return w, h


def _spacing(spacing):
    if spacing is None:
        return
    if isinstance(spacing, (str, bytes)) or not isinstance(spacing, Iterable):
        raise TagcastError(f"spacing={_show(spacing)}: expected three voxel sizes in mm, e.g. "
                           "spacing=(1.0, 1.0, 2.5)")
    items = list(spacing)
    if len(items) != 3 or not all(_is_real(s) and math.isfinite(float(s)) and s > 0 for s in items):
        raise TagcastError(f"spacing={_show(spacing)}: expected three positive voxel sizes in mm")


def _volume(volume):
    from tagcast.model.volume import Volume

    if isinstance(volume, Volume):
        return
    if isinstance(volume, (str, bytes, os.PathLike)):
        raise TagcastError(f"volume {_show(volume)}: a file name; load it first with "
                           "tagcast.load_volume(path)")
    if isinstance(volume, (list, tuple)):
        volume = np.asarray(volume)
    shape = getattr(volume, "shape", None)
    if shape is None or not hasattr(volume, "dtype"):
        raise TagcastError(f"volume: expected a Volume or a 3D numeric array, got {type(volume).__name__}")
    if math.prod(shape) == 0:
        raise TagcastError(f"volume: the array is empty (shape {tuple(shape)}); give a 3D array with voxels")


def check_segment(volume, params):
    """:func:`tagcast.segment` (in memory): the volume is data, not a file name; ``params`` a
    SegmentParams, None, or a dict of its fields (unknown names refused).  Returns the params."""
    import dataclasses

    from tagcast.segmentation import SegmentationError, SegmentParams

    if isinstance(volume, (str, bytes, os.PathLike)):
        raise TagcastError(f"segment: {_show(volume)} is a file name; load it first with "
                           "tagcast.load_volume(path) (engine='dask' reads files itself)")
    if not isinstance(params, Mapping):
        return params
    known = [f.name for f in dataclasses.fields(SegmentParams)]
    unknown = [str(k) for k in params if k not in known]
    if unknown:
        import difflib

        near = difflib.get_close_matches(unknown[0], known, 3)
        hint = f"; did you mean {', '.join(near)}?" if near else ""
        raise TagcastError(f"segment: params has no field {unknown[0]!r}{hint} (the fields of "
                           "tagcast.segmentation.SegmentParams)")
    try:
        return SegmentParams(**params)
    except (SegmentationError, TypeError, ValueError) as err:
        raise TagcastError(f"segment: params: {' '.join(str(err).split())}") from None


def _labels_arg(labels, lut):
    from tagcast.model.lut import LookupTable

    if isinstance(labels, (str, bytes, os.PathLike)):
        raise TagcastError(f"labels {_show(labels)}: a file name; load it first with "
                           "tagcast.load_labels(path, like=volume)")
    if lut is not None and not isinstance(lut, (str, os.PathLike, LookupTable)):
        raise TagcastError(f"lut={_show(lut)}: expected a preset name, a LUT file or a "
                           "LookupTable (tagcast.load_lut)")


def check_render(volume, *, focus, object_modes, size, spacing, azimuth, elevation, zoom, mode,
                 background, step, labels=None, lut=None):
    """Check :func:`tagcast.render`'s arguments' types; returns ``(focus as a list or None,
    size as (width, height))``."""
    _volume(volume)
    _labels_arg(labels, lut)
    focus = _objects(focus, "focus")
    if object_modes is not None and not isinstance(object_modes, Mapping):
        raise TagcastError(f"object_modes={_show(object_modes)}: expected a dict "
                           "{label value or name: mode}, e.g. object_modes={5: 'iso'}")
    for key in (object_modes or {}):
        _objects([key], "object_modes")
    _spacing(spacing)
    _number(azimuth, "azimuth")
    _number(elevation, "elevation")
    _number(zoom, "zoom", positive=True)
    _number(step, "step", positive=True)
    if not isinstance(mode, str):
        raise TagcastError(f"mode={_show(mode)}: expected a mode name (snap, membership, nearest, "
                           "rgba, baseline)")
    if background is not None:
        items = None if isinstance(background, (str, bytes)) or not isinstance(background, Iterable) \
            else list(background)
        if items is None or len(items) not in (3, 4) or not all(_is_real(c) and 0 <= c <= 1 for c in items):
            raise TagcastError(f"background={_show(background)}: expected (r, g, b) or (r, g, b, a) "
                               "in 0..1")
    return focus, _size(size)


def check_view(volume, labels, lut, *, spacing, size) -> None:
    """:func:`tagcast.view`'s arguments, checked before a window opens."""
    if volume is not None:
        _volume(volume)
    _labels_arg(labels, lut)
    _spacing(spacing)
    _size(size)
