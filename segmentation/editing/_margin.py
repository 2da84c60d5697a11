"""Margin: grow or shrink one object by a distance in mm (Slicer's Margin effect)."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage as ndi

from . import _validate as v

_EPS = 1e-6  # mm: a voxel exactly at the distance counts as within it


def _pad(mm: float, spacing) -> list[int]:
    return [int(math.ceil(abs(mm) / s)) + 1 for s in spacing]


def inner_distance(obj: np.ndarray, box, spacing) -> np.ndarray:
    """Distance (mm) from each voxel of ``obj[box]`` to the nearest voxel that is not the object
    (``box`` is the object's bounding box grown by at least one voxel, so the nearest such voxel
    always lies inside it; beyond the array's edge counts as unknown, not as outside)."""
    sub = obj[box]
    if sub.all():
        return np.full(sub.shape, np.inf)
    return ndi.distance_transform_edt(sub, sampling=spacing)


def margin(labels, value, mm, *, spacing=None, overwrite=False):
    """Grow (``mm`` > 0) or shrink (``mm`` < 0) object ``value`` by ``mm`` millimetres.

    A voxel joins when the Euclidean distance (in mm, ``spacing`` respected) from its centre to
    the nearest voxel of the object is at most ``mm`` — the same as a dilation by a ball of that
    radius; shrinking keeps the voxels farther than ``|mm|`` from every voxel outside the object
    (an erosion by the ball; the array's edge does not erode).  Growing only takes background
    voxels unless ``overwrite``; shrunk voxels become 0.

    Parameters
    ----------
    labels : ndarray of int, 2D or 3D
        Label values (0 = background).
    value : int
        The object to change; it must occur in ``labels``.
    mm : float
        Distance in mm; negative shrinks.
    spacing : sequence of float, optional
        Voxel size in mm per axis (default 1 mm).
    overwrite : bool
        Grow over other objects too.

    Returns
    -------
    ndarray
        New labels (same dtype); ``labels`` is not changed.

    Examples
    --------
    >>> import numpy as np
    >>> lab = np.zeros((1, 9, 9), np.uint8); lab[0, 4, 4] = 2
    >>> int((margin(lab, 2, 2.0) == 2).sum())     # the voxels within 2 mm of the centre
    13
    >>> int((margin(margin(lab, 2, 2.0), 2, -1.0) == 2).sum())
    5
    """
    lab = v.check_labels(labels)
    val = v.check_value(lab, value)
    d = v.check_mm(mm, signed=True)
    sp = v.check_spacing(spacing, lab.ndim)
    out = lab.copy()
    obj = lab == val
    if d > 0:
        box = v.bbox(obj, _pad(d, sp))
        sub = obj[box]
        dist = ndi.distance_transform_edt(~sub, sampling=sp)
        here = lab[box]
        free = (here != val) if overwrite else (here == 0)
        out[box][(dist <= d + _EPS) & free] = val
    elif d < 0:
        box = v.bbox(obj, 1)
        dist = inner_distance(obj, box, sp)
        out[box][obj[box] & (dist <= -d + _EPS)] = 0
    return out
