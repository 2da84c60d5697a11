"""Statistics of every object (Slicer's Segment statistics): size, volume, image intensities,
surface area."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _validate as v

COLUMNS = ("value", "voxels", "volume_ml", "mean", "sd", "min", "max", "surface_mm2")


@dataclass(frozen=True)
class ObjectStats:
    """One object's row.  Intensities are NaN without an image; ``surface_mm2`` is the area of
    the marching-cubes surface (level 0.5) of the object's mask, unsmoothed.  Measured on
    digital balls of radius 6 and 12 voxels it reads 8 % above 4πr² (a voxel-face count: 49 %
    above), on an 8×6×10 box 8 % below the exact area (edges and corners are cut)."""

    value: int
    voxels: int
    volume_ml: float
    mean: float
    sd: float
    min: float
    max: float
    surface_mm2: float

    def row(self) -> tuple:
        return tuple(getattr(self, c) for c in COLUMNS)


def surface_area(mask: np.ndarray, spacing) -> float:
    """Area (mm²) of the marching-cubes iso-surface at 0.5 of a 3D mask closed at its edges
    (2D: the perimeter in mm of the marching-squares contour)."""
    from skimage import measure

    box = v.bbox(mask)
    if box is None:
        return 0.0
    sub = np.pad(mask[box], 1).astype(np.float32)
    if mask.ndim == 2:
        length = 0.0
        for c in measure.find_contours(sub, 0.5):
            d = np.diff(c, axis=0) * np.asarray(spacing)
            length += float(np.sqrt((d * d).sum(axis=1)).sum())
        return length
    verts, faces, _, _ = measure.marching_cubes(sub, 0.5, spacing=tuple(spacing))
    return float(measure.mesh_surface_area(verts, faces))


_CHUNK = 1 << 22   # voxels per bincount pass: its int64 copy stays at 32 MB


def _present(lab: np.ndarray) -> np.ndarray:
    """The label values that occur, ascending (a histogram for 8/16-bit labels: no sort)."""
    if lab.dtype == np.bool_:
        lab = lab.view(np.uint8)
    if lab.dtype in (np.uint8, np.uint16):
        flat = lab.reshape(-1)
        hits = np.zeros(1 << (8 * lab.dtype.itemsize), np.int64)
        for start in range(0, flat.size, _CHUNK):   # bincount widens its input to int64
            hits += np.bincount(flat[start:start + _CHUNK], minlength=hits.size)
        return np.flatnonzero(hits)
    return np.unique(lab)


def _boxes(lab: np.ndarray, values: np.ndarray) -> list:
    """The bounding box of each value of ``values`` (one pass of scipy's find_objects; values
    too large for its table are numbered 1, 2, … first)."""
    from scipy import ndimage as ndi

    if lab.dtype == np.bool_:
        lab = lab.view(np.uint8)
    if values.size and values[0] >= 0 and values[-1] < 1 << 20:
        found = ndi.find_objects(lab)
        return [found[int(v) - 1] if v > 0 else None for v in values]
    ranks = np.searchsorted(values, lab).astype(np.int32) + 1
    return ndi.find_objects(ranks)


def object_stats(labels, image=None, *, spacing=None, surface=True, values=None) -> list[ObjectStats]:
    """One :class:`ObjectStats` per object of ``labels`` (ascending value).

    Parameters
    ----------
    labels : ndarray of int, 2D or 3D
    image : ndarray, optional
        Intensities on the labels' grid for mean, SD (population, ddof 0), min and max.
    spacing : sequence of float, optional
        Voxel size in mm (default 1 mm): volume_ml = voxels × voxel volume / 1000.
    surface : bool
        Compute the surface area (the slowest column); NaN when False.
    values : sequence of int, optional
        The objects to list even where they have no voxel (a segmentation's value table: an
        empty segment is still an object): each such value is a row of 0 voxels, 0 mL, 0 mm²
        and NaN intensities.  Values of ``labels`` outside it are listed as always.

    Returns
    -------
    list of ObjectStats

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((10, 10, 10), np.uint8); lab[2:6, 2:6, 2:6] = 3
    >>> img = np.arange(1000.0).reshape(lab.shape)
    >>> s, = object_stats(lab, img, spacing=(2, 2, 2))
    >>> s.value, s.voxels, s.volume_ml, s.min, s.max
    (3, 64, 0.512, 222.0, 555.0)
    >>> [(r.value, r.voxels, r.mean) for r in object_stats(lab, img, values=[3, 5])]
    [(3, 64, 388.5), (5, 0, nan)]
    """
    lab = v.check_labels(labels)
    sp = v.check_spacing(spacing, lab.ndim)
    img = None if image is None else v.check_image(image, lab.shape)
    if img is not None and img.dtype.kind == "f" and not np.isfinite(img).all():
        # a NaN or inf voxel made its object's mean and SD NaN with no word (the file readers
        # and grow refuse such images too)
        raise v.EditingError("image has NaN or infinite values; replace them first (e.g. "
                             "numpy.nan_to_num)")
    present = _present(lab)
    voxel_ml = math.prod(sp) / 1000.0
    rows = []
    # each object within its bounding box only: one find_objects pass, then per-object work on
    # the box (exact float64 statistics, no whole-volume temporaries)
    for val, box in zip(present, _boxes(lab, present)):
        if val == 0 or box is None:
            continue
        mask = lab[box] == val
        count = int(mask.sum())
        if img is not None:
            sel = img[box][mask].astype(np.float64)
            stats = (sel.mean(), sel.std(), sel.min(), sel.max())
        else:
            stats = (math.nan,) * 4
        area = surface_area(mask, sp) if surface else math.nan
        rows.append(ObjectStats(int(val), count, float(count * voxel_ml),
                                *(float(x) for x in stats), area))
    return _with_empty(rows, values, surface)


def _with_empty(rows: list, values, surface: bool) -> list:
    """``rows`` plus a 0-voxel row for each value of ``values`` (not 0) that has none."""
    if values is None:
        return rows
    present = {r.value for r in rows}
    empty = [ObjectStats(int(val), 0, 0.0, *(math.nan,) * 4, 0.0 if surface else math.nan)
             for val in dict.fromkeys(int(x) for x in values) if val != 0 and val not in present]
    return sorted([*rows, *empty], key=lambda r: r.value) if empty else rows
