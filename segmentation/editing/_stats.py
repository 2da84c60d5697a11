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


_CHUNK = 1 << 22   # voxels per pass: the temporaries stay a few tens of MB at any volume size


def _present(lab: np.ndarray) -> np.ndarray:
    """The label values that occur, ascending (a histogram for 8/16-bit labels: no sort)."""
    if lab.dtype in (np.uint8, np.uint16, np.bool_):
        hits = np.zeros(1 << (8 * lab.dtype.itemsize), np.int64) if lab.dtype != np.bool_ else np.zeros(2, np.int64)
        for part in _chunks(lab):
            hits += np.bincount(part.view(np.uint8) if lab.dtype == np.bool_ else part,
                                minlength=hits.size)
        return np.flatnonzero(hits).astype(lab.dtype if lab.dtype != np.bool_ else np.uint8)
    return np.unique(lab)


def _chunks(a: np.ndarray):
    flat = a.reshape(-1)   # a view for contiguous arrays; a copy only for strided ones
    for start in range(0, flat.size, _CHUNK):
        yield flat[start:start + _CHUNK]


def _moments(lab: np.ndarray, img):
    """Per present value: voxel count, and of ``img`` the mean, SD (ddof 0), min and max —
    in chunks, merging each chunk's mean and sum of squared deviations (Chan et al.'s
    pairwise update), so memory stays bounded and the SD keeps its precision."""
    values = _present(lab)
    k = values.size
    counts = np.zeros(k, np.int64)
    means, m2 = np.zeros(k), np.zeros(k)
    lows, highs = np.full(k, np.inf), np.full(k, -np.inf)
    parts = zip(_chunks(lab), _chunks(img)) if img is not None else ((p, None) for p in _chunks(lab))
    for part, vals in parts:
        idx = np.searchsorted(values, part)
        n_c = np.bincount(idx, minlength=k)
        if vals is not None:
            x = vals.astype(np.float64)
            with np.errstate(invalid="ignore", divide="ignore"):
                mean_c = np.bincount(idx, weights=x, minlength=k) / n_c
            m2_c = np.bincount(idx, weights=(x - mean_c[idx]) ** 2, minlength=k)
            seen = n_c > 0
            total = counts + n_c
            delta = np.where(seen, mean_c, 0.0) - means
            with np.errstate(invalid="ignore", divide="ignore"):
                share = np.where(seen, n_c / np.maximum(total, 1), 0.0)
            means += delta * share
            m2 += np.where(seen, m2_c, 0.0) + delta * delta * counts * share
            np.minimum.at(lows, idx, x)
            np.maximum.at(highs, idx, x)
        counts += n_c
    sds = np.sqrt(m2 / np.maximum(counts, 1))
    return values, counts, means, sds, lows, highs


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
    img = None if image is None else v.check_image(image, lab.shape)
    values, counts, means, sds, lows, highs = _moments(lab, img)
    voxel_ml = math.prod(sp) / 1000.0
    rows = []
    for i, val in enumerate(values):
        if val == 0:
            continue
        stats = (means[i], sds[i], lows[i], highs[i]) if img is not None else (math.nan,) * 4
        area = surface_area(lab == val, sp) if surface else math.nan
        rows.append(ObjectStats(int(val), int(counts[i]), float(counts[i] * voxel_ml),
                                *(float(s) for s in stats), area))
    return rows
