"""Argument checks shared by the editing operations: one-line errors that name the shapes."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SegmentationError


class EditingError(SegmentationError):
    """Bad input for a label-editing operation; ``str(err)`` is one line."""


def check_labels(labels, name: str = "labels") -> np.ndarray:
    """A 2D or 3D integer (or bool) label array, not empty."""
    arr = np.asarray(labels)
    if arr.dtype == object or arr.ndim not in (2, 3):
        raise EditingError(f"{name} must be a 2D or 3D integer array, got shape {arr.shape} "
                           f"dtype {arr.dtype}")
    if arr.size == 0:
        raise EditingError(f"{name} is empty (shape {arr.shape})")
    if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool):
        raise EditingError(f"{name} must hold integer label values, got dtype {arr.dtype}")
    return arr


def check_image(image, shape, name: str = "image") -> np.ndarray:
    """A finite numeric array of ``shape`` (the labels' grid)."""
    img = np.asarray(image)
    if img.dtype == object or not (np.issubdtype(img.dtype, np.number) or img.dtype == bool):
        raise EditingError(f"{name} must be numeric, got dtype {img.dtype}")
    if np.iscomplexobj(img):   # numpy would drop the imaginary part with only a warning
        raise EditingError(f"{name} must be real, got dtype {img.dtype}; use its magnitude "
                           "(numpy.abs) or its real part")
    if img.shape != tuple(shape):
        raise EditingError(f"{name} shape {img.shape} differs from the labels shape {tuple(shape)}; "
                           "they must be on the same grid")
    return img


def check_mask(mask, shape, name: str = "mask") -> np.ndarray:
    """A boolean array of ``shape``."""
    m = np.asarray(mask)
    if m.shape != tuple(shape):
        raise EditingError(f"{name} shape {m.shape} differs from the labels shape {tuple(shape)}")
    if m.dtype != bool:
        raise EditingError(f"{name} must be a boolean array, got dtype {m.dtype}")
    return m


def check_spacing(spacing, ndim: int) -> tuple[float, ...]:
    """Voxel size in mm per axis (1 mm when None)."""
    if spacing is None:
        return (1.0,) * ndim
    try:
        sp = tuple(float(s) for s in np.asarray(spacing, dtype=object).ravel())
    except (TypeError, ValueError):
        raise EditingError(f"spacing must be {ndim} positive numbers (mm), got {spacing!r}") from None
    if len(sp) != ndim or not all(math.isfinite(s) and s > 0 for s in sp):
        raise EditingError(f"spacing must be {ndim} positive numbers (mm), got {spacing!r}")
    return sp


def check_value(labels: np.ndarray, value, name: str = "value", *, present: bool = True) -> int:
    """A non-zero label value (an int); with ``present`` it must occur in ``labels``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise EditingError(f"{name} must be a label value (an integer), got {value!r}")
    v = int(value)
    if v == 0:
        raise EditingError(f"{name} 0 is the background, not an object")
    if not -2 ** 63 <= v < 2 ** 63:
        raise EditingError(f"{name} {v} is out of range: label values are 64-bit integers")
    if present and not (labels == v).any():
        raise EditingError(f"{name} {v} does not occur in the labels")
    return v


def check_mm(mm, name: str = "mm", *, signed: bool = False) -> float:
    """A finite distance in mm (positive unless ``signed``)."""
    try:
        d = float(mm)
    except (TypeError, ValueError):
        raise EditingError(f"{name} must be a number of millimetres, got {mm!r}") from None
    if not math.isfinite(d) or (not signed and d <= 0):
        raise EditingError(f"{name} must be a {'finite' if signed else 'positive'} number of "
                           f"millimetres, got {mm!r}")
    return d


def check_choice(what, choices, name: str) -> str:
    if not isinstance(what, str) or what not in choices:
        raise EditingError(f"{name} {what!r}: use one of {', '.join(choices)}")
    return what


def object_values(labels: np.ndarray) -> list[int]:
    """The non-zero values present, ascending."""
    vals = np.unique(labels)
    return [int(v) for v in vals if v != 0]


def widened(labels: np.ndarray, value: int) -> np.ndarray:
    """A copy of ``labels`` in a dtype that holds ``value`` (bool labels become uint8)."""
    dt = np.dtype(np.uint8) if labels.dtype == bool else labels.dtype
    info = np.iinfo(dt)
    if not info.min <= value <= info.max:
        dt = np.result_type(dt, np.min_scalar_type(value))
    return labels.astype(dt, copy=True)


def bbox(mask: np.ndarray, pad=0):
    """Slices of the bounding box of ``mask`` grown by ``pad`` voxels per axis (clipped), or None."""
    if not mask.any():
        return None
    pads = np.broadcast_to(np.asarray(pad, int), (mask.ndim,))
    out = []
    for ax in range(mask.ndim):
        other = tuple(a for a in range(mask.ndim) if a != ax)
        hit = np.flatnonzero(mask.any(axis=other))
        out.append(slice(max(0, hit[0] - pads[ax]), min(mask.shape[ax], hit[-1] + 1 + pads[ax])))
    return tuple(out)


def ball(radius_mm: float, spacing) -> np.ndarray:
    """The voxel offsets within ``radius_mm`` of the centre (an ellipsoid in voxels)."""
    r = [int(math.floor(radius_mm / s + 1e-9)) for s in spacing]
    grids = np.meshgrid(*[np.arange(-k, k + 1) * s for k, s in zip(r, spacing)], indexing="ij")
    return sum(g * g for g in grids) <= radius_mm * radius_mm + 1e-9
