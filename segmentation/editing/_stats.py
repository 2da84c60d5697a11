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


def object_stats(labels, image=None, *, spacing=None, surface=True) -> list[ObjectStats]:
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
    """
    lab = v.check_labels(labels)
    sp = v.check_spacing(spacing, lab.ndim)
    img = None if image is None else v.check_image(image, lab.shape).astype(np.float64, copy=False)
    values, inverse, counts = np.unique(lab.ravel(), return_inverse=True, return_counts=True)
    voxel_ml = math.prod(sp) / 1000.0
    if img is not None:
        flat = img.ravel()
        sums = np.bincount(inverse, weights=flat, minlength=values.size)
        means = sums / counts
        sq = np.bincount(inverse, weights=(flat - means[inverse]) ** 2, minlength=values.size)
        sds = np.sqrt(sq / counts)
        lows = np.full(values.size, np.inf)
        highs = np.full(values.size, -np.inf)
        np.minimum.at(lows, inverse, flat)
        np.maximum.at(highs, inverse, flat)
    rows = []
    for i, val in enumerate(values):
        if val == 0:
            continue
        stats = (means[i], sds[i], lows[i], highs[i]) if img is not None else (math.nan,) * 4
        area = surface_area(lab == val, sp) if surface else math.nan
        rows.append(ObjectStats(int(val), int(counts[i]), float(counts[i] * voxel_ml),
                                *(float(s) for s in stats), area))
    return rows
